"""The pose the filters predict for this cycle's epoch: the vision stage's prior to choose among pose solutions.

Three lamps admit up to four exact perspective solutions (P3P); MPROVE refines whichever start it is given.
The filters' estimates of the previous cycle, carried to this epoch, say which one is meant:

* **attitude** (the attitude filter's q, L and covariance, epoch t − Δt): predicted torque-free by RK2 with
  ω = I⁻¹ A(q) L (``target_inertia_diag``); the covariance of the body-frame rotation vector is 4·(Tᵀ P_qq T)
  (vector part: δq ≈ δθ/2) plus Δt² J P_LL Jᵀ (J = I⁻¹ A(q): the rate uncertainty over Δt);
* **position** (the position filter's r, v, P): r + v Δt with P_rr + Δt(P_rv + P_vr) + Δt² P_vv, plus the
  thrust of the previous command, unknown here, fired for at most 0.6 s before this epoch: at most
  ½ a Δt_f² = 0.036 m with the axial thrust on an empty chase (360 N / 1800 kg), taken as 1σ per axis.

Each term is offered only once it can discriminate: the attitude when its σ is below ``MAX_PRIOR_SIGMA`` (≈ 11°;
at start the report's PA is an uninformative 10), the position when its largest σ is below
``MAX_POSITION_SIGMA_M`` (wrong branches are metres apart only for large attitude differences). The
measurement's own R is added by the caller (it depends on the range the solution has).
"""
from __future__ import annotations

import numpy as np

from avrd_common import quaternion as qt
from avrd_common import rigid_body as rb
from avrd_common.types import AttitudeEstimate, PositionEstimate

MAX_PRIOR_SIGMA = 0.1
"""Largest quaternion-component σ (≈ 11°) at which the attitude estimate is trusted as a prior."""
MAX_POSITION_SIGMA_M = 2.0
"""Largest position σ (m, largest axis) at which the position estimate can tell pose branches apart."""
THRUST_IGNORANCE_M = 0.036
"""1σ per axis for the previous command's thrust before this epoch (module docstring)."""


def prior_from_estimate(est: AttitudeEstimate | None, max_sigma: float = MAX_PRIOR_SIGMA) -> np.ndarray | None:
    """The estimate's unit quaternion when it is valid and informative, else None."""
    if est is None or not est.valid:
        return None
    q = np.asarray(est.state[:4], dtype=float)
    var = np.diag(np.asarray(est.cov, dtype=float))[:4]
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(var))) or np.sqrt(var.max()) > max_sigma:
        return None
    return q / np.linalg.norm(q)


def predicted_attitude(est: AttitudeEstimate | None, t: float,
                       inertia_diag: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray] | None:
    """(q at ``t``, 3×3 rotation-vector covariance, rad²), or None when the estimate cannot serve."""
    q0 = prior_from_estimate(est)
    if q0 is None or est is None:
        return None
    cov = np.asarray(est.cov, dtype=float)
    L = np.asarray(est.state[4:], dtype=float)
    if not (np.all(np.isfinite(L)) and np.isfinite(t) and np.isfinite(est.t)):
        return None
    inv_i = 1.0 / np.asarray(inertia_diag, dtype=float)
    dt = max(float(t) - float(est.t), 0.0)
    q = rb.predict_attitude(q0, L, inv_i, dt)
    tm = qt.tmat(q0)
    p_theta = 4.0 * (tm.T @ cov[:4, :4] @ tm)[:3, :3]
    j = inv_i[:, None] * qt.dcm(q0)
    p_theta = p_theta + dt * dt * (j @ cov[4:, 4:] @ j.T)
    return q, 0.5 * (p_theta + p_theta.T)


def predicted_position(est: PositionEstimate | None, t: float, max_sigma_m: float = MAX_POSITION_SIGMA_M
                       ) -> tuple[np.ndarray, np.ndarray] | None:
    """(chase position at ``t``, 3×3 covariance, m²), or None when the estimate cannot serve (invalid, or its
    largest σ above ``max_sigma_m``)."""
    if est is None or not est.valid:
        return None
    x = np.asarray(est.state, dtype=float)
    p = np.asarray(est.cov, dtype=float)
    if x.shape != (6,) or p.shape != (6, 6) or not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
        return None
    dt = max(float(t) - float(est.t), 0.0) if np.isfinite(t) and np.isfinite(est.t) else 0.0
    r = x[:3] + dt * x[3:]
    prr = p[:3, :3] + dt * (p[:3, 3:] + p[3:, :3]) + dt * dt * p[3:, 3:] + THRUST_IGNORANCE_M**2 * np.eye(3)
    if np.sqrt(np.max(np.linalg.eigvalsh(0.5 * (prr + prr.T)))) > max_sigma_m:
        return None
    return r, 0.5 * (prr + prr.T)
