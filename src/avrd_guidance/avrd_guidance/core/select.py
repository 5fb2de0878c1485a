"""SELECT and TABLE2: the report's on/off thruster firing, for the whole decision interval (``allocation: table2``).

DOCK passes one unchanged F(14) to PROPTR for both legs of a cycle and TABLE2 sets E(j) = 1.0: a thruster is on or
off for the whole 1.2333 s interval, with no pulse width (docs/seed-digest.md §2, §3.3). So each channel can deliver
only whole quanta: CONLAW's wanted body impulses (force J, torque H) are rounded to the nearest on/off set the
channel has (:func:`whole_interval_firing`), and the set is fired for the interval. The proportional pulses of
:mod:`.allocate` are the ``modern`` allocation.

The report's SELECT calls TABLE1 and TABLE2; TABLE2 (docs/seed-digest.md §3.3) is a computed GO TO over 26 cases,
one per non-null combination of three ternary (−/0/+) axis commands (26 = 3³ − 1), setting E(j) = 1 for
the thrusters to fire. Its printed entries use thrusters 2–9 only and its signs are lost, so the table is
rebuilt here from the project layout (:func:`avrd_common.geometry.thruster_layout`), which decomposes
per channel:

* x force            ↔ thrusters 1 (+x) and 14 (−x), on the centre line, no torque;
* y force, yaw (z)   ↔ 2 (+y,+τz), 3 (+y,−τz), 4 (−y,−τz), 5 (−y,+τz);
* z force, pitch (y) ↔ 6 (+z,−τy), 7 (+z,+τy), 8 (−z,+τy), 9 (−z,−τy);
* roll (x)           ↔ couples 10+11 (+τx) and 12+13 (−τx).

A force and a torque request on the same channel fire a single thruster (e.g. 2 alone: +y force and +z
torque), exactly as TABLE2's single-thruster-per-channel entries suggest. TORQUE and FORCE (the sums
Σ F1(j)E(j)·AK2/AK3) are :func:`avrd_guidance.core.channels.net_force_torque`.

Choice (seed unclear): the ordering of TABLE2's 26 indices is lost; :func:`force_case_index` uses the
base-3 number 9(fx+1) + 3(fy+1) + (fz+1) with the null case removed, 1-based.
"""
from __future__ import annotations

import math
from itertools import product
from typing import cast

import numpy as np

from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout

from .channels import ROLL_MINUS, ROLL_PLUS, X_MINUS, X_PLUS, Y_YAW, Z_PITCH

Ternary = tuple[int, int, int]

FORCE_CASES: tuple[Ternary, ...] = cast("tuple[Ternary, ...]",  # product(..., repeat=3) yields 3-tuples
                                        tuple(c for c in product((-1, 0, 1), repeat=3) if c != (0, 0, 0)))
"""The 26 non-null ternary force requests in TABLE2 order (see :func:`force_case_index`)."""
SHARED_CASES: tuple[tuple[int, int], ...] = tuple((f, t) for f in (-1, 0, 1) for t in (-1, 0, 1))
"""(force, torque) ternary pairs of a shared channel: a single thruster for both, a pair for either alone."""


def _ternary(v: tuple[int, int, int], name: str) -> Ternary:
    try:
        t = tuple(int(np.sign(x)) for x in v)
        ok = len(t) == 3 and all(float(x) == float(s) for x, s in zip(v, t, strict=True))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be three values in {{-1, 0, 1}}, got {v!r}") from exc
    if not ok:
        raise ValueError(f"{name} must be three values in {{-1, 0, 1}}, got {v!r}")
    return t  # type: ignore[return-value]


def _pair(table: dict[tuple[int, int], int], force: int, torque: int) -> list[int]:
    """Thrusters of one shared channel: one thruster for force+torque, a pair for either alone."""
    if force and torque:
        return [table[(force, torque)]]
    if force:
        return [table[(force, 1)], table[(force, -1)]]
    if torque:
        return [table[(1, torque)], table[(-1, torque)]]
    return []


def select_thrusters(force_dir: tuple[int, int, int], torque_dir: tuple[int, int, int]) -> np.ndarray:
    """SELECT: on/off set (14,) of 0/1 for a wanted body force direction and body torque directions.

    ``force_dir`` is the sign (−1/0/+1) of the wanted force along chase x, y, z; ``torque_dir`` the sign of
    the wanted torque about x (roll), y (pitch), z (yaw). Raises ValueError for values outside {−1, 0, 1}.
    """
    fx, fy, fz = _ternary(force_dir, "force_dir")
    tx, ty, tz = _ternary(torque_dir, "torque_dir")
    on = np.zeros(N_THRUSTERS)
    idx: list[int] = []
    if fx:
        idx.append(X_PLUS if fx > 0 else X_MINUS)
    idx += _pair(Y_YAW, fy, tz)
    idx += _pair(Z_PITCH, fz, ty)
    if tx:
        idx += list(ROLL_PLUS if tx > 0 else ROLL_MINUS)
    on[idx] = 1.0
    return on


def force_case_index(force_dir: tuple[int, int, int]) -> int:
    """TABLE2's INDEX2 (1…26) of a non-null ternary force request (ordering is this project's choice)."""
    t = _ternary(force_dir, "force_dir")
    if t == (0, 0, 0):
        raise ValueError("the null force request has no TABLE2 case")
    return FORCE_CASES.index(t) + 1


def table2(index: int) -> np.ndarray:
    """TABLE2(INDEX2, E): the on/off set for force case ``index`` (1…26) with no torque request."""
    if not 1 <= int(index) <= len(FORCE_CASES):
        raise ValueError(f"TABLE2 index must be in 1..26, got {index!r}")
    return select_thrusters(FORCE_CASES[int(index) - 1], (0, 0, 0))


def _nearest_shared(j: float, h: float, q_f: float, q_t: float, torque_weight: float = 1.0) -> tuple[int, int]:
    """(force, torque) ternary of a shared channel nearest to (j, h), in units of one thruster's quanta, torque
    errors weighted by ``torque_weight`` (a torque quantum turns the camera by degrees, a force quantum moves the
    chase by centimetres per interval)."""
    j = min(max(j, -2.0 * q_f), 2.0 * q_f)  # saturated to what the channel can give in one interval, so that a
    h = min(max(h, -2.0 * q_t), 2.0 * q_t)  # large request on one axis does not starve the other
    best, cost = (0, 0), math.inf
    for f, t in SHARED_CASES:
        # SELECT: both requested → one thruster (one quantum each); one alone → a pair (two quanta of it)
        jf = f * q_f * (1 if t else 2)
        ht = t * q_t * (1 if f else 2)
        c = ((j - jf) / q_f) ** 2 + torque_weight * ((h - ht) / q_t) ** 2
        if c < cost - 1e-12:
            best, cost = (f, t), c
    return best


def whole_interval_firing(force_impulse: np.ndarray, torque_impulse: np.ndarray, layout: ThrusterLayout,
                          interval_s: float, torque_weight: float = 1.0) -> np.ndarray:
    """Durations (14,): the SELECT set nearest to the wanted body impulses J (N·s), H (N·m·s), each thruster on
    for the whole ``interval_s`` or off. Per channel the candidates are the on/off sets it has (x: 1, 14 or none;
    y+yaw and z+pitch: one thruster, a pair or none; roll: a couple or none), each delivering whole quanta
    F·Δt; the nearest in quanta is taken (torque errors weighted by ``torque_weight``), so a request below half a
    quantum fires nothing. Non-finite requests fire nothing."""
    jf = np.asarray(force_impulse, dtype=float).reshape(3)
    ht = np.asarray(torque_impulse, dtype=float).reshape(3)
    if not (np.all(np.isfinite(jf)) and np.all(np.isfinite(ht))) or interval_s <= 0.0:
        return np.zeros(N_THRUSTERS)
    fx = float(layout.matrices[0][0, X_PLUS]) * interval_s
    fdir = [0, 0, 0]
    tdir = [0, 0, 0]
    if fx > 0.0 and abs(jf[0]) > 0.5 * fx:
        fdir[0] = int(np.sign(jf[0]))
    for (axis_f, axis_t, table) in ((1, 2, Y_YAW), (2, 1, Z_PITCH)):
        j_pp = table[(1, 1)]
        q_f = abs(float(layout.matrices[0][axis_f, j_pp])) * interval_s
        q_t = abs(float(layout.matrices[1][axis_t, j_pp])) * interval_s
        if q_f > 0.0 and q_t > 0.0:
            fdir[axis_f], tdir[axis_t] = _nearest_shared(jf[axis_f], ht[axis_t], q_f, q_t, torque_weight)
    couple = abs(float(layout.matrices[1][0, ROLL_PLUS[0]] + layout.matrices[1][0, ROLL_PLUS[1]])) * interval_s
    if couple > 0.0 and abs(ht[0]) > 0.5 * couple:
        tdir[0] = int(np.sign(ht[0]))
    on = select_thrusters((fdir[0], fdir[1], fdir[2]), (tdir[0], tdir[1], tdir[2]))
    return on * float(interval_s)


def rate_quanta(layout: ThrusterLayout, inertia_diag: np.ndarray, interval_s: float) -> np.ndarray:
    """The body-rate change (rad/s) of the smallest whole-interval torque per axis: the roll couple, one pitch or
    yaw thruster (what the attitude law of the ``table2`` allocation is sized with)."""
    roll = abs(float(layout.matrices[1][0, ROLL_PLUS[0]] + layout.matrices[1][0, ROLL_PLUS[1]]))
    pitch = abs(float(layout.matrices[1][1, Z_PITCH[(1, 1)]]))
    yaw = abs(float(layout.matrices[1][2, Y_YAW[(1, 1)]]))
    return np.array([roll, pitch, yaw]) * interval_s / np.asarray(inertia_diag, dtype=float)

