"""Torque-free rigid-body truth of the target (LDEF), integrated rather than the seed's analytic spin.

The seed's TRGATT (905) spins the target at a constant rate about one body axis (``TRNAT = TRNAT0 ·
CHGATT(TUMRAT·T)``), which is exact only for a principal axis. We integrate Euler's equations instead, so a
non-principal tumble (``tumble_axis`` given as a vector) nutates as a real body would, and the principal
cases reduce to the seed's constant spin. State (the attitude filter's ESTA layout, §V):

* ``q`` (4, scalar last): target body relative to primary;
* ``L`` (3): angular momentum in the primary frame — constant, torque-free.

Kinematics q̇ = ½ q ⊙ [ω; 0] (eq [3]) with ω = I⁻¹ A(q) L (ANGVEC, 904). Only q is integrated.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.constants import DEG_H_TO_RAD_S, FLASH_DT
from avrd_common.types import TargetTruth
from avrd_sim.config import TargetConfig

Vec = NDArray[np.float64]

_AXES = {"roll": np.array([1.0, 0.0, 0.0]), "pitch": np.array([0.0, 1.0, 0.0]), "yaw": np.array([0.0, 0.0, 1.0])}


def tumble_axis_body(axis: str | ArrayLike) -> Vec:
    """Unit tumble axis in target body axes: yaw = z, pitch = y, roll = x (ITUMBL 1/2/3), or a given vector."""
    if isinstance(axis, str):
        if axis not in _AXES:
            raise ValueError(f"tumble axis must be yaw, pitch, roll or a vector, got {axis!r}")
        return _AXES[axis].copy()
    v = np.asarray(axis, dtype=float)
    n = np.linalg.norm(v)
    if v.shape != (3,) or not np.isfinite(n) or n == 0.0:
        raise ValueError(f"tumble axis vector must be a finite non-zero 3-vector, got {axis!r}")
    return v / n


def rate_body(q: ArrayLike, angular_momentum: ArrayLike, inertia_diag: ArrayLike) -> Vec:
    """ω = I⁻¹ A(q) L (ANGVEC, 904); A is normalised by |q|² so a slightly non-unit RK4 stage still works."""
    return rb.body_rate_any_norm(q, angular_momentum, inertia_diag)


def target_derivative(q: list[float], angular_momentum: tuple[float, float, float],
                      inertia_diag: tuple[float, float, float]) -> list[float]:
    """q̇ for the torque-free target (L constant, so it is not part of the integrated state)."""
    w = rb.body_rate_floats(q, *angular_momentum, *inertia_diag)
    return rb.quaternion_rate_floats(q, *w)


def initial_target_state(cfg: TargetConfig) -> TargetTruth:
    """Target truth at t = 0 (INIPAR): attitude from the three angles, spin about the tumble axis.

    ω_body = TUMRAT · axis (TUMRAT = rate × 4.848137E-6), L = A(q)ᵀ I ω_body. For a non-principal axis this
    sets the *initial* body rate to the requested axis and rate; the body then nutates about L.
    """
    q = qt.from_ypr_deg(*cfg.initial_ypr_deg)
    inertia = np.asarray(cfg.inertia_diag, dtype=float)
    w = tumble_axis_body(cfg.tumble_axis) * cfg.tumble_rate_deg_h * DEG_H_TO_RAD_S
    L = qt.rotate_to_primary(q, inertia * w)
    return TargetTruth(t=0.0, attitude=q, angular_momentum=L, rate_body=w)


def propagate_target(truth: TargetTruth, dt: float, inertia_diag: ArrayLike, step: float = FLASH_DT) -> TargetTruth:
    """Advance a target truth by ``dt`` with fixed RK4 sub-steps of ``step``, re-normalising q after each."""
    if not (np.isfinite(dt) and dt >= 0.0 and np.isfinite(step) and step > 0.0):
        raise ValueError(f"propagate_target: need dt >= 0 and step > 0, got {dt!r}, {step!r}")
    q = rb.propagate_torque_free_rk4(truth.attitude, truth.angular_momentum, inertia_diag, dt, step)
    L = np.asarray(truth.angular_momentum, dtype=float).copy()
    return TargetTruth(t=truth.t + dt, attitude=q, angular_momentum=L, rate_body=rate_body(q, L, inertia_diag))
