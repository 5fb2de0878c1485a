"""SELECT and TABLE2 (reference only: not on the run path): ternary force/torque requests → on/off thrusters.

**Not used by the guidance that flies**: the run path sizes proportional pulses (:mod:`.allocate`). This is the
report's whole-interval on/off selection, kept to compare against and to test the layout; the faithful-guidance
work (``guidance.allocation: table2``) puts it on the run path.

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

from itertools import product
from typing import cast

import numpy as np

from avrd_common.constants import N_THRUSTERS

from .channels import ROLL_MINUS, ROLL_PLUS, X_MINUS, X_PLUS, Y_YAW, Z_PITCH

Ternary = tuple[int, int, int]

FORCE_CASES: tuple[Ternary, ...] = cast("tuple[Ternary, ...]",  # product(..., repeat=3) yields 3-tuples
                                        tuple(c for c in product((-1, 0, 1), repeat=3) if c != (0, 0, 0)))
"""The 26 non-null ternary force requests in TABLE2 order (see :func:`force_case_index`)."""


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
