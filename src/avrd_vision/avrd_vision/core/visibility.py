"""Is a flashing lamp seen? FLASH's VALID test (410), extended to what the seed leaves to the team (§8).

FLASH only tests the field of view. A lamp is seen here when it is

1. in front of the camera (r₁ > ``min_depth``),
2. inside the image (projected at least ``fov_margin_px`` from the edge),
3. facing the camera: the direction lamp → camera is within ``aid_half_angle_deg`` of the aid normal
   (target axes), so the aid rolls out of sight as the target tumbles (§I, Fig. IV-6),
4. not hidden by the target body, modelled as the solid LDEF cylinder (|x| ≤ half length, y²+z² ≤ R²).

The first failing test names the reason.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm

from .camera import Camera, lamps_in_camera_dcm, pixels_of

MIN_DEPTH_M = 0.05
"""A lamp closer than 5 cm along the boresight (or behind) cannot be imaged."""


def segment_hits_cylinder(
    start: np.ndarray, end: np.ndarray, half_length: float, radius: float, end_clearance_m: float = 1e-3
) -> np.ndarray:
    """True where the segment start→end (rows, target axes) passes through the solid cylinder.

    The last ``end_clearance_m`` of each segment is ignored so a lamp mounted on the surface does not hide
    itself. Solved in closed form: the parameter interval inside the infinite cylinder (a quadratic in s)
    intersected with the slab |x| ≤ half length (linear in s) and with [0, s_max].
    """
    p0 = np.atleast_2d(np.asarray(start, dtype=float))
    d = np.atleast_2d(np.asarray(end, dtype=float)) - p0
    length = np.linalg.norm(d, axis=1)
    s_max = np.clip(1.0 - end_clearance_m / np.maximum(length, 1e-12), 0.0, 1.0)
    lo = np.zeros(len(d))
    hi = s_max.copy()
    # slab |x| <= half_length
    dx = d[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half_length - p0[:, 0]) / dx
        t2 = (half_length - p0[:, 0]) / dx
    parallel = np.abs(dx) < 1e-15
    inside_slab = np.abs(p0[:, 0]) <= half_length
    lo = np.where(parallel, np.where(inside_slab, lo, np.inf), np.maximum(lo, np.minimum(t1, t2)))
    hi = np.where(parallel, hi, np.minimum(hi, np.maximum(t1, t2)))
    # radial: a s² + b s + c <= 0
    a = d[:, 1] ** 2 + d[:, 2] ** 2
    b = 2.0 * (p0[:, 1] * d[:, 1] + p0[:, 2] * d[:, 2])
    c = p0[:, 1] ** 2 + p0[:, 2] ** 2 - radius**2
    disc = b * b - 4.0 * a * c
    axial = a < 1e-15
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.maximum(disc, 0.0))
        r_lo = (-b - root) / (2.0 * a)
        r_hi = (-b + root) / (2.0 * a)
    r_lo = np.where(axial, np.where(c <= 0.0, -np.inf, np.inf), np.where(disc >= 0.0, r_lo, np.inf))
    r_hi = np.where(axial, np.where(c <= 0.0, np.inf, -np.inf), np.where(disc >= 0.0, r_hi, -np.inf))
    lo = np.maximum(lo, r_lo)
    hi = np.minimum(hi, r_hi)
    return lo <= hi


def _hits_cylinder_1(p0x: float, p0y: float, p0z: float, ex: float, ey: float, ez: float, half_length: float,
                     radius: float, end_clearance_m: float = 1e-3) -> bool:
    """:func:`segment_hits_cylinder` for one segment on plain floats (the renderer's per-frame test).

    The same operations in the same order, so the same answer bit for bit (checked against the array version by
    test_visibility_exact); the only reduction, |d|, sums as numpy's row norm does: (d₀² + d₁²) + d₂².
    """
    dx, dy, dz = ex - p0x, ey - p0y, ez - p0z
    length = math.sqrt((dx * dx + dy * dy) + dz * dz)
    s_max = min(max(1.0 - end_clearance_m / max(length, 1e-12), 0.0), 1.0)
    lo, hi = 0.0, s_max
    if abs(dx) < 1e-15:  # parallel to the slab faces
        if not abs(p0x) <= half_length:
            lo = math.inf
    else:
        t1 = (-half_length - p0x) / dx
        t2 = (half_length - p0x) / dx
        lo = max(lo, min(t1, t2))
        hi = min(hi, max(t1, t2))
    a = dy * dy + dz * dz
    b = 2.0 * (p0y * dy + p0z * dz)
    c = p0y * p0y + p0z * p0z - radius**2
    disc = b * b - 4.0 * a * c
    if a < 1e-15:  # along the axis
        r_lo, r_hi = (-math.inf, math.inf) if c <= 0.0 else (math.inf, -math.inf)
    elif disc >= 0.0:
        root = math.sqrt(disc)
        r_lo, r_hi = (-b - root) / (2.0 * a), (-b + root) / (2.0 * a)
    else:
        r_lo, r_hi = math.inf, -math.inf
    return max(lo, r_lo) <= min(hi, r_hi)


@lru_cache(maxsize=64)
def _unit_normal(normal: tuple[float, ...]) -> np.ndarray:
    """The aid normal made unit (per geometry: the same numbers every frame)."""
    n = np.asarray(normal, dtype=float)
    out = n / np.linalg.norm(n)
    out.flags.writeable = False
    return out


@lru_cache(maxsize=64)
def _cos_half_angle(half_angle_deg: float) -> float:
    return float(np.cos(np.radians(half_angle_deg)))


def lamp_visibility(
    lamps: list[int] | np.ndarray,
    chase_position: np.ndarray,
    chase_attitude: np.ndarray,
    target_attitude: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    fov_margin_px: float,
    a_c: np.ndarray | None = None,
    a_t: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], np.ndarray]:
    """Visibility of the given lamps (1-based indices) from one chase/target state.

    Returns (visible (n,) bool, col (n,), row (n,), reasons, r (n, 3)): the predicted pixel position of
    every lamp in front of the camera, ``""`` or the reason it is not seen, and eq [37]'s r. ``a_c``, ``a_t``:
    ``dcm(chase_attitude)``, ``dcm(target_attitude)`` when the caller has them already.

    The tests run in the order the reasons are named; the facing and occlusion tests only for the lamps inside the
    image (a frame whose lamp is out of view, most of them on a long approach, costs no more than its projection).
    """
    idx = np.asarray(lamps, dtype=int) - 1
    h_t = geometry.lamps[idx]
    a_c = dcm(chase_attitude) if a_c is None else a_c
    a_t = dcm(target_attitude) if a_t is None else a_t
    r = lamps_in_camera_dcm(h_t, chase_position, a_c, a_t, geometry.camera_offset)
    pixels = pixels_of(r, camera)
    # camera.in_frame on plain floats (NaN, behind the camera, compares false)
    m, c_hi, r_hi = fov_margin_px, camera.width_px - 1 - fov_margin_px, camera.height_px - 1 - fov_margin_px
    reasons, in_fov = [], []
    for r1, (col_i, row_i) in zip(r[:, 0].tolist(), pixels, strict=True):
        front = r1 > MIN_DEPTH_M
        in_fov.append(front and m <= col_i <= c_hi and m <= row_i <= r_hi)
        reasons.append("out of view" if front else "lamp behind camera")
    col, row = np.array([p[0] for p in pixels], dtype=float), np.array([p[1] for p in pixels], dtype=float)
    if any(in_fov):
        # facing test and occlusion in target axes
        cam_p = np.asarray(chase_position, dtype=float) + a_c.T @ geometry.camera_offset
        cam_t = a_t @ cam_p
        to_cam = cam_t - h_t
        n = _unit_normal(tuple(float(x) for x in geometry.aid_normal))
        cos_view = (to_cam @ n) / np.maximum(np.linalg.norm(to_cam, axis=1), 1e-12)
        cos_lim = _cos_half_angle(float(geometry.aid_half_angle_deg))
        cx, cy, cz = cam_t.tolist()
        hl, rad = float(geometry.target_half_length), float(geometry.target_radius)
        for i in (i for i, inside in enumerate(in_fov) if inside):
            lx, ly, lz = h_t[i].tolist()
            if not cos_view[i] >= cos_lim:
                reasons[i] = "facing away"
            elif _hits_cylinder_1(cx, cy, cz, lx, ly, lz, hl, rad):
                reasons[i] = "occluded by target"
            else:
                reasons[i] = ""
    visible = np.array([s == "" for s in reasons])
    return visible, col, row, reasons, r
