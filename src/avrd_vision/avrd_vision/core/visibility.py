"""Is a flashing lamp seen? FLASH's VALID test (410), extended to what the seed leaves to the team (§8).

FLASH only tests the field of view. A lamp is seen here when it is

1. in front of the camera (r₁ > ``min_depth``),
2. inside the image (projected at least ``fov_margin_px`` from the edge),
3. facing the camera: the direction lamp → camera is within ``aid_half_angle_deg`` of the aid normal
   (target axes), so the aid rolls out of sight as the target tumbles (§I, Fig. IV-6),
4. not hidden by the target body, modelled as the solid LDEF cylinder (|x| ≤ half length, y²+z² ≤ R²).

Each test is vectorised over the lamps; the first failing test names the reason.
"""
from __future__ import annotations

import numpy as np

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm

from .camera import Camera, lamps_in_camera, project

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


def lamp_visibility(
    lamps: list[int] | np.ndarray,
    chase_position: np.ndarray,
    chase_attitude: np.ndarray,
    target_attitude: np.ndarray,
    geometry: Geometry,
    camera: Camera,
    fov_margin_px: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], np.ndarray]:
    """Visibility of the given lamps (1-based indices) from one chase/target state.

    Returns (visible (n,) bool, col (n,), row (n,), reasons, r (n, 3)): the predicted pixel position of
    every lamp in front of the camera, ``""`` or the reason it is not seen, and eq [37]'s r.
    """
    idx = np.asarray(lamps, dtype=int) - 1
    h_t = geometry.lamps[idx]
    r = lamps_in_camera(h_t, chase_position, chase_attitude, target_attitude, geometry.camera_offset)
    u, v = project(r, camera.focal_m)
    col, row = camera.uv_to_pixel(u, v)
    front = r[:, 0] > MIN_DEPTH_M
    in_fov = front & camera.in_frame(np.nan_to_num(col, nan=-1e9), np.nan_to_num(row, nan=-1e9), fov_margin_px)
    # facing test and occlusion in target axes
    a_t = dcm(target_attitude)
    cam_p = np.asarray(chase_position, dtype=float) + dcm(chase_attitude).T @ geometry.camera_offset
    cam_t = a_t @ cam_p
    to_cam = cam_t - h_t
    n = geometry.aid_normal / np.linalg.norm(geometry.aid_normal)
    cos_view = (to_cam @ n) / np.maximum(np.linalg.norm(to_cam, axis=1), 1e-12)
    facing = cos_view >= np.cos(np.radians(geometry.aid_half_angle_deg))
    hidden = segment_hits_cylinder(
        np.repeat(cam_t[None, :], len(h_t), axis=0), h_t, geometry.target_half_length, geometry.target_radius
    )
    reasons = []
    for i in range(len(idx)):
        if not front[i]:
            reasons.append("lamp behind camera")
        elif not in_fov[i]:
            reasons.append("out of view")
        elif not facing[i]:
            reasons.append("facing away")
        elif hidden[i]:
            reasons.append("occluded by target")
        else:
            reasons.append("")
    visible = np.array([s == "" for s in reasons])
    return visible, col, row, reasons, r
