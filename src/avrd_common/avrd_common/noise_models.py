"""The measurement-noise models: what the vision stage reports with each measurement and the filters assume.

One copy (it was written twice, under two sets of names), used by the vision stage to attach R to every
NavMeasurement and by the analyses as the reference formulas.

* **Position**, ESTCOV (432), eq [30]-[33]: V₁ = 8e-7 (r − 5)⁴ + 0.005 along the chase x axis (boresight),
  V₂ = 7.36e-7 r³ + c along y and z, R_body = diag(V₁, V₂, V₂), rotated into the primary frame with the IMU
  attitude, R = A_cᵀ R_body A_c. The constant c is 0.016 in the text and ``0016`` in both listing copies
  (docs/seed-digest.md §4.4, §9): configurable (``vision.yz_constant``), default 0.016.
* **Attitude**, ATMCOV ("403"), eq [19]-[20]: R = diag(v, v, v, v/100) with v = 1.129e-9 r³ + 1e-4, the
  text's coefficients with the listing's cube (the text prints |x|; √v in rad reproduces the attitude column
  of Table IV-1). The listing's 1.25e-9 / 0.001 are not used.

r is the range of the chase from the target centre, |x|.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .quaternion import dcm

Vec = NDArray[np.float64]

V1_COEFF = 8e-7
"""Eq [30]: V₁ = V1_COEFF (r − V1_OFFSET_M)⁴ + V1_CONST, m²."""
V1_OFFSET_M = 5.0
V1_CONST = 0.005
V2_COEFF = 7.36e-7
"""Eq [31]: V₂ = V2_COEFF r³ + c, m²."""
V2_CONST_TEXT = 0.016
"""Eq [31]'s constant as the text prints it (the listing: .0016)."""
ATT_COEFF = 1.129e-9
"""Eq [20]: v = ATT_COEFF r³ + ATT_CONST."""
ATT_CONST = 1e-4


def position_variances(range_m: float, yz_constant: float = V2_CONST_TEXT) -> tuple[float, float]:
    """(V₁, V₂) of eq [30]-[31], m²."""
    r = float(range_m)
    return V1_COEFF * (r - V1_OFFSET_M) ** 4 + V1_CONST, V2_COEFF * r**3 + yz_constant


def position_cov_body(range_m: float, yz_constant: float = V2_CONST_TEXT) -> Vec:
    """Eq [32]: R = diag(V₁, V₂, V₂) in chase axes (x = boresight), m²."""
    v1, v2 = position_variances(range_m, yz_constant)
    return np.diag([v1, v2, v2])


def position_cov(range_m: float, chase_attitude: ArrayLike, yz_constant: float = V2_CONST_TEXT) -> Vec:
    """Eq [33]: R = A_cᵀ diag(V₁, V₂, V₂) A_c, primary frame, m² (``chase_attitude`` a unit quaternion)."""
    a_c = dcm(chase_attitude)
    return a_c.T @ position_cov_body(range_m, yz_constant) @ a_c


def attitude_variance(range_m: float) -> float:
    """v of eq [20] (corrected cube)."""
    return ATT_COEFF * float(range_m) ** 3 + ATT_CONST


def attitude_cov(range_m: float) -> Vec:
    """Eq [19]: R = diag(v, v, v, v/100) for the error quaternion q̂* ⊙ q_meas (target body frame)."""
    v = attitude_variance(range_m)
    return np.diag([v, v, v, v / 100.0])
