"""Measurement covariances handed to the filters with each NavMeasurement.

* Position, ESTCOV (432), eq [30]-[33]: V₁ = 8e-7 (r − 5)⁴ + 0.005 along the chase x axis (boresight),
  V₂ = 7.36e-7 r³ + c along y and z, R_body = diag(V₁, V₂, V₂), rotated into the primary frame with the
  IMU attitude, R = A_cᵀ R_body A_c. The constant c is 0.016 in the text and ``0016`` in both listing
  copies (digest §4.4, §9): configurable, default 0.016 (VisionConfig.yz_constant).
* Attitude, ATMCOV (4D3), eq [19]-[20]: R = diag(v, v, v, v/100) with v = 1.129e-9 r³ + 1e-4, the
  digest's corrected cube (the text prints |x|, ATMCOV's listing shows the cube).

r is the range of the chase from the target centre, |x|, from the measurement itself.
"""
from __future__ import annotations

import numpy as np

from avrd_common.quaternion import dcm

V1_COEFF = 8e-7
V1_OFFSET_M = 5.0
V1_CONST = 0.005
V2_COEFF = 7.36e-7
ATT_COEFF = 1.129e-9
ATT_CONST = 1e-4


def position_variances(range_m: float, yz_constant: float = 0.016) -> tuple[float, float]:
    """(V₁, V₂) of eq [30]-[31], m²."""
    r = float(range_m)
    return V1_COEFF * (r - V1_OFFSET_M) ** 4 + V1_CONST, V2_COEFF * r**3 + yz_constant


def position_cov(range_m: float, chase_attitude: np.ndarray, yz_constant: float = 0.016) -> np.ndarray:
    """Eq [32]-[33]: R = A_cᵀ diag(V₁, V₂, V₂) A_c, primary frame, m²."""
    v1, v2 = position_variances(range_m, yz_constant)
    a_c = dcm(chase_attitude)
    return a_c.T @ np.diag([v1, v2, v2]) @ a_c


def attitude_variance(range_m: float) -> float:
    """v of eq [20] (corrected cube)."""
    return ATT_COEFF * float(range_m) ** 3 + ATT_CONST


def attitude_cov(range_m: float) -> np.ndarray:
    """Eq [19]: R = diag(v, v, v, v/100)."""
    v = attitude_variance(range_m)
    return np.diag([v, v, v, v / 100.0])
