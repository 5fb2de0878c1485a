"""Relative orbital motion about LDEF's 300 km circular orbit (STPRIM's "relative-orbit terms").

The seed lists differential gravity among the disturbances (§V: "differential gravitational
accelerations between the chase vehicle and the target, due to gravity gradient, even when the
thrusters are not used") but STPRIM's body is missing (docs/seed-digest.md §4.8, §8). We model it linearised about
the target, in the **non-rotating primary frame** of :mod:`avrd_common.geometry` (axes frozen at t = 0:
x along-track, z radial out, y orbit normal). The target's radial unit vector turns about +y:

    R̂(t) = cos(n t) ẑ + sin(n t) x̂,        a = n² (3 (R̂·r) R̂ − r)          (n = MEAN_MOTION)

Because the primary frame does not rotate there are no Coriolis terms: this is the inertial form of the
Clohessy–Wiltshire (Hill) equations. The closed-form CW solution lives in the rotating LVLH frame
(x_L along-track, y_L orbit normal, z_L radial out, rotating at ω = n ŷ); :func:`primary_to_lvlh` and
:func:`lvlh_to_primary` move states between the two, so a test can check the integrated truth against
the analytic solution.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from avrd_common.constants import MEAN_MOTION

Vec = NDArray[np.float64]


def radial_unit(t: float, n: float = MEAN_MOTION) -> Vec:
    """R̂(t): the target's radial (zenith) direction in the primary frame."""
    return np.array([math.sin(n * t), 0.0, math.cos(n * t)])


def gravity_gradient(t: float, r: ArrayLike, n: float = MEAN_MOTION) -> Vec:
    """Differential gravity n²(3(R̂·r)R̂ − r) at relative position(s) ``r`` (shape (3,) or (N, 3)), m/s²."""
    r = np.asarray(r, dtype=float)
    rh = radial_unit(t, n)
    proj = r @ rh
    return n * n * (3.0 * np.multiply.outer(proj, rh) - r)


def lvlh_dcm(t: float, n: float = MEAN_MOTION) -> Vec:
    """C(t): primary→LVLH direction cosines (rows are x_L, y_L, z_L in primary coordinates)."""
    c, s = math.cos(n * t), math.sin(n * t)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def primary_to_lvlh(t: float, state: ArrayLike, n: float = MEAN_MOTION) -> Vec:
    """(r, v) primary → (r_L, v_L) LVLH at time t: r_L = C r, v_L = C v − ω × r_L with ω = n ŷ_L."""
    state = np.asarray(state, dtype=float)
    c = lvlh_dcm(t, n)
    r_l = c @ state[:3]
    v_l = c @ state[3:6] - np.cross([0.0, n, 0.0], r_l)
    return np.concatenate([r_l, v_l])


def lvlh_to_primary(t: float, state: ArrayLike, n: float = MEAN_MOTION) -> Vec:
    """Inverse of :func:`primary_to_lvlh`: r = Cᵀ r_L, v = Cᵀ (v_L + ω × r_L)."""
    state = np.asarray(state, dtype=float)
    c = lvlh_dcm(t, n)
    r_l, v_l = state[:3], state[3:6]
    return np.concatenate([c.T @ r_l, c.T @ (v_l + np.cross([0.0, n, 0.0], r_l))])


def cw_matrix(dt: float, n: float = MEAN_MOTION) -> Vec:
    """6×6 Clohessy–Wiltshire state-transition matrix in LVLH (x along-track, y normal, z radial out).

    Hill's equations in these axes: ẍ = −2n ż, ÿ = −n² y, z̈ = 3n² z + 2n ẋ. The matrix is the textbook
    closed form (radial/along/normal) with the axes relabelled radial→z, along-track→x, normal→y.
    """
    c, s, nt = math.cos(n * dt), math.sin(n * dt), n * dt
    # Hill order (radial R, along A, normal N): standard closed form
    phi_hill = np.array(
        [
            [4 - 3 * c, 0, 0, s / n, 2 * (1 - c) / n, 0],
            [6 * (s - nt), 1, 0, -2 * (1 - c) / n, (4 * s - 3 * nt) / n, 0],
            [0, 0, c, 0, 0, s / n],
            [3 * n * s, 0, 0, c, 2 * s, 0],
            [-6 * n * (1 - c), 0, 0, -2 * s, 4 * c - 3, 0],
            [0, 0, -n * s, 0, 0, c],
        ]
    )
    # LVLH (x=A, y=N, z=R) from Hill (R, A, N): index map LVLH i ← Hill perm[i]
    perm = np.array([1, 2, 0, 4, 5, 3])
    return phi_hill[np.ix_(perm, perm)]


def cw_propagate_primary(t0: float, state: ArrayLike, dt: float, n: float = MEAN_MOTION) -> Vec:
    """Coast a primary-frame (r, v) from t0 to t0 + dt with the analytic CW solution."""
    lv = primary_to_lvlh(t0, state, n)
    return lvlh_to_primary(t0 + dt, cw_matrix(dt, n) @ lv, n)
