"""Synthetic 8-bit video frame for one lamp flash (the camera side of FLASH, 410; docs/seed-digest.md §8).

The seed simulates the camera only as a field-of-view test (FLASH returns U, V, VALID); a physical TV
camera was used in Phase 2. Here one frame per flash is rendered so the centroiding is exercised:

* black sky at ``background_dn``; optionally (``clutter``) the sunlit target silhouette, the convex hull
  of the two projected end circles of the LDEF cylinder, blurred by the PSF and filled with
  ``clutter_level_dn`` plus a smooth texture (fixed in the image, generated once per camera: a
  simplification, it does not move with the target surface);
* the lamp, when :func:`lamp_visibility` says it is seen, as a Gaussian PSF integrated over each pixel,
  peak brightness ``lamp_peak_dn_at_1m / range²`` with the floor ``lamp_min_peak_dn``;
* read noise and shot noise, then rounding and saturation to 0…255.

For speed only a (2·half_window+1)² window around the predicted spot gets the PSF and noise; the rest
of the frame is the noiseless background (and silhouette, drawn only in the rows it can reach). Noise comes from
the caller's Generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.special import ndtr

from avrd_common.geometry import Geometry
from avrd_common.quaternion import dcm
from avrd_common.types import FlashTruth

from ..config import VisionConfig
from .camera import Camera, lamps_in_camera_dcm, project
from .visibility import MIN_DEPTH_M, lamp_visibility


@dataclass
class RenderInfo:
    """What the renderer knows about a frame (truth, for diagnostics and tests; never used to measure)."""

    lamp: int
    visible: bool
    reason: str
    col: float  # predicted (true) sub-pixel position of the lamp
    row: float
    peak_dn: float


def make_texture(camera: Camera, config: VisionConfig, rng: np.random.Generator) -> np.ndarray:
    """Silhouette image (uint8): ``background + clutter_level`` plus a smooth random texture, full frame."""
    coarse = rng.standard_normal((max(camera.height_px // 16, 2), max(camera.width_px // 16, 2)))
    smooth: np.ndarray = cv2.resize(coarse, (camera.width_px, camera.height_px), interpolation=cv2.INTER_CUBIC)
    smooth /= max(float(np.abs(smooth).max()), 1e-12)
    img = config.background_dn + config.clutter_level_dn + config.clutter_texture_dn * smooth
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@lru_cache(maxsize=16)
def _cylinder_points(radius: float, half_length: float, n_points: int) -> np.ndarray:
    """The two end circles of the target cylinder, target axes (2·n_points, 3): the same for every frame."""
    ang = np.linspace(0.0, 2.0 * np.pi, n_points, endpoint=False)
    ring = np.stack([np.zeros_like(ang), radius * np.cos(ang), radius * np.sin(ang)], 1)
    pts = np.concatenate([ring + [half_length, 0, 0], ring - [half_length, 0, 0]])
    pts.flags.writeable = False
    return pts


def silhouette_polygon(
    flash: FlashTruth, geometry: Geometry, camera: Camera, n_points: int = 24,
    dcms: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray | None:
    """Pixel polygon (m, 2) of the projected target cylinder, or None if part of it is behind the camera.

    ``dcms``: (A_c, A_t) of the flash's chase and target attitudes, when the caller has them."""
    pts = _cylinder_points(geometry.target_radius, geometry.target_half_length, n_points)
    a_c, a_t = dcms if dcms is not None else (dcm(flash.chase.attitude), dcm(flash.target.attitude))
    r = lamps_in_camera_dcm(pts, flash.chase.position, a_c, a_t, geometry.camera_offset)
    if np.any(r[:, 0] <= MIN_DEPTH_M):
        return None
    u, v = project(r, camera.focal_m)
    col, row = camera.uv_to_pixel(u, v)
    big = 4.0 * (camera.width_px + camera.height_px)  # keep cv2's int32 maths safe
    return np.stack([np.clip(col, -big, big), np.clip(row, -big, big)], axis=1)


def _add_silhouette(image: np.ndarray, texture: np.ndarray, hull: np.ndarray, psf_sigma_px: float) -> np.ndarray:
    """The frame with the sunlit silhouette (``hull``: the convex outline, pixels × 16) blended in: the outline filled
    anti-aliased, blurred by the PSF, and the texture mixed in by that mask.

    Only the band of whole rows that the blurred mask can reach is drawn and blended (the hull's rows, plus the
    blur's reach and a margin): outside it the mask is 0 and the frame is unchanged, and inside it every operation
    is the full frame's, row for row (full rows, so OpenCV walks the same pixels the same way; the band's inner edges
    see the zeros they would see in the frame), so the result is the full-frame blend to the bit.
    """
    h = image.shape[0]
    ys = hull[:, 0, 1]
    # OpenCV's 8-bit kernel (size cvRound(6σ + 1) | 1) reaches < 3σ + 1.5 rows, the anti-aliased edge one more
    pad = math.ceil(4.0 * psf_sigma_px) + 3
    r0, r1 = max(int(ys.min()) // 16 - pad, 0), min(-(-int(ys.max()) // 16) + pad + 1, h)
    if r1 <= r0:  # the outline is above or below the frame: nothing lit
        return image
    mask: np.ndarray = np.zeros((r1 - r0, image.shape[1]), dtype=np.uint8)
    cv2.fillConvexPoly(mask, hull - np.array([0, 16 * r0], dtype=np.int32), 255, lineType=cv2.LINE_AA, shift=4)
    # the optics blur the outline too (same PSF): a soft edge leaves no staircase for the top-hat
    mask = cv2.GaussianBlur(mask, (0, 0), psf_sigma_px)
    lit = cv2.multiply(cv2.subtract(texture[r0:r1], image[r0:r1]), mask, scale=1.0 / 255.0)
    image[r0:r1] = cv2.add(image[r0:r1], lit)
    return image


@lru_cache(maxsize=16)
def _background_level(background_dn: float) -> float:
    """The sky's level in DN, as the frame stores it (rounded, 0…255)."""
    return float(np.clip(np.rint(background_dn), 0, 255))


def render_flash(
    flash: FlashTruth,
    config: VisionConfig,
    camera: Camera,
    geometry: Geometry,
    rng: np.random.Generator,
    texture: np.ndarray | None = None,
    exposure: float = 1.0,
    offset_px: tuple[float, float] | np.ndarray = (0.0, 0.0),
    dcms: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, RenderInfo]:
    """Render the frame of one flash: (H, W) uint8 image and the truth of what was drawn.

    ``exposure`` scales the lamp signal (the auto-iris of exposure.py); background and noise floor are kept.
    ``offset_px`` (col, row) moves the drawn spot off the lamp's true image (the video chain's errors,
    video_errors.py); whether the lamp is seen is decided at its true position. ``dcms``: (A_c, A_t) of the flash's
    chase and target attitudes, when the caller has them.
    """
    h, w = camera.height_px, camera.width_px
    bg = _background_level(config.background_dn)
    image: np.ndarray = np.full((h, w), bg, dtype=np.uint8)
    a_c, a_t = dcms if dcms is not None else (dcm(flash.chase.attitude), dcm(flash.target.attitude))
    if texture is not None:
        poly = silhouette_polygon(flash, geometry, camera, dcms=(a_c, a_t))
        if poly is not None:
            image = _add_silhouette(image, texture, cv2.convexHull(np.rint(poly * 16).astype(np.int32)),
                                    config.psf_sigma_px)

    visible, col, row, reasons, r_cam = lamp_visibility(
        [flash.lamp],
        flash.chase.position,
        flash.chase.attitude,
        flash.target.attitude,
        geometry,
        camera,
        config.fov_margin_px,
        a_c,
        a_t,
    )
    info = RenderInfo(flash.lamp, bool(visible[0]), reasons[0], float(col[0]), float(row[0]), 0.0)
    if not info.visible:
        return image, info

    rng_m = float(np.linalg.norm(r_cam[0]))
    peak = max(config.lamp_peak_dn_at_1m / max(rng_m, 1e-3) ** 2, config.lamp_min_peak_dn) * exposure
    info.peak_dn = peak

    hw = config.render_half_window_px
    spot_col, spot_row = info.col + float(offset_px[0]), info.row + float(offset_px[1])
    c0, r0 = int(np.rint(spot_col)), int(np.rint(spot_row))
    cs, ce = max(c0 - hw, 0), min(c0 + hw + 1, w)
    rs, re = max(r0 - hw, 0), min(r0 + hw + 1, h)
    if ce <= cs or re <= rs:  # the video chain's error put the spot off the frame: nothing to draw
        return image, info
    s = config.psf_sigma_px
    xc = np.arange(cs, ce + 1) - 0.5
    yc = np.arange(rs, re + 1) - 0.5
    gx = np.diff(ndtr((xc - spot_col) / s))
    gy = np.diff(ndtr((yc - spot_row) / s))
    signal = (peak * 2.0 * np.pi * s * s) * np.outer(gy, gx)
    window = image[rs:re, cs:ce].astype(float)
    excess = np.maximum(window - bg, 0.0) + signal
    sigma = np.sqrt(config.read_noise_dn**2 + config.shot_noise_gain * excess)
    window = window + signal + sigma * rng.standard_normal(window.shape)
    image[rs:re, cs:ce] = np.clip(np.rint(window), 0, 255).astype(np.uint8)
    return image, info
