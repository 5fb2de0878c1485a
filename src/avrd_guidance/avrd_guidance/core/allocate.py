"""Pulse durations from wanted body impulses (the duration half of THRUST; SELECT gives only directions).

The report's thrusters are on/off (bang-bang): within a decision cycle a thruster fires for a duration
from the command time. Given a wanted body force impulse J (N·s) and torque impulse H (N·m·s), this
computes per-thruster durations (s) using the per-channel structure of the layout (see
:mod:`avrd_guidance.core.channels`):

* x: thruster 1 or 14 for |Jx| / F.
* y+yaw and z+pitch: each of the four thrusters of a channel has a force sign s and torque sign t
  (±1). Writing u = J/F and w = H/(a F) (seconds of one thruster), the decomposition
  (u, w) = α(1, 1) + β(1, −1) fires the (+,+) or (−,−) thruster for |α| and the (+,−) or (−,+) one for
  |β|. Its total firing time |α| + |β| = max(|u|, |w|) is the minimum for that channel (fuel optimal).
* roll: the couple 10+11 or 12+13, both for |Hx| / (2 a F) (no net force).

Choices (seed silent): a channel whose durations exceed ``max_pulse`` is scaled down as a whole, which
keeps the direction of its (force, torque) request; pulses shorter than ``min_pulse`` are dropped (a
thruster's minimum impulse bit).
"""
from __future__ import annotations

import numpy as np

from avrd_common import constants as c
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout

from .channels import ROLL_MINUS, ROLL_PLUS, X_MINUS, X_PLUS, Y_YAW, Z_PITCH


def _unit(layout: ThrusterLayout, j: int, axis_f: int, axis_t: int) -> tuple[float, float]:
    """Force along ``axis_f`` and torque about ``axis_t`` of thruster j firing alone (N, N·m)."""
    return float(layout.force_matrix[axis_f, j]), float(layout.torque_matrix[axis_t, j])


def _shared_channel(
    table: dict[tuple[int, int], int], layout: ThrusterLayout, axis_f: int, axis_t: int, jf: float, ht: float
) -> dict[int, float]:
    """Durations of a shared force/torque channel (y+yaw or z+pitch)."""
    j_pp = table[(1, 1)]
    force, torque = _unit(layout, j_pp, axis_f, axis_t)
    if force <= 0.0 or torque <= 0.0:
        return {}
    u, w = jf / force, ht / torque
    alpha, beta = 0.5 * (u + w), 0.5 * (u - w)
    out: dict[int, float] = {}
    out[table[(1, 1)] if alpha >= 0 else table[(-1, -1)]] = abs(alpha)
    out[table[(1, -1)] if beta >= 0 else table[(-1, 1)]] = abs(beta)
    return out


def impulse_durations(
    force_impulse: np.ndarray,
    torque_impulse: np.ndarray,
    layout: ThrusterLayout,
    max_pulse: float = c.CYCLE_DT,
    min_pulse: float = 0.0,
) -> np.ndarray:
    """Durations (14,) in [0, max_pulse] s delivering the body impulses J (N·s) and H (N·m·s) at least cost.

    Non-finite requests give all-zero durations (never fire on garbage).
    """
    jf = np.asarray(force_impulse, dtype=float).reshape(3)
    ht = np.asarray(torque_impulse, dtype=float).reshape(3)
    d = np.zeros(N_THRUSTERS)
    if not (np.all(np.isfinite(jf)) and np.all(np.isfinite(ht))) or max_pulse <= 0.0:
        return d
    channels: list[dict[int, float]] = []
    fx_plus = float(layout.force_matrix[0, X_PLUS])
    fx_minus = -float(layout.force_matrix[0, X_MINUS])
    if jf[0] > 0 and fx_plus > 0:
        channels.append({X_PLUS: jf[0] / fx_plus})
    elif jf[0] < 0 and fx_minus > 0:
        channels.append({X_MINUS: -jf[0] / fx_minus})
    channels.append(_shared_channel(Y_YAW, layout, 1, 2, jf[1], ht[2]))
    channels.append(_shared_channel(Z_PITCH, layout, 2, 1, jf[2], ht[1]))
    pair = ROLL_PLUS if ht[0] > 0 else ROLL_MINUS
    couple = abs(float(layout.torque_matrix[0, pair[0]] + layout.torque_matrix[0, pair[1]]))
    if ht[0] != 0.0 and couple > 0.0:
        t = abs(ht[0]) / couple
        channels.append({pair[0]: t, pair[1]: t})
    for ch in channels:
        if not ch:
            continue
        longest = max(ch.values())
        scale = min(1.0, max_pulse / longest) if longest > 0 else 0.0
        for j, t in ch.items():
            d[j] += t * scale
    d[d < min_pulse] = 0.0
    return np.clip(d, 0.0, max_pulse)
