"""The projection model of MPROVE (MCR-84-502 §V.D, eq [35]-[38]): predicted images, H, lamp facing, image checks.

A lamp at r (camera axes, eq [37]) images at u = −f r₂/r₁, v = +f r₃/r₁ (the projection implied by the rows of
H, eq [36], [38]); the measurement vector is (u₁, u₂, u₃, v₁, v₂, v₃). Also here: the virtual camera of ATITUD
step 1 (atitud.py), the test that three lamp images can be interpreted at all, the cosines that say whether
each lamp faces the camera (a solution with the aid turned away cannot have been seen), and the quaternion of a
direction-cosine matrix (docs/seed-digest.md §4.5).
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import canonical, dcm

COLLINEAR_SIN = 5e-3
"""The lamp images are collinear when the image triangle's smallest sine of angle is below this."""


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


_HX: dict[bytes, np.ndarray] = {}


def _lamp_cross_matrices(lamps: np.ndarray) -> np.ndarray:
    """[h×] of every lamp, (n, 3, 3): the same for every call with one aid model (cached by its values)."""
    key = np.ascontiguousarray(lamps, dtype=float).tobytes()
    hx = _HX.get(key)
    if hx is None:
        hx = np.zeros((len(lamps), 3, 3))
        hx[:, 0, 1], hx[:, 0, 2], hx[:, 1, 2] = -lamps[:, 2], lamps[:, 1], -lamps[:, 0]
        hx[:, 1, 0], hx[:, 2, 0], hx[:, 2, 1] = lamps[:, 2], -lamps[:, 1], lamps[:, 0]
        hx.flags.writeable = False
        if len(_HX) < 64:
            _HX[key] = hx
    return hx


def jacobian(r: np.ndarray, q_t: np.ndarray, a_c: np.ndarray, geometry: Geometry, focal_m: float) -> np.ndarray:
    """H of eq [35]: rows u₁..u₃ from eq [36], v₁..v₃ from eq [38]; columns (x₁, x₂, x₃, e₁, e₂, e₃).

    Row for lamp i: (f/r₁) [−r₂/r₁, 1, 0] A_c [1₃ₓ₃ | 2 A_tᵀ [h_t×]] (horizontal),
                    (f/r₁) [ r₃/r₁, 0, −1] A_c [1₃ₓ₃ | 2 A_tᵀ [h_t×]] (vertical).
    """
    a_tt = dcm(q_t).T
    lamps = geometry.lamps
    # 2 A_tᵀ [h×] for every lamp at once: (3, 3, 3), then A_c [1 | 2 A_tᵀ [h×]] → (3 lamps, 3, 6)
    hx = _lamp_cross_matrices(lamps)
    block = np.concatenate([np.broadcast_to(a_c, (len(lamps), 3, 3)), a_c @ (2.0 * a_tt @ hx)], axis=2)
    r1, r2, r3 = r[:, 0], r[:, 1], r[:, 2]
    one, zero = np.ones_like(r1), np.zeros_like(r1)
    row_u = np.stack([-r2 / r1, one, zero], axis=1)  # (3, 3)
    row_v = np.stack([r3 / r1, zero, -one], axis=1)
    g = (focal_m / r1)[:, None]
    h = np.vstack([g * np.einsum("ij,ijk->ik", row_u, block), g * np.einsum("ij,ijk->ik", row_v, block)])
    return h


def _measurement(uv: np.ndarray) -> np.ndarray:
    """The measurement vector (u₁, u₂, u₃, v₁, v₂, v₃) of the three lamp images ``uv`` (3, 2)."""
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


def facing_cosines(position: np.ndarray, q_t: np.ndarray, a_c: np.ndarray, geometry: Geometry) -> np.ndarray:
    """cos of the angle between the aid normal and each lamp → camera direction (target axes)."""
    a_t = dcm(q_t)
    cam_t = a_t @ (np.asarray(position) + a_c.T @ geometry.camera_offset)
    to_cam = cam_t - geometry.lamps
    n = geometry.aid_normal / np.linalg.norm(geometry.aid_normal)
    return (to_cam @ n) / np.linalg.norm(to_cam, axis=1)
