"""P3P: every perspective solution of three lamp images, Grunert's quartic (the starts of MPROVE, MCR-84-502 §V.D).

Three points give up to four exact perspective solutions, and ATITUD's two weak-perspective branches do not
always lead to all of them (nor to the right one), so interpret() starts MPROVE from every solution of this
quartic (solve.py; project design, docs/seed-digest.md §4.5).
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm

from .projection import quat_from_dcm

NEAR_REAL = 0.1
"""A complex pair of P3P roots v = a ± ib with |b| ≤ NEAR_REAL (1 + |a|) is kept as the start a."""
ILL_CONDITIONED = 1e-9
"""|D(v)| below this share of the |N| + |D| scale: u = N/D is not computed at all (0/0)."""
NEAR_DEGENERATE = 0.1
"""|D(v)| below this share: u = N/D is ill-conditioned, so the c² quadratic's roots are candidates too."""
SIDE_TOLERANCE = 0.05
"""A quadratic root u is kept when it satisfies the a² equation to this share of a²/s₁² (MPROVE then polishes)."""


def depth_ratios(v: float, num: np.ndarray, den: np.ndarray, s1_sq: float, a2: float, c2: float, cos_a: float,
                 cos_g: float) -> list[float]:
    """The depth ratios u = s₂/s₁ that go with the root v = s₃/s₁ (s₁² = ``s1_sq``).

    Regular case: u = N(v)/D(v), the one value the linear combination of the equations gives. Near the
    degenerate case (|D(v)| small) that quotient is ill-conditioned (0/0 at D = 0), so the roots of the c²
    equation, u² − 2u cos γ + 1 − c²/s₁² = 0, are candidates too, each kept when it also satisfies
    a²/s₁² = u² + v² − 2uv cos α (MPROVE polishes them; the choice drops duplicates).
    """
    d_v = den[0] + den[1] * v
    n_v = num[0] + num[1] * v + num[2] * v * v
    scale = abs(den[0]) + abs(den[1] * v) + abs(n_v) + 1e-300
    out = [n_v / d_v] if abs(d_v) > ILL_CONDITIONED * scale else []
    if abs(d_v) > NEAR_DEGENERATE * scale:
        return out
    disc = cos_g * cos_g - 1.0 + c2 / s1_sq
    if disc < 0.0:
        disc = 0.0  # a double root split by noise: keep its real part as a start
    for u in (cos_g + np.sqrt(disc), cos_g - np.sqrt(disc)):
        side = u * u + v * v - 2.0 * u * v * cos_a
        if abs(side - a2 / s1_sq) <= SIDE_TOLERANCE * (a2 / s1_sq):
            out.append(float(u))
    return out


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

    **The degenerate root** (:func:`depth_ratios`): with the camera in the aid's mirror plane (lamps 1 and 3
    symmetric about the plane through lamp 2 and the camera) the true root has D(v) = N(v) = 0 and u = N/D is
    0/0; near that plane it is ill-conditioned. There u comes from the c² equation itself (a quadratic in u for
    the known v), whose roots are kept when they also satisfy the a² equation: so every solution is in the set
    in every geometry (tested against OpenCV's P3P in test_interpret.py).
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
    ratios: list[tuple[float, float]] = []
    for v in np.unique(roots.real.round(12)):
        q_s = den_s[0] + den_s[1] * v + den_s[2] * v * v
        if q_s <= 0.0:
            continue
        for u in depth_ratios(float(v), num, den, b2 / q_s, a2, c2, ca, cg):
            if not any(abs(u - u0) < 1e-9 * (1 + abs(u)) and v == v0 for u0, v0 in ratios):
                ratios.append((u, float(v)))
    for u, v in ratios:
        s1 = np.sqrt(b2 / (den_s[0] + den_s[1] * v + den_s[2] * v * v))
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


_CV_FROM_CAMERA = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""OpenCV's camera axes (x right, y down, z forward) from ours (x forward, u = −f r₂/r₁, v = +f r₃/r₁)."""


def opencv_p3p(
    uv: np.ndarray, chase_attitude: np.ndarray, geometry: Geometry, focal_m: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The P3P solutions of OpenCV's two solvers (``SOLVEPNP_P3P`` and ``SOLVEPNP_AP3P``), as more starts.

    Near a critical view two or four solutions lie within a degree of each other and a quartic root may come
    out a few tenths of a degree off, in a valley where MPROVE converges slowly; OpenCV's solvers (Gao et al.
    2003; Ke & Roumeliotis 2017) are formulated differently and find those roots exactly. Union of the two
    solution sets, in our conventions; duplicates are merged after refinement (solve.py).
    """
    import cv2

    obj = np.ascontiguousarray(geometry.lamps, dtype=np.float64)
    img = np.ascontiguousarray(np.column_stack([uv[:, 0], -uv[:, 1]]) / focal_m, dtype=np.float64)
    if not np.all(np.isfinite(img)):
        return []
    a_c = dcm(chase_attitude)
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for flag in (cv2.SOLVEPNP_P3P, cv2.SOLVEPNP_AP3P):
        try:
            _, rvecs, tvecs = cv2.solveP3P(obj, img, np.eye(3), None, flags=flag)
        except cv2.error:
            continue
        for rv, tv in zip(rvecs, tvecs, strict=False):
            r_cam = _CV_FROM_CAMERA.T @ cv2.Rodrigues(rv)[0]  # target → our camera axes
            t_cam = _CV_FROM_CAMERA.T @ np.asarray(tv, dtype=float).ravel()
            if not (np.all(np.isfinite(r_cam)) and np.all(np.isfinite(t_cam))) or t_cam[0] <= 0.0:
                continue
            out.append((-a_c.T @ (t_cam + geometry.camera_offset), quat_from_dcm(r_cam.T @ a_c)))
    return out
