"""ATITUD: the closed-form first solution, scaled-orthographic (weak perspective) (MCR-84-502 §V.D).

The seed has no body for ATITUD (docs/seed-digest.md §4.5, §8); this is the project's design. The original
Phase 1/2 algorithm "did not consider perspective" (MCR-84-502 §V.D), so a scaled-orthographic
(weak-perspective) solution is used:

1. Lines of sight d_i = (1, −u_i/f, v_i/f)/‖·‖ in camera axes. A virtual camera is turned to look along
   their mean (the aid centre), which removes most of the off-axis error of weak perspective
   (projection._virtual_image).
2. In that frame the two image edges (lamp 1→3, lamp 1→2) equal s·Π R (h₃ − h₁), s·Π R (h₂ − h₁) with Π
   the two image rows, R the target→camera rotation and s = 1/depth. Each of the two image rows of sR is
   its in-plane part (a 2×2 Gram solve on the model triangle) plus k·m, m the triangle's normal; the
   equal-norm and orthogonality conditions give (k_y + i k_z)² = ‖p_z‖² − ‖p_y‖² − 2i p_y·p_z, so there
   are exactly two solutions ±, mirror images through the image plane (the classical 3-point
   weak-perspective ambiguity, Huttenlocher & Ullman 1990).
3. Range: depth = 1/s (this is "range from the lamp-1-to-lamp-3 separation" generalised to the whole
   triangle), position from the line of sight to the image of the lamp centroid; A_t = Rᵀ A_c; x from
   eq [37]: x = −A_cᵀ (t + h_c).

interpret() uses these two branches as MPROVE starts only when the P3P quartic gives none (solve.py).
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm, from_dcm

from .projection import _cross, _virtual_image, image_check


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
    out: list[tuple[np.ndarray, np.ndarray]] = []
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
