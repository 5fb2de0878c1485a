"""The thrusters by channel: which of the 14 push along or turn about each chase axis (the layout's structure).

Per channel, with the project layout (:func:`avrd_common.geometry.thruster_layout`; the seed's signs are lost,
docs/seed-digest.md §3.3):

* x force            ↔ thrusters 1 (+x) and 14 (−x), on the centre line, no torque;
* y force, yaw (z)   ↔ 2 (+y,+τz), 3 (+y,−τz), 4 (−y,−τz), 5 (−y,+τz);
* z force, pitch (y) ↔ 6 (+z,−τy), 7 (+z,+τy), 8 (−z,+τy), 9 (−z,−τy);
* roll (x)           ↔ couples 10+11 (+τx) and 12+13 (−τx).

Used by the pulse allocation on the run path (:mod:`.allocate`) and by the reference SELECT/TABLE2
(:mod:`.select`). TORQUE and FORCE (the sums Σ F1(j)E(j)·AK2/AK3) are :func:`net_force_torque`.
"""
from __future__ import annotations

import numpy as np

from avrd_common.constants import N_THRUSTERS
from avrd_common.geometry import ThrusterLayout

# 0-based thruster indices (thruster number − 1) of each channel, from the geometry.py numbering.
X_PLUS, X_MINUS = 0, 13
# (force sign, torque sign) → thruster, for the two shared channels
Y_YAW = {(1, 1): 1, (1, -1): 2, (-1, -1): 3, (-1, 1): 4}
Z_PITCH = {(1, -1): 5, (1, 1): 6, (-1, 1): 7, (-1, -1): 8}
ROLL_PLUS, ROLL_MINUS = (9, 10), (11, 12)


def net_force_torque(on: np.ndarray, layout: ThrusterLayout) -> tuple[np.ndarray, np.ndarray]:
    """FORCE and TORQUE: body force (N) and torque (N·m) of an on/off set (Σ F1(j)E(j)·AK2, ·AK3).

    ``on`` may also hold weights (e.g. durations in s): the result is then the impulse (N·s, N·m·s).
    """
    on = np.asarray(on, dtype=float)
    if on.shape != (N_THRUSTERS,):
        raise ValueError(f"expected {N_THRUSTERS} thruster values, got shape {on.shape}")
    force_matrix, torque_matrix = layout.matrices
    return force_matrix @ on, torque_matrix @ on
