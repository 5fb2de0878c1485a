"""Torque-free target attitude dynamics of the attitude filter: PRPESA ("4E0"), CMPCD, eq [1]-[18].

State x = [q₁ q₂ q₃ q₄ L₁ L₂ L₃]: q the target attitude relative to primary (scalar last), L the angular
momentum in the primary frame (constant: torque-free, known inertia).

    q̇ = ½ q ⊙ [ω; 0],  ω = J L,  J = I⁻¹ A_t(q)  (eq [3], [8], [15]);   L̇ = 0.

``A_t(q)`` is :func:`avrd_common.quaternion.dcm`, used *unnormalised* (``(q4² − q·q)I + 2qqᵀ − 2q4[q×]``) so
that the D_i of eq [10]-[13] are exactly ½ ∂A_t/∂q_i and F of eq [18] is exactly ∂ẋ/∂x of this function.

Choices where the seed is unclear:

* eq [18]: the digest's corrected block layout (top rows ``[W₁ W₂ W₃ W₄] + ½Ω | ½ q⊙[j_i; 0]``, bottom rows 0).
* eq [5]: the OCR puts q̂ in front of ⊙ in k₂. Default ``"heun"`` uses the predictor q_t there (a true Heun /
  RK2 step); ``"as_printed"`` keeps the OCR form (its k₂ rotates the *old* attitude by the new body rate). Both
  renormalise as eq [4], [6]. Measured against solve_ivp (rtol 1e-10) over 300 s at 4000 deg/h, both are 2nd
  order at these rates and Heun's error is 4× smaller (7e-5 vs 2.8e-4 rad with one step per cycle).
* Sub-stepping: the report propagates once per cycle (STEP = 1.2333 s). At 4000 deg/h (0.0194 rad/s, 0.024 rad
  per cycle) one Heun step per cycle accumulates 7e-5 rad (0.004°) over a 300 s dead-reckoning leg, 100× below the
  best attitude σ of Table IV-1 (0.36°), and the truncation of eq [2] is (ωΔt)³/6 ≈ 2e-6; so the default
  ``max_step_s`` = 1.25 s keeps the report's one step per cycle. A smaller ``max_step_s`` splits Δt into
  ⌈Δt / max_step⌉ equal steps (error ∝ step², e.g. 2.8e-6 rad at 0.25 s) for faster tumbles; Φ of eq [2] is
  then applied per sub-step with F re-evaluated at each sub-step's start (eq [1]), and Q is pro-rated per sub-step
  so the noise added per CYCLE_DT does not depend on the sub-step.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from avrd_common import constants as c
from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.rigid_body import Rk2Form


def cmpcd(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """CMPCD: C (4×3) of eq [9] and D (4, 3, 3) = D₁…D₄ of eq [10]-[13]."""
    q1, q2, q3, q4 = np.asarray(q, dtype=float).tolist()  # floats: the same values, arrays built faster
    cm = np.array([[q4, -q3, q2], [q3, q4, -q1], [-q2, q1, q4], [-q1, -q2, -q3]])
    d = np.array(
        [
            [[q1, q2, q3], [q2, -q1, q4], [q3, -q4, -q1]],
            [[-q2, q1, -q4], [q1, q2, q3], [q4, q3, -q2]],
            [[-q3, q4, q1], [-q4, -q3, q2], [q1, q2, q3]],
            [[q4, q3, -q2], [-q3, q4, q1], [q2, -q1, q4]],
        ]
    )
    return cm, d


def omega_matrix(w: ArrayLike) -> np.ndarray:
    """Ω of eq [16]: ``q ⊙ [ω; 0] == Ω q``."""
    w1, w2, w3 = np.asarray(w, dtype=float).tolist()
    return np.array([[0.0, w3, -w2, w1], [-w3, 0.0, w1, w2], [w2, -w1, 0.0, w3], [-w1, -w2, -w3, 0.0]])


def body_rate(q: ArrayLike, L: ArrayLike, inertia_inv: np.ndarray) -> np.ndarray:
    """ω = I⁻¹ A_t(q) L (eq [8], [15]), body axes (``inertia_inv`` the diagonal 3×3 I⁻¹)."""
    return rb.body_rate(q, L, np.diag(inertia_inv))


def attitude_rate(x: ArrayLike, inertia_inv: np.ndarray) -> np.ndarray:
    """ẋ = [½ q ⊙ [I⁻¹ A_t(q) L; 0]; 0₃] (the function eq [1] differentiates)."""
    x = np.asarray(x, dtype=float)
    q, L = x[:4], x[4:]
    w = body_rate(q, L, inertia_inv)
    return np.concatenate([0.5 * qt.qmul(q, np.append(w, 0.0)), np.zeros(3)])


def jacobian(x: ArrayLike, inertia_inv: np.ndarray) -> np.ndarray:
    """F = ∂ẋ/∂x (7×7) at x, assembled as eq [18] from eq [8]-[17]."""
    x = np.asarray(x, dtype=float)
    q, L = x[:4], x[4:]
    j = inertia_inv @ qt.dcm(q)  # [8]
    cm, d = cmpcd(q)  # [9]-[13]
    b = cm @ inertia_inv  # [14]
    w = j @ L  # [15]
    big_w = np.einsum("ij,kjl,l->ik", b, d, L)  # [17]: column k = B D_k L
    f = np.zeros((7, 7))
    f[:4, :4] = big_w + 0.5 * omega_matrix(w)  # [16], [18]
    f[:4, 4:] = 0.5 * cm @ j  # columns ½ q ⊙ [j_i; 0]
    return f


def transition(f: np.ndarray, dt: float) -> np.ndarray:
    """Φ ≈ 1 + Δt F + ½ Δt² F² (eq [2])."""
    return np.eye(f.shape[0]) + dt * f + 0.5 * dt * dt * (f @ f)


def rk2_step(q: ArrayLike, L: ArrayLike, inertia_inv: np.ndarray, dt: float, form: Rk2Form = "heun") -> np.ndarray:
    """One RK2 step of the quaternion, eq [3]-[6], renormalised (sign kept): :func:`rigid_body.rk2_attitude_step`."""
    return rb.rk2_attitude_step(q, L, np.diag(inertia_inv), dt, form)


def n_substeps(dt: float, max_step: float) -> int:
    """Number of equal RK2 sub-steps for an interval ``dt``."""
    return max(1, math.ceil(dt / max_step - 1e-9))


def prpesa(
    x: ArrayLike,
    p: np.ndarray,
    dt: float,
    inertia_inv: np.ndarray,
    q_per_cycle: np.ndarray,
    max_step: float = 1.25,
    form: Rk2Form = "heun",
) -> tuple[np.ndarray, np.ndarray]:
    """PRPESA: propagate the attitude estimate and covariance over ``dt`` (eq [1]-[7]).

    ``q_per_cycle`` is the diagonal Q of eq [7] per CYCLE_DT; each sub-step h adds Q·h/CYCLE_DT.
    Returns new arrays; the inputs are not modified.
    """
    x = np.array(x, dtype=float)
    p = np.array(p, dtype=float)
    if dt <= 0.0:
        return x, p
    n = n_substeps(dt, max_step)
    h = dt / n
    qh = np.diag(np.asarray(q_per_cycle, dtype=float)) * (h / c.CYCLE_DT)
    for _ in range(n):
        phi = transition(jacobian(x, inertia_inv), h)
        p = phi @ p @ phi.T + qh
        x[:4] = rk2_step(x[:4], x[4:], inertia_inv, h, form)
    return x, 0.5 * (p + p.T)
