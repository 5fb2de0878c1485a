"""Measurement-noise models of the two filters: ESTCOV (432, eq [30]-[33]) and ATMCOV ("403", eq [19]-[20]).

The vision stage reports these covariances with each NavMeasurement; the filters take them from there. They are
here as the reference formulas for the consistency check (measurements drawn from the R vision would report) and
for anyone who needs R from a range.

Choices where the seed is unclear (digest §9):

* eq [31] constant: the text's 0.016 by default (listing ``0016``, i.e. .0016, is kept reachable via ``v2_const``).
* eq [20]: v = 1.129e-9 r³ + 1e-4 (the text's coefficients with the listing's cube; √v in rad reproduces the
  attitude column of Table IV-1). The listing's 1.25e-9 / 0.001 are not used.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from avrd_common import quaternion as qt

ESTCOV_V2_CONST = 0.016
ATMCOV_COEF = 1.129e-9
ATMCOV_CONST = 1e-4


def estcov_body(range_m: float, v2_const: float = ESTCOV_V2_CONST) -> np.ndarray:
    """ESTCOV eq [30]-[32]: R = diag(V1, V2, V2) in chase axes (x = boresight), m²."""
    r = float(range_m)
    v1 = 8e-7 * (r - 5.0) ** 4 + 0.005
    v2 = 7.36e-7 * r**3 + v2_const
    return np.diag([v1, v2, v2])


def estcov(range_m: float, chase_attitude: ArrayLike, v2_const: float = ESTCOV_V2_CONST) -> np.ndarray:
    """ESTCOV eq [33]: R ← A_cᵀ R A_c, the position-measurement covariance in the primary frame."""
    a_c = qt.dcm(qt.normalize(chase_attitude))
    return a_c.T @ estcov_body(range_m, v2_const) @ a_c


def atmcov_variance(range_m: float) -> float:
    """ATMCOV eq [20] (corrected reading): v = 1.129e-9 r³ + 1e-4."""
    return ATMCOV_COEF * float(range_m) ** 3 + ATMCOV_CONST


def atmcov(range_m: float) -> np.ndarray:
    """ATMCOV eq [19]: R = diag(v, v, v, v/100) for the error quaternion q̂*⊙q_meas (target body frame)."""
    v = atmcov_variance(range_m)
    return np.diag([v, v, v, v / 100.0])
