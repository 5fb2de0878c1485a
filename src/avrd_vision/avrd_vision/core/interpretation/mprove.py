"""MPROVE: Newton–Raphson refinement of the interpretation, eq [34]-[38], damped near critical views (MCR-84-502 §V.D).

Unknowns x = (chase position, e) with e the vector part of an error quaternion on the current attitude,
δq = (e, +√(1 − |e|²)), q = q ⊙ δq; measurements (u₁, u₂, u₃, v₁, v₂, v₃); H from eq [36]/[38] at the
current interpretation (self-starting, projection.jacobian); solve eq [34] for the step. ``passes`` passes
are made (2 by default: "about a factor of 10 each time"), then more, up to ``max_passes``, while the
RMS residual exceeds ``tol_px``. Near a critical view (two solutions about to merge, H nearly singular) a
full Newton step jumps or crawls; a step that does not lower the residual is damped (Levenberg–Marquardt)
and up to ``damped_passes`` more passes are allowed; a residual still above ``tol_px`` → "Newton not
converging" (docs/seed-digest.md §4.5).
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import canonical, dcm, qmul

from .projection import _measurement, jacobian, predict
from .result import Interpretation

MAX_COND = 1e9
"""H (scaled to pixels and metres/radians) is singular beyond this condition number."""
LAMBDA_MIN = 1e-4
"""First Levenberg–Marquardt damping (relative to diag HᵀH) when a Newton step does not lower the residual."""
MAX_DAMPING_TRIES = 12
"""λ is raised ×10 up to this many times per pass (to ~1e7) before the refinement counts as stalled."""
STALL_RATIO = 1e-3
"""A damped pass that lowers the squared residual by less than this fraction ends the refinement."""


def mprove(
    uv: np.ndarray,
    chase_attitude: np.ndarray,
    position: np.ndarray,
    q_t: np.ndarray,
    geometry: Geometry,
    focal_m: float,
    pixel_m: float,
    passes: int = 2,
    max_passes: int = 6,
    tol_px: float = 0.05,
    damped_passes: int = 40,
) -> Interpretation:
    """Newton–Raphson refinement of (position, q_t) so the predicted images match ``uv`` (eq [34]).

    Each pass takes the Newton step of eq [34] when it lowers the image residual. Near a critical view two
    solutions are about to merge: H is nearly singular there, a full Newton step can jump to another
    solution or overshoot, and convergence is slow. Then the step is damped (Levenberg–Marquardt: solve
    (HᵀH + λ diag HᵀH) Δ = Hᵀ(v_meas − v_pred), λ raised until the residual falls), which keeps the
    refinement in the start's basin and reaches the least-squares pose there; up to ``damped_passes``
    such passes are added after ``max_passes``, and the refinement stops once no step lowers the residual.
    A residual still above ``tol_px`` → "Newton not converging".
    """
    meas = _measurement(np.asarray(uv, dtype=float))
    a_c = dcm(chase_attitude)
    x = np.array(position, dtype=float)
    q = canonical(q_t)
    pred, r = predict(x, q, a_c, geometry, focal_m)
    if np.any(r[:, 0] <= 0.0) or not np.all(np.isfinite(pred)):
        return Interpretation(False, "lamp behind camera", x, q)
    f = (meas - pred) / pixel_m
    cost = float(f @ f)
    done = 0
    lam = 0.0
    hmat = None
    while True:
        residual = float(np.sqrt(cost / len(f)))
        if done >= max_passes + damped_passes or (done >= passes and residual <= tol_px):
            break
        hmat = jacobian(r, q, a_c, geometry, focal_m) / pixel_m
        if not np.all(np.isfinite(hmat)):
            return Interpretation(False, "singular H (degenerate view)", x, q, residual, done)
        hth: np.ndarray | None
        hg: np.ndarray | None
        hth = hg = None
        for _ in range(MAX_DAMPING_TRIES):
            try:
                if lam == 0.0:
                    dx = np.linalg.solve(hmat, f)
                else:
                    if hth is None:
                        hth, hg = hmat.T @ hmat, hmat.T @ f
                    assert hg is not None  # set together with hth
                    dx = np.linalg.solve(hth + lam * np.diag(np.diag(hth)), hg)
            except np.linalg.LinAlgError:
                dx = np.full(6, np.nan)
            e = dx[3:]
            if np.all(np.isfinite(dx)) and e @ e < 1.0:
                x_new = x + dx[:3]
                q_new = canonical(qmul(q, np.concatenate([e, [np.sqrt(1.0 - e @ e)]])))
                pred_new, r_new = predict(x_new, q_new, a_c, geometry, focal_m)
                if np.all(r_new[:, 0] > 0.0) and np.all(np.isfinite(pred_new)):
                    f_new = (meas - pred_new) / pixel_m
                    cost_new = float(f_new @ f_new)
                    if cost_new < cost or cost_new == 0.0:
                        stalled = cost_new > (1.0 - STALL_RATIO) * cost and lam > 0.0
                        x, q, r, f, cost = x_new, q_new, r_new, f_new, cost_new
                        lam = 0.0 if lam <= LAMBDA_MIN else lam / 10.0
                        break
            lam = LAMBDA_MIN if lam == 0.0 else 10.0 * lam
        else:
            stalled = True  # no step lowers the residual: a local least-squares minimum
        done += 1
        if stalled:
            residual = float(np.sqrt(cost / len(f)))
            break
    if not residual <= tol_px:
        return Interpretation(False, "Newton not converging", x, q, residual, done)
    if hmat is not None and np.linalg.cond(hmat) > MAX_COND:
        return Interpretation(False, "singular H (degenerate view)", x, q, residual, done)
    return Interpretation(True, "", x, q, residual, done)
