"""Chase position for a known target attitude: least squares on the eq [36]-[38] projection (MPROVE's prior start).

Used by interpret() (solve.py) to start MPROVE (MCR-84-502 §V.D) from the prior attitude when the P3P quartic
gives no solution.
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm


def position_for_attitude(
    uv: np.ndarray, chase_attitude: np.ndarray, q_t: np.ndarray, geometry: Geometry, focal_m: float
) -> np.ndarray | None:
    """Chase position that best fits the images for a given target attitude (linear least squares).

    With A_t known, u r₁ + f r₂ = 0 and v r₁ − f r₃ = 0 (eq [36]-[38] projection) are linear in x through
    eq [37]; used to start MPROVE from a prior attitude.
    """
    a_c = dcm(chase_attitude)
    known = geometry.lamps @ dcm(q_t) @ a_c.T - geometry.camera_offset  # r + A_c x, rows
    rows, rhs = [], []
    for (u, v), k in zip(np.asarray(uv, float), known, strict=True):
        for coef in (np.array([u, focal_m, 0.0]), np.array([v, 0.0, -focal_m])):
            rows.append(-coef @ a_c)  # coef · r = coef · (k − A_c x) = 0
            rhs.append(-(coef @ k))
    sol, *_ = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)
    return sol if np.all(np.isfinite(sol)) else None
