"""The pose covariance a measurement's own geometry implies (the ``geometric`` R of the modern sensor).

Three lamp images give six numbers and the pose has six unknowns, so MPROVE's H (eq [35], :func:`.jacobian`)
is square: a centroid error δz moves the solution by H⁻¹ δz, and white centroid noise of σ pixels gives the
pose covariance σ² (HᵀH)⁻¹ exactly to first order. Unlike the range-only curves of eq [19]-[20] and
[30]-[33] it knows the view: tilt about the axes across the line of sight is 2-4× worse than roll about it,
the range error grows as the aid is seen obliquely, and position and attitude errors are correlated (each
filter takes its own block). Measured on the modern camera (``./avrd fit-sensor-models``) the errors follow it
with one σ per lens and range (≈ 0.075 px).

The IMU's attitude error δθ_c (σ per axis) adds to both: the measured line of sight turns with it, so the
position moves by δθ_c × (aid − chase) — variance σ² (|d|² I − d dᵀ) for the chase-to-aid vector d — and
the target attitude, referred to the primary frame through the chase's, by δθ_c itself (δq ≈ δθ/2).
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm

from .projection import jacobian, predict


def pose_covariance(chase_position: np.ndarray, target_attitude: np.ndarray, chase_attitude: np.ndarray,
                    geometry: Geometry, focal_m: float, pixel_m: float, sigma_px: float,
                    imu_sigma_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray] | None:
    """(position covariance, primary frame, m²; 4×4 error-quaternion covariance, target body frame) of a
    solution, or None where H is singular (a critical view: the caller falls back to the range curves)."""
    a_c = dcm(chase_attitude)
    _, r = predict(np.asarray(chase_position, dtype=float), target_attitude, a_c, geometry, focal_m)
    h = jacobian(r, target_attitude, a_c, geometry, focal_m) / pixel_m
    try:
        cov = sigma_px**2 * np.linalg.inv(h.T @ h)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(cov)):
        return None
    pos = cov[:3, :3]
    att = np.zeros((4, 4))
    att[:3, :3] = cov[3:, 3:]
    if imu_sigma_rad > 0.0:
        d = geometry.lamps.mean(axis=0) @ dcm(target_attitude) - np.asarray(chase_position, dtype=float)
        pos = pos + imu_sigma_rad**2 * (float(d @ d) * np.eye(3) - np.outer(d, d))
        att[:3, :3] += 0.25 * imu_sigma_rad**2 * np.eye(3)
    att[3, 3] = 0.01 * float(np.trace(att[:3, :3])) / 3.0  # eq [19]'s v/100 on the norm direction
    return 0.5 * (pos + pos.T), 0.5 * (att + att.T)
