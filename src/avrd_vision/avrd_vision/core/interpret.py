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
RMS residual exceeds ``tol_px``. Near a critical view (two solutions about to merge, H nearly singular) a
full Newton step jumps or crawls; a step that does not lower the residual is damped (Levenberg–Marquardt)
and up to ``damped_passes`` more passes are allowed; a residual still above ``tol_px`` → "Newton not
converging".

**Starts** (project design): three points give up to four exact perspective solutions, and ATITUD's two
weak-perspective branches do not always lead to all of them (nor to the right one: near a critical view
the true solution can lie in neither branch's Newton basin). So the starts are every solution of the
P3P quartic (Grunert; a near-real complex pair, two solutions merged by the noise, gives its real part),
each polished by MPROVE; ATITUD's branches and the prior serve only if the quartic gives nothing.

**Choosing a solution**: the six residuals cannot pick among exact solutions. Solutions for which a lamp
would be behind the camera or not facing it (the aid was seen) are dropped; among the rest the one nearest
the prior attitude (the last valid measurement, or a filter estimate) is taken, but only if every other
solution more than AMBIGUITY_SEPARATION_DEG away from it is at least ``ambiguity_margin_deg`` farther from
the prior: otherwise the prior cannot tell them apart and the measurement is invalid ("ambiguous pose"),
not a guess. Without a prior the one whose aid normal points most nearly at the camera is taken (the aid
is normally viewed nearly face-on).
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
LAMBDA_MIN = 1e-4
"""First Levenberg–Marquardt damping (relative to diag HᵀH) when a Newton step does not lower the residual."""
MAX_DAMPING_TRIES = 12
"""λ is raised ×10 up to this many times per pass (to ~1e7) before the refinement counts as stalled."""
STALL_RATIO = 1e-3
"""A damped pass that lowers the squared residual by less than this fraction ends the refinement."""
NEAR_REAL = 0.1
"""A complex pair of P3P roots v = a ± ib with |b| ≤ NEAR_REAL (1 + |a|) is kept as the start a."""
SAME_SOLUTION_DEG = 1.0
"""Refined solutions closer than this in attitude are one solution (reached from two starts)."""
AMBIGUITY_MARGIN_DEG = 10.0
"""The solution nearest the prior is taken only if every other one is farther from the prior by this (about
the prior's own error: the Table IV-1 prior is 5° per axis, ~8° in all)..."""
AMBIGUITY_SEPARATION_DEG = 3.0
"""... or within this of the nearest (two near-critical solutions about to merge: either will do)."""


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


def quat_from_dcm(a: np.ndarray) -> np.ndarray:
    """Inverse of ``dcm`` (Shepperd's method; quaternion.from_dcm goes through scipy, ~30× slower)."""
    tr = a[0, 0] + a[1, 1] + a[2, 2]
    k = int(np.argmax([tr, a[0, 0], a[1, 1], a[2, 2]]))
    if k == 0:
        w = 0.5 * np.sqrt(max(1.0 + tr, 0.0))
        q = np.array([a[1, 2] - a[2, 1], a[2, 0] - a[0, 2], a[0, 1] - a[1, 0], 4.0 * w * w])
    elif k == 1:
        x = 0.5 * np.sqrt(max(1.0 + a[0, 0] - a[1, 1] - a[2, 2], 0.0))
        q = np.array([4.0 * x * x, a[0, 1] + a[1, 0], a[0, 2] + a[2, 0], a[1, 2] - a[2, 1]])
    elif k == 2:
        y = 0.5 * np.sqrt(max(1.0 - a[0, 0] + a[1, 1] - a[2, 2], 0.0))
        q = np.array([a[0, 1] + a[1, 0], 4.0 * y * y, a[1, 2] + a[2, 1], a[2, 0] - a[0, 2]])
    else:
        z = 0.5 * np.sqrt(max(1.0 - a[0, 0] - a[1, 1] + a[2, 2], 0.0))
        q = np.array([a[0, 2] + a[2, 0], a[1, 2] + a[2, 1], 4.0 * z * z, a[0, 1] - a[1, 0]])
    return canonical(q)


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


def _virtual_image(uv: np.ndarray, focal_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(camera → virtual rotation, virtual normalised image (y, z) of each lamp): ATITUD step 1."""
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
    return vmat, dv[:, 1:] / dv[:, :1]


def image_check(uv: np.ndarray, geometry: Geometry, focal_m: float) -> str:
    """'' when the three lamp images can be interpreted, else why not (degenerate model or images)."""
    uv = np.asarray(uv, dtype=float)
    if uv.shape != (3, 2) or not np.all(np.isfinite(uv)):
        return "non-finite lamp image"
    _, img = _virtual_image(uv, focal_m)
    h = geometry.lamps
    a, b = h[2] - h[0], h[1] - h[0]
    if (a @ a) * (b @ b) - (a @ b) ** 2 < 1e-9 * (a @ a) * (b @ b):
        return "collinear lamps (aid model)"
    alpha, beta = img[2] - img[0], img[1] - img[0]
    lengths = sorted(float(np.hypot(*s)) for s in (alpha, beta, img[2] - img[1]))
    if lengths[0] < 1e-12:
        return "coincident lamp images"
    if abs(alpha[0] * beta[1] - alpha[1] * beta[0]) / (lengths[2] * lengths[1]) < COLLINEAR_SIN:
        return "collinear lamp images"
    return ""


def atitud(
    uv: np.ndarray, chase_attitude: np.ndarray, geometry: Geometry, focal_m: float
) -> tuple[list[tuple[np.ndarray, np.ndarray]], str]:
    """Closed-form weak-perspective solutions [(chase position, target quaternion)] (0 or 2) and a reason."""
    uv = np.asarray(uv, dtype=float)
    reason = image_check(uv, geometry, focal_m)
    if reason:
        return [], reason
    vmat, img = _virtual_image(uv, focal_m)
    h = geometry.lamps
    a, b = h[2] - h[0], h[1] - h[0]
    alpha, beta = img[2] - img[0], img[1] - img[0]
    gram = np.array([[a @ a, a @ b], [a @ b, b @ b]])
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


def p3p(
    uv: np.ndarray, chase_attitude: np.ndarray, geometry: Geometry, focal_m: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every perspective 3-point solution [(chase position, target quaternion)] (Grunert 1841; 0 to 4).

    With unit lines of sight j_i and depths s_i along them, the three model side lengths give
    a² = s₂² + s₃² − 2 s₂ s₃ cos α (α between j₂, j₃), b² (s₁, s₃, β), c² (s₁, s₂, γ). With s₂ = u s₁,
    s₃ = v s₁ the difference of the c² and a² equations (each divided by b²) is linear in u, so u = N(v)/D(v)
    and the c² equation becomes a quartic in v. A complex pair of roots is two solutions that have just merged
    (a near-critical view: image noise can split a double root either way), so its real part is kept as a
    start for the damped refinement, which finds the least-squares pose there. The pose is the rigid motion
    that carries the model onto the three points s_i j_i (Kabsch).
    """
    los = np.column_stack([np.ones(3), -uv[:, 0] / focal_m, uv[:, 1] / focal_m])
    los /= np.linalg.norm(los, axis=1, keepdims=True)
    h = geometry.lamps
    a2, b2, c2 = (h[1] - h[2]) @ (h[1] - h[2]), (h[0] - h[2]) @ (h[0] - h[2]), (h[0] - h[1]) @ (h[0] - h[1])
    ca, cb, cg = los[1] @ los[2], los[0] @ los[2], los[0] @ los[1]
    k = (c2 - a2) / b2
    # polynomials in v, lowest power first
    den_s = np.array([1.0, -2.0 * cb, 1.0])  # 1 + v² − 2 v cos β  (= b²/s₁²)
    num = np.array([1.0 - k, 2.0 * k * cb, -1.0 - k])  # N(v)
    den = np.array([2.0 * cg, -2.0 * ca])  # D(v)
    # c² eq. / b² times D²: N² − 2 cos γ N D + (1 − (c²/b²)(1 + v² − 2 v cos β)) D² = 0
    quartic = np.convolve(num, num)
    quartic[:4] -= 2.0 * cg * np.convolve(num, den)
    quartic += np.convolve(np.array([1.0, 0.0, 0.0]) - (c2 / b2) * den_s, np.convolve(den, den))
    if not np.all(np.isfinite(quartic)) or np.all(quartic == 0.0):
        return []
    roots = np.roots(quartic[::-1])
    roots = roots[np.abs(roots.imag) <= NEAR_REAL * (1.0 + np.abs(roots.real))]
    a_c = dcm(chase_attitude)
    centroid_t = h.mean(axis=0)
    model = h - centroid_t
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for v in np.unique(roots.real.round(12)):
        d_v = den[0] + den[1] * v
        q_s = den_s[0] + den_s[1] * v + den_s[2] * v * v
        if abs(d_v) < 1e-12 or q_s <= 0.0:
            continue
        u = (num[0] + num[1] * v + num[2] * v * v) / d_v
        s1 = np.sqrt(b2 / q_s)
        depths = np.array([s1, u * s1, v * s1])
        if np.any(depths <= 0.0):
            continue
        pts = depths[:, None] * los  # lamps in camera axes
        centroid_c = pts.mean(axis=0)
        uu, _, vt = np.linalg.svd((pts - centroid_c).T @ model)
        r_cam = uu @ np.diag([1.0, 1.0, np.linalg.det(uu @ vt)]) @ vt  # target → camera
        t_cam = centroid_c - r_cam @ centroid_t
        out.append((-a_c.T @ (t_cam + geometry.camera_offset), quat_from_dcm(r_cam.T @ a_c)))
    return out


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
        hth = hg = None
        for _ in range(MAX_DAMPING_TRIES):
            try:
                if lam == 0.0:
                    dx = np.linalg.solve(hmat, f)
                else:
                    if hth is None:
                        hth, hg = hmat.T @ hmat, hmat.T @ f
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
    ambiguity_margin_deg: float = AMBIGUITY_MARGIN_DEG,
    damped_passes: int = 40,
) -> Interpretation:
    """P3P starts (ATITUD if none), MPROVE on each, then the choice of solution (module docstring). Never raises."""
    try:
        q_c = canonical(chase_attitude)
    except ValueError:
        return Interpretation(False, "invalid chase attitude")
    if not np.all(np.isfinite(q_c)):
        return Interpretation(False, "invalid chase attitude")
    uv = np.asarray(uv, dtype=float)
    reason = image_check(uv, geometry, focal_m)
    if reason:
        return Interpretation(False, reason)
    a_c = dcm(q_c)
    cos_lim = np.cos(np.radians(geometry.aid_half_angle_deg))
    # (start, forced Newton passes): an exact P3P solution gets one polishing pass, an approximate start ``passes``
    starts = [(s, min(passes, 1)) for s in p3p(uv, q_c, geometry, focal_m)]
    prior_ok = prior_attitude is not None and bool(np.all(np.isfinite(prior_attitude)))
    if not starts:  # numerically degenerate P3P: the weak-perspective branches and the prior
        weak, reason = atitud(uv, q_c, geometry, focal_m)
        if not weak:
            return Interpretation(False, reason)
        starts = [(s, passes) for s in weak]
        pos_prior = position_for_attitude(uv, q_c, prior_attitude, geometry, focal_m) if prior_ok else None
        if pos_prior is not None:
            starts.append(((pos_prior, canonical(prior_attitude)), passes))
    good: list[Interpretation] = []
    failures: list[str] = []
    for (pos0, q0), n_passes in starts:
        if np.min(facing_cosines(pos0, q0, a_c, geometry)) < cos_lim - ATITUD_FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue  # clearly a solution with the aid turned away: save its refinement
        res = mprove(uv, q_c, pos0, q0, geometry, focal_m, pixel_m, n_passes, max(max_passes, n_passes), tol_px,
                     damped_passes)
        if not res.valid:
            failures.append(res.reason)
            continue
        if np.min(facing_cosines(res.chase_position, res.target_attitude, a_c, geometry)) < cos_lim - FACING_SLACK:
            failures.append("solution has the aid facing away")
            continue
        same = [i for i, g in enumerate(good)
                if angle_between_deg(g.target_attitude, res.target_attitude) < SAME_SOLUTION_DEG]
        if same:
            if res.residual_px < good[same[0]].residual_px:
                good[same[0]] = res
            continue  # two starts reached the same solution
        good.append(res)
    if not good:
        return Interpretation(False, failures[0] if failures else "no solution")
    if prior_ok:
        dist = [angle_between_deg(prior_attitude, g.target_attitude) for g in good]
        best = good[int(np.argmin(dist))]
        rivals = [d for g, d in zip(good, dist, strict=True) if g is not best and d - min(dist) < ambiguity_margin_deg
                  and angle_between_deg(g.target_attitude, best.target_attitude) >= AMBIGUITY_SEPARATION_DEG]
        if rivals:
            return Interpretation(
                False, f"ambiguous pose: solutions {min(dist):.1f}° and {min(rivals):.1f}° from the prior attitude",
                best.chase_position, best.target_attitude, best.residual_px, best.passes, len(good),
            )
    else:
        def frontal(g: Interpretation) -> float:
            return float(np.mean(facing_cosines(g.chase_position, g.target_attitude, a_c, geometry)))

        best = max(good, key=frontal)
    best.candidates = len(good)
    return best
