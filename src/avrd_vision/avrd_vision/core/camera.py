"""Pinhole camera on the chase: lamp positions in camera axes, eq [37], and image coordinates, eq [36]-[38].

The camera frame is the chase body frame translated to ``h_c`` (geometry.CAMERA_OFFSET); the boresight
is chase +x. A lamp at ``r`` (camera axes) images at focal-plane coordinates

    u = −f r₂ / r₁   (positive to the right),      v = +f r₃ / r₁   (positive up),

the projection implied by the rows of H in MPROVE (eq [36], [38]). Pixel coordinates put the optical
axis at the centre of the array ((W−1)/2, (H−1)/2); columns grow with u, rows grow downwards (−v).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from avrd_common.quaternion import dcm
from avrd_common.types import Lens

from ..config import VisionConfig

PROFILES: dict[str, tuple[int, int]] = {"broadcast": (640, 480), "line128": (170, 128)}
"""Image size (columns, rows) per camera profile: the Phase 3 broadcast camera and the Phase 2 128-line one."""


@dataclass(frozen=True)
class Camera:
    """One camera profile with one lens: focal length and the pixel grid on the focal plane."""

    focal_m: float
    width_px: int
    height_px: int
    pitch_x_m: float  # focal-plane size of a pixel along u (columns)
    pitch_y_m: float  # along v (rows)

    @property
    def cx(self) -> float:
        return (self.width_px - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height_px - 1) / 2.0

    @property
    def half_fov_h_deg(self) -> float:
        """Half of the full horizontal field of view (TPHIH of COMMON/OPTSYS), deg."""
        return float(np.degrees(np.arctan(self.width_px * self.pitch_x_m / 2.0 / self.focal_m)))

    @property
    def half_fov_v_deg(self) -> float:
        """Half of the full vertical field of view (TPHIV), deg."""
        return float(np.degrees(np.arctan(self.height_px * self.pitch_y_m / 2.0 / self.focal_m)))

    @property
    def pixel_m(self) -> float:
        """Mean pixel pitch on the focal plane, m (to express focal-plane residuals in pixels)."""
        return 0.5 * (self.pitch_x_m + self.pitch_y_m)

    def uv_to_pixel(self, u: np.ndarray | float, v: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Focal-plane (u, v), m → sub-pixel (col, row)."""
        return self.cx + np.asarray(u) / self.pitch_x_m, self.cy - np.asarray(v) / self.pitch_y_m

    def pixel_to_uv(self, col: np.ndarray | float, row: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Sub-pixel (col, row) → focal-plane (u, v), m."""
        return (np.asarray(col) - self.cx) * self.pitch_x_m, (self.cy - np.asarray(row)) * self.pitch_y_m

    def in_frame(self, col: np.ndarray, row: np.ndarray, margin_px: float) -> np.ndarray:
        """True where a pixel position lies at least ``margin_px`` inside the array."""
        col, row = np.asarray(col), np.asarray(row)
        return (
            (col >= margin_px)
            & (col <= self.width_px - 1 - margin_px)
            & (row >= margin_px)
            & (row <= self.height_px - 1 - margin_px)
        )


def make_camera(config: VisionConfig, lens: Lens) -> Camera:
    """The camera of ``config.camera`` with the ``long`` or ``short`` lens (DOCK's FOCLEN switch)."""
    if lens not in ("long", "short"):
        raise ValueError(f"unknown lens {lens!r} (expected 'long' or 'short')")
    w, h = PROFILES[config.camera]
    f = config.focal_long_m if lens == "long" else config.focal_short_m
    return Camera(f, w, h, config.sensor_width_m / w, config.sensor_height_m / h)


def lamps_in_camera(
    lamps_t: np.ndarray,
    chase_position: np.ndarray,
    chase_attitude: np.ndarray,
    target_attitude: np.ndarray,
    camera_offset: np.ndarray,
) -> np.ndarray:
    """Eq [37]: r = A_c (A_tᵀ h_t − x) − h_c for each row of ``lamps_t`` (target origin = primary origin).

    Returns (n, 3) lamp positions in camera axes.
    """
    return lamps_in_camera_dcm(lamps_t, chase_position, dcm(chase_attitude), dcm(target_attitude), camera_offset)


def lamps_in_camera_dcm(lamps_t: np.ndarray, chase_position: np.ndarray, a_c: np.ndarray, a_t: np.ndarray,
                        camera_offset: np.ndarray) -> np.ndarray:
    """:func:`lamps_in_camera` with the direction cosines A_c = dcm(chase attitude), A_t = dcm(target attitude)
    given (a caller that needs them twice for one flash builds them once)."""
    lamps_p = np.atleast_2d(lamps_t) @ a_t  # rows: A_tᵀ h_t
    return (lamps_p - np.asarray(chase_position)) @ a_c.T - np.asarray(camera_offset)


def project(r_cam: np.ndarray, focal_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq [36]-[38] projection of camera-axis points (n, 3): u = −f r₂/r₁, v = +f r₃/r₁ (NaN where r₁ ≤ 0)."""
    r = np.atleast_2d(np.asarray(r_cam, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(r[:, 0] > 0.0, r[:, 0], np.nan)
        return -focal_m * r[:, 1] / r1, focal_m * r[:, 2] / r1


def pixels_of(r_cam: np.ndarray, camera: Camera) -> list[tuple[float, float]]:
    """(col, row) of each camera-axis point (rows of ``r_cam``, (n, 3)): :func:`project` then
    :meth:`Camera.uv_to_pixel` on plain floats, the same numbers bit for bit (NaN where r₁ ≤ 0), without the array
    calls' overhead on a point or two (the renderer and the video errors do this for every flash)."""
    f, cx, cy, px, py = camera.focal_m, camera.cx, camera.cy, camera.pitch_x_m, camera.pitch_y_m
    out = []
    for r1, r2, r3 in np.atleast_2d(np.asarray(r_cam, dtype=float)).tolist():
        u, v = (-f * r2 / r1, f * r3 / r1) if r1 > 0.0 else (math.nan, math.nan)
        out.append((cx + u / px, cy - v / py))
    return out
