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

Around a failed thruster (``excluded``, declared by :mod:`.thruster_fdi`; a project addition, the report has no
fault handling) the channel rule no longer applies: :func:`general_durations` solves the whole problem over the
remaining thrusters, minimum fuel Σ F_j d_j subject to (force matrix, torque matrix) · d = (J, H) and
0 ≤ d ≤ max_pulse (a linear program, HiGHS). Where that is infeasible because the request is too large, force
and torque are scaled down (the torque first), as the channel rule scales a channel; where a torque direction is
lost, the bounded least squares closest to the request (rows in seconds of one side thruster, force, or of one
at the arm, torque; the torque rows weighted 3×). A z side thruster (6–9) has a spare: the roll couples fire as pure z
forces (10+13: +z, 11+12: −z), so e.g. without 6 a −pitch torque is 9 + 10 + 13. A y thruster (2–5) has none
(no other thruster gives a yaw torque): without 2 a +yaw torque comes only with 5's −y force, and the least
squares trades the two. Nothing excluded, the channel rule runs unchanged (fault-free runs are bit-identical);
the linear program then finds the same fuel for requests within one channel and never more for mixed ones.
"""
from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from avrd_common import constants as c
from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout

from .channels import ROLL_MINUS, ROLL_PLUS, X_MINUS, X_PLUS, Y_YAW, Z_PITCH


def _unit(layout: ThrusterLayout, j: int, axis_f: int, axis_t: int) -> tuple[float, float]:
    """Force along ``axis_f`` and torque about ``axis_t`` of thruster j firing alone (N, N·m)."""
    force_matrix, torque_matrix = layout.matrices
    return float(force_matrix[axis_f, j]), float(torque_matrix[axis_t, j])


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
    excluded: Collection[int] = (),
) -> np.ndarray:
    """Durations (14,) in [0, max_pulse] s delivering the body impulses J (N·s) and H (N·m·s) at least cost.

    ``excluded``: 0-based thrusters never to fire (declared failed): the general allocation
    (:func:`general_durations`) instead of the channel rule. Non-finite requests give all-zero durations (never
    fire on garbage).
    """
    jf = np.asarray(force_impulse, dtype=float).reshape(3)
    ht = np.asarray(torque_impulse, dtype=float).reshape(3)
    d = np.zeros(N_THRUSTERS)
    # the channel rule on plain floats (the same divisions and comparisons as on the array's elements: the same
    # durations, without numpy's per-element overhead; guidance allocates twice a cycle)
    jx, jy, jz = jf.tolist()
    hx, hy, hz = ht.tolist()
    if not all(math.isfinite(v) for v in (jx, jy, jz, hx, hy, hz)) or max_pulse <= 0.0:
        return d
    if excluded:
        return general_durations(jf, ht, layout, max_pulse, min_pulse, excluded)
    channels: list[dict[int, float]] = []
    force_matrix, torque_matrix = layout.matrices  # read-only, built once (the properties copy)
    fx_plus = float(force_matrix[0, X_PLUS])
    fx_minus = -float(force_matrix[0, X_MINUS])
    if jx > 0 and fx_plus > 0:
        channels.append({X_PLUS: jx / fx_plus})
    elif jx < 0 and fx_minus > 0:
        channels.append({X_MINUS: -jx / fx_minus})
    channels.append(_shared_channel(Y_YAW, layout, 1, 2, jy, hz))
    channels.append(_shared_channel(Z_PITCH, layout, 2, 1, jz, hy))
    pair = ROLL_PLUS if hx > 0 else ROLL_MINUS
    couple = abs(float(torque_matrix[0, pair[0]] + torque_matrix[0, pair[1]]))
    if hx != 0.0 and couple > 0.0:
        t = abs(hx) / couple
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


def general_durations(
    force_impulse: np.ndarray,
    torque_impulse: np.ndarray,
    layout: ThrusterLayout,
    max_pulse: float = c.CYCLE_DT,
    min_pulse: float = 0.0,
    excluded: Collection[int] = (),
) -> np.ndarray:
    """Minimum-fuel durations (14,) over the thrusters not ``excluded`` (0-based) meeting J and H exactly, else
    the bounded least squares closest to them (module docstring). Pulses under ``min_pulse`` are dropped."""
    want = np.concatenate([np.asarray(force_impulse, dtype=float).reshape(3),
                           np.asarray(torque_impulse, dtype=float).reshape(3)])
    d = np.zeros(N_THRUSTERS)
    if not np.all(np.isfinite(want)) or max_pulse <= 0.0:
        return d
    use = np.array([j for j in range(N_THRUSTERS) if j not in set(excluded)], dtype=int)
    if use.size == 0 or not np.any(want):
        return d
    b = np.vstack(layout.matrices)[:, use]
    # rows in seconds of one side thruster (force) and of one side thruster at the arm (torque): comparable units
    f_side = float(np.median(layout.forces))
    arm = float(np.max(np.abs(layout.positions)))
    scale = np.concatenate([np.full(3, 1.0 / f_side), np.full(3, 1.0 / (f_side * arm))])
    bs, ws = b * scale[:, None], want * scale
    x = _exact(bs, ws, layout.forces[use], max_pulse)
    if x is None:
        x = _scaled(bs, ws, layout.forces[use], max_pulse)
    if x is None:
        from scipy.optimize import lsq_linear  # imported when first needed: see _linprog

        x = np.asarray(lsq_linear(bs * _LS_ROWS[:, None], ws * _LS_ROWS, bounds=(0.0, max_pulse), method="bvls").x,
                       dtype=float)
    d[use] = np.clip(x, 0.0, max_pulse)
    d[d < max(min_pulse, 1e-9)] = 0.0
    return d


_LS_ROWS = np.array([1.0, 1.0, 1.0, 3.0, 3.0, 3.0])
"""Least-squares row weights (force, torque): the attitude first, as it keeps the aid in the field of view."""


def _linprog(*args, **kwargs):
    """scipy's ``linprog``, imported when first needed: ``scipy.optimize`` takes ~0.45 s to import (two thirds of
    the guidance node's start-up), and only this general allocation uses it (a thruster declared failed, or
    excluded): a run with all thrusters well never does."""
    from scipy.optimize import linprog

    return linprog(*args, **kwargs)


def _exact(bs: np.ndarray, ws: np.ndarray, cost: np.ndarray, max_pulse: float) -> np.ndarray | None:
    """Minimum cost d with bs d = ws, 0 ≤ d ≤ max_pulse, or None when infeasible."""
    res = _linprog(cost, A_eq=bs, b_eq=ws, bounds=(0.0, max_pulse), method="highs")
    return np.asarray(res.x, dtype=float) if res.status == 0 and res.x is not None else None


def _scaled(bs: np.ndarray, ws: np.ndarray, cost: np.ndarray, max_pulse: float) -> np.ndarray | None:
    """A request too large for the pulses: as the channel rule scales a channel down, scale the force by s_f and the
    torque by s_t ∈ [0, 1] (the torque first: max 10 s_t + s_f), then the least cost at those scales; None when
    the torque cannot be had in its direction at all (s_t = 0 with a torque asked: a direction lost)."""
    n = bs.shape[1]
    a_eq = np.zeros((6, n + 2))
    a_eq[:, :n] = bs
    a_eq[:3, n] = -ws[:3]
    a_eq[3:, n + 1] = -ws[3:]
    obj = np.zeros(n + 2)
    obj[n], obj[n + 1] = -1.0, -10.0
    bounds = [(0.0, max_pulse)] * n + [(0.0, 1.0), (0.0, 1.0)]
    res = _linprog(obj, A_eq=a_eq, b_eq=np.zeros(6), bounds=bounds, method="highs")
    if res.status != 0 or res.x is None:
        return None
    s_f, s_t = float(res.x[n]), float(res.x[n + 1])
    if np.any(ws[3:]) and s_t < 1e-6:
        return None
    scaled = np.concatenate([ws[:3] * s_f, ws[3:] * s_t]) * (1.0 - 1e-9)
    best = _exact(bs, scaled, cost, max_pulse)
    return best if best is not None else np.asarray(res.x[:n], dtype=float)
