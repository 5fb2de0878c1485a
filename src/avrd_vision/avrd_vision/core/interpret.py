"""Image interpretation: ATITUD (closed-form first solution) and MPROVE (Newton–Raphson, eq [34]-[38]).

Inputs: the three lamp images (u, v) on the focal plane at the measurement epoch, the chase attitude
from the IMU (A_c) and the lens focal length. Output: chase position in the primary frame (CVPOS) and
target attitude (QMEAS). The target centre is the primary origin.

**ATITUD** (the seed has no body, §8; this is the project's design). The original Phase 1/2 algorithm
"did not consider perspective" (§V.D), so a scaled-orthographic (weak-perspective) solution is used:

1. Lines of sight d_i = (1, −u_i/f, v_i/f)/‖·‖ in camera axes. A virtual camera is turned to look along
   their mean (the aid centre), which removes most of the off-axis error of weak perspective.
2. In that frame the two image edges (lamp 1→3, lamp 1→2) equal s·Π R (h₃ − h₁), s·Π R (h₂ − h₁) with Π
   the two image rows, R the target→camera rotation and s = 1/depth. Each of the two image rows of sR is
   its in-plane part (a 2×2 Gram solve on the model triangle) plus k·m, m the triangle's normal; the
   equal-norm and orthogonality conditions give (k_y + i k_z)² = ‖p_z‖² − ‖p_y‖² − 2i p_y·p_z, so there
   are exactly two solutions ±, mirror images through the image plane (the classical 3-point
   weak-perspective ambiguity, Huttenlocher & Ullman 1990).
3. Range: depth = 1/s (this is "range from the lamp-1-to-lamp-3 separation" generalised to the whole
   triangle), position from the line of sight to the image of the lamp centroid; A_t = Rᵀ A_c; x from
   eq [37]: x = −A_cᵀ (t + h_c).

**MPROVE** (§V.D): unknowns x = (chase position, e) with e the vector part of an error quaternion on the
current attitude, δq = (e, +√(1 − |e|²)), q = q ⊙ δq; measurements (u₁, u₂, u₃, v₁, v₂, v₃); H from eq
[36]/[38] at the current interpretation (self-starting); solve eq [34] for the step. ``passes`` passes
are made (2 by default: "about a factor of 10 each time"), then more, up to ``max_passes``, while the
RMS residual exceeds ``tol_px``; a residual still above → "Newton not converging".

**Choosing a solution** (choice): three points give up to four exact perspective solutions (P3P), so
the six residuals cannot pick one. Both ATITUD branches are refined (and, given a prior attitude, a
third start: the prior with its least-squares position); solutions for which a lamp would be behind the
camera or not facing it (the aid was seen) are dropped; among the rest the one nearest the prior attitude
(the last valid measurement, or a filter estimate) is taken, else the one whose aid normal points most
nearly at the camera (the aid is normally viewed nearly face-on).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import angle_between_deg, canonical, dcm, from_dcm, qmul

COLLINEAR_SIN = 5e-3
"""The lamp images are collinear when the image triangle's smallest sine of angle is below this."""
FACING_SLACK = 0.05
"""A refined solution may put the aid up to ~3° beyond its visible cone (image noise) and still count."""
ATITUD_FACING_SLACK = 0.35
"""An ATITUD branch whose aid faces away by more than this (in cosine, ~20°) is not refined."""
MAX_COND = 1e9
"""H (scaled to pixels and metres/radians) is singular beyond this condition number."""


@dataclass
class Interpretation:
    """Result of ATITUD + MPROVE."""

    valid: bool
    reason: str = ""
    chase_position: np.ndarray | None = None  # primary, m
    target_attitude: np.ndarray | None = None  # quaternion x, y, z, w
    residual_px: float = float("nan")  # final RMS image residual
    passes: int = 0
    candidates: int = 0  # physically admissible solutions found


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product without np.cross's per-call overhead (hot loop)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def predict(
    position: np.ndarray, q_t: np.ndarray, a_c: np.ndarray, geometry: Geometry, focal_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted measurement vector (u₁, u₂, u₃, v₁, v₂, v₃) and lamp positions r (3, 3) in camera axes."""
    a_t = dcm(q_t)
    r = (geometry.lamps @ a_t - position) @ a_c.T - geometry.camera_offset
    with np.errstate(divide="ignore", invalid="ignore"):
        meas = np.concatenate([-focal_m * r[:, 1] / r[:, 0], focal_m * r[:, 2] / r[:, 0]])
    return meas, r


def jacobian(r: np.ndarray, q_t: np.ndarray, a_c: np.ndarray, geometry: Geometry, focal_m: float) -> np.ndarray:
    """H of eq [35]: rows u₁..u₃ from eq [36], v₁..v₃ from eq [38]; columns (x₁, x₂, x₃, e₁, e₂, e₃).

    Row for lamp i: (f/r₁) [−r₂/r₁, 1, 0] A_c [1₃ₓ₃ | 2 A_tᵀ [h_t×]] (horizontal),
                    (f/r₁) [ r₃/r₁, 0, −1] A_c [1₃ₓ₃ | 2 A_tᵀ [h_t×]] (vertical).
    """
    a_tt = dcm(q_t).T
    lamps = geometry.lamps
    # 2 A_tᵀ [h×] for every lamp at once: (3, 3, 3), then A_c [1 | 2 A_tᵀ [h×]] → (3 lamps, 3, 6)
    hx = np.zeros((len(lamps), 3, 3))
    hx[:, 0, 1], hx[:, 0, 2], hx[:, 1, 2] = -lamps[:, 2], lamps[:, 1], -lamps[:, 0]
    hx[:, 1, 0], hx[:, 2, 0], hx[:, 2, 1] = lamps[:, 2], -lamps[:, 1], lamps[:, 0]
    block = np.concatenate([np.broadcast_to(a_c, (len(lamps), 3, 3)), a_c @ (2.0 * a_tt @ hx)], axis=2)
    r1, r2, r3 = r[:, 0], r[:, 1], r[:, 2]
    one, zero = np.ones_like(r1), np.zeros_like(r1)
    row_u = np.stack([-r2 / r1, one, zero], axis=1)  # (3, 3)
    row_v = np.stack([r3 / r1, zero, -one], axis=1)
    g = (focal_m / r1)[:, None]
    h = np.vstack([g * np.einsum("ij,ijk->ik", row_u, block), g * np.einsum("ij,ijk->ik", row_v, block)])
    return h


def _measurement(uv: np.ndarray) -> np.ndarray:
    return np.concatenate([uv[:, 0], uv[:, 1]])


def atitud(
    uv: np.ndarray, chase_attitude: np.ndarray, geometry: Geometry, focal_m: float
) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    """Closed-form weak-perspective solutions [(chase position, target quaternion)] (0 or 2) and a reason."""
    uv = np.asarray(uv, dtype=float)
    if uv.shape != (3, 2) or not np.all(np.isfinite(uv)):
        return [], "non-finite lamp image"
    los = np.column_stack([np.ones(3), -uv[:, 0] / focal_m, uv[:, 1] / focal_m])
    los /= np.linalg.norm(los, axis=1, keepdims=True)
    # virtual camera looking along the mean line of sight, its y axis as close to camera y as possible
    e1 = los.mean(axis=0)
    e1 /= np.linalg.norm(e1)
    e2 = np.array([0.0, 1.0, 0.0]) - e1[1] * e1
    if np.linalg.norm(e2) < 1e-9:
        e2 = np.array([0.0, 0.0, 1.0]) - e1[2] * e1
    e2 /= np.linalg.norm(e2)
    vmat = np.vstack([e1, e2, _cross(e1, e2)])  # camera → virtual
    dv = los @ vmat.T
    img = dv[:, 1:] / dv[:, :1]  # virtual normalised image coordinates (y, z)

    h = geometry.lamps
    a, b = h[2] - h[0], h[1] - h[0]
    alpha, beta = img[2] - img[0], img[1] - img[0]
    gram = np.array([[a @ a, a @ b], [a @ b, b @ b]])
    if np.linalg.det(gram) < 1e-9 * (a @ a) * (b @ b):
        return [], "collinear lamps (aid model)"
    sides = [alpha, beta, img[2] - img[1]]
    lengths = [np.linalg.norm(s) for s in sides]
    if min(lengths) < 1e-12:
        return [], "coincident lamp images"
    area2 = abs(alpha[0] * beta[1] - alpha[1] * beta[0])
    if area2 / (max(lengths) * sorted(lengths)[1]) < COLLINEAR_SIN:
        return [], "collinear lamp images"
    lam = np.linalg.solve(gram, np.array([[alpha[0], alpha[1]], [beta[0], beta[1]]]))  # columns: y, z rows
    p_y = lam[0, 0] * a + lam[1, 0] * b
    p_z = lam[0, 1] * a + lam[1, 1] * b
    m = _cross(a, b)
    m /= np.linalg.norm(m)
    w = np.sqrt(complex(p_z @ p_z - p_y @ p_y, -2.0 * (p_y @ p_z)))
    centroid_t = h.mean(axis=0)
    centroid_img = img.mean(axis=0)
    a_c = dcm(chase_attitude)
    out = []
    for sign in (1.0, -1.0):
        k_y, k_z = sign * w.real, sign * w.imag
        r_y = p_y + k_y * m
        r_z = p_z + k_z * m
        s = np.sqrt(0.5 * (r_y @ r_y + r_z @ r_z))
        if not np.isfinite(s) or s <= 0.0:
            return [], "degenerate image triangle"
        rows = np.vstack([_cross(r_y, r_z) / s**2, r_y / s, r_z / s])
        uu, _, vt = np.linalg.svd(rows)  # nearest rotation (the algebra makes rows orthonormal already)
        r_v = uu @ vt
        if np.linalg.det(r_v) < 0:
            return [], "degenerate image triangle"
        depth = 1.0 / s
        t_v = depth * np.array([1.0, centroid_img[0], centroid_img[1]]) - r_v @ centroid_t
        r_cam = vmat.T @ r_v  # target → camera
        t_cam = vmat.T @ t_v
        a_t = r_cam.T @ a_c
        position = -a_c.T @ (t_cam + geometry.camera_offset)
        out.append((position, from_dcm(a_t)))
    return out, ""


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
) -> Interpretation:
    """Newton–Raphson refinement of (position, q_t) so the predicted images match ``uv`` (eq [34])."""
    meas = _measurement(np.asarray(uv, dtype=float))
    a_c = dcm(chase_attitude)
    x = np.array(position, dtype=float)
    q = canonical(q_t)
    done = 0
    residual = np.inf
    while True:
        pred, r = predict(x, q, a_c, geometry, focal_m)
        if np.any(r[:, 0] <= 0.0) or not np.all(np.isfinite(pred)):
            return Interpretation(False, "lamp behind camera", x, q, passes=done)
        residual = float(np.sqrt(np.mean(((meas - pred) / pixel_m) ** 2)))
        if done >= max_passes or (done >= passes and residual <= tol_px):
            break
        hmat = jacobian(r, q, a_c, geometry, focal_m) / pixel_m
        if not np.all(np.isfinite(hmat)) or np.linalg.cond(hmat) > MAX_COND:
            return Interpretation(False, "singular H (degenerate view)", x, q, residual, done)
        dx = np.linalg.solve(hmat, (meas - pred) / pixel_m)
        e = dx[3:]
        if not np.all(np.isfinite(dx)) or e @ e >= 1.0:
            return Interpretation(False, "Newton not converging", x, q, residual, done)
        x = x + dx[:3]
        q = canonical(qmul(q, np.concatenate([e, [np.sqrt(1.0 - e @ e)]])))
        done += 1
    if not residual <= tol_px:
        return Interpretation(False, "Newton not converging", x, q, residual, done)
    return Interpretation(True, "", x, q, residual, done)


def facing_cosines(position: np.ndarray, q_t: np.ndarray, a_c: np.ndarray, geometry: Geometry) -> np.ndarray:
    """cos of the angle between the aid normal and each lamp → camera direction (target axes)."""
    a_t = dcm(q_t)
    cam_t = a_t @ (np.asarray(position) + a_c.T @ geometry.camera_offset)
    to_cam = cam_t - geometry.lamps
    n = geometry.aid_normal / np.linalg.norm(geometry.aid_normal)
    return (to_cam @ n) / np.linalg.norm(to_cam, axis=1)


def interpret(
    uv: np.ndarray,
    chase_attitude: np.ndarray,
    geometry: Geometry,
    focal_m: float,
    pixel_m: float,
    passes: int = 2,
    max_passes: int = 6,
    tol_px: float = 0.05,
    prior_attitude: np.ndarray | None = None,
) -> Interpretation:
    """ATITUD, MPROVE on each branch, then the choice of solution (module docstring). Never raises."""
    try:
        q_c = canonical(chase_attitude)
    except ValueError:
        return Interpretation(False, "invalid chase attitude")
    if not np.all(np.isfinite(q_c)):
        return Interpretation(False, "invalid chase attitude")
    starts, reason = atitud(uv, q_c, geometry, focal_m)
    if not starts:
        return Interpretation(False, reason)
    a_c = dcm(q_c)
    prior_ok = prior_attitude is not None and np.all(np.isfinite(prior_attitude))
    if prior_ok:
        pos_prior = position_for_attitude(uv, q_c, prior_attitude, geometry, focal_m)
        if pos_prior is not None:
            starts = [(pos_prior, canonical(prior_attitude)), *starts]
    cos_lim = np.cos(np.radians(geometry.aid_half_angle_deg))
    good: list[Interpretation] = []
    failures: list[str] = []
    for pos0, q0 in starts:
        if np.min(facing_cosines(pos0, q0, a_c, geometry)) < cos_lim - ATITUD_FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue  # clearly the mirror branch: save its refinement
        res = mprove(uv, q_c, pos0, q0, geometry, focal_m, pixel_m, passes, max_passes, tol_px)
        if not res.valid:
            failures.append(res.reason)
            continue
        if np.min(facing_cosines(res.chase_position, res.target_attitude, a_c, geometry)) < cos_lim - FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue
        if any(angle_between_deg(g.target_attitude, res.target_attitude) < 1e-3 for g in good):
            continue  # both branches converged to the same solution
        good.append(res)
    if not good:
        return Interpretation(False, failures[0] if failures else "no solution")
    if prior_ok:
        best = min(good, key=lambda g: angle_between_deg(prior_attitude, g.target_attitude))
    else:
        def frontal(g: Interpretation) -> float:
            return float(np.mean(facing_cosines(g.chase_position, g.target_attitude, a_c, geometry)))

        best = max(good, key=frontal)
    best.candidates = len(good)
    return best
