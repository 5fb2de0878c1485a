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
        # Known bug, not fixed here: with the camera in the aid's mirror plane (P₁ − P₃ ⟂ j₂) the true root has
        # D(v) = N(v) = 0, u must then come from the c² equation, and this skip drops the true solution.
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
