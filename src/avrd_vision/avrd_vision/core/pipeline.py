"""The vision stage: four flash frames → centroids → ATITUD + MPROVE → NavMeasurement (DOCK 410-450).

Called by the ROS node and the no-ROS pipeline alike. One ``VisionPipeline`` per run: it owns the
camera noise generator (``np.random.Generator`` on ``SeedSequence(seed)``: the noise stream and the clutter
texture are independent children, so toggling ``clutter`` does not change the noise) and the last valid
attitude, used only to choose among the 3-point pose solutions (core.interpret). Results are therefore
deterministic for a given seed and sequence of cycles.

Any of the four flashes without a valid centroid makes the measurement invalid (the filters dead-reckon,
as after FLASH returns VALID = false); so do bad inputs (NaN states, wrong flash order, unknown lens) and
a failed interpretation. ``process`` never raises for bad input.
"""
from __future__ import annotations

import numpy as np

from avrd_common.constants import FLASH_SEQUENCE, MEASUREMENT_OFFSET
from avrd_common.geometry import Geometry
from avrd_common.types import CycleInput, LampCentroid, NavMeasurement

from ..config import VisionConfig
from .camera import Camera, make_camera
from .centroid import compensate_motion, find_centroid
from .covariance import attitude_cov, position_cov
from .exposure import AutoExposure
from .interpret import interpret
from .render import make_texture, render_flash


def _finite(*arrays: object) -> bool:
    try:
        return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
    except (TypeError, ValueError):
        return False


def check_cycle(cycle: CycleInput) -> str:
    """'' when the cycle can be imaged, else why not (bad input must not crash the stage)."""
    if cycle.lens not in ("long", "short"):
        return f"unknown lens {cycle.lens!r}"
    if len(cycle.flashes) != len(FLASH_SEQUENCE):
        return f"expected {len(FLASH_SEQUENCE)} flashes, got {len(cycle.flashes)}"
    if tuple(f.lamp for f in cycle.flashes) != FLASH_SEQUENCE:
        return f"flash order {tuple(f.lamp for f in cycle.flashes)} is not {FLASH_SEQUENCE}"
    for f in cycle.flashes:
        if not _finite(f.chase.position, f.chase.attitude, f.target.attitude):
            return f"non-finite state at flash {f.index}"
        if np.linalg.norm(f.chase.attitude) < 1e-9 or np.linalg.norm(f.target.attitude) < 1e-9:
            return f"zero quaternion at flash {f.index}"
    if cycle.imu is None or not _finite(cycle.imu.attitude) or np.linalg.norm(cycle.imu.attitude) < 1e-9:
        return "invalid IMU attitude"
    if not _finite(cycle.t0):
        return "non-finite t0"
    return ""


class VisionPipeline:
    """Render, centroid and interpret one decision cycle's four flashes."""

    def __init__(self, config: VisionConfig, geometry: Geometry, seed: int) -> None:
        self.config = config
        self.geometry = geometry
        noise_ss, texture_ss = np.random.SeedSequence(seed).spawn(2)
        self._rng = np.random.default_rng(noise_ss)
        self._cameras: dict[str, Camera] = {lens: make_camera(config, lens) for lens in ("long", "short")}
        self._texture = make_texture(self._cameras["long"], config, np.random.default_rng(texture_ss))
        self._prior: tuple[float, np.ndarray] | None = None
        self.exposure = AutoExposure(enabled=config.auto_exposure)

    def camera(self, lens: str) -> Camera:
        """The camera model for a lens (``long``/``short``)."""
        return self._cameras[lens]

    def set_attitude_prior(self, t: float, attitude: np.ndarray | None) -> None:
        """Offer a prior target attitude (e.g. the attitude-filter estimate) to pick among pose solutions."""
        self._prior = None if attitude is None or not _finite(attitude) else (float(t), np.asarray(attitude, float))

    def _prior_at(self, t: float) -> np.ndarray | None:
        if not self.config.use_prior or self._prior is None:
            return None
        t_prior, q = self._prior
        return q if abs(t - t_prior) <= self.config.prior_max_age_s else None

    def process(self, cycle: CycleInput, keep_images: bool = False) -> tuple[NavMeasurement, list[np.ndarray] | None]:
        """One cycle → (NavMeasurement at the 4th flash, the four frames if ``keep_images``)."""
        t_epoch = float(cycle.t0) + MEASUREMENT_OFFSET if _finite(cycle.t0) else float("nan")
        lens = cycle.lens if cycle.lens in ("long", "short") else "long"
        meas = NavMeasurement(cycle=cycle.cycle, t=t_epoch, valid=False, imu=cycle.imu, lens=lens)
        why = check_cycle(cycle)
        if why:
            meas.reason = why
            return meas, None

        cam = self._cameras[lens]
        texture = self._texture if self.config.clutter else None  # both lenses share the sensor
        images: list[np.ndarray] = []
        centroids: list[LampCentroid] = []
        for flash in cycle.flashes:
            image, info = render_flash(flash, self.config, cam, self.geometry, self._rng, texture,
                                       exposure=self.exposure.gain)
            c = find_centroid(image, flash.lamp, cam, self.config)
            image_last = image
            if not c.valid and info.reason:
                c.reason = f"{c.reason} ({info.reason})"
            centroids.append(c)
            if keep_images:
                images.append(image)
        meas.centroids = centroids
        frames = images if keep_images else [image_last]  # the auto-iris looks at what the camera saw
        self.exposure.update(frames)
        out_images = images if keep_images else None
        bad = [(i, c) for i, c in enumerate(centroids) if not c.valid]
        if bad:
            i, c = bad[0]
            meas.reason = f"lamp {c.lamp} (flash {i}) invalid: {c.reason}"
            return meas, out_images

        uv = compensate_motion(centroids, self.config.motion_compensation)
        res = interpret(
            uv,
            cycle.imu.attitude,
            self.geometry,
            cam.focal_m,
            cam.pixel_m,
            self.config.mprove_passes,
            self.config.mprove_max_passes,
            self.config.newton_tol_px,
            self._prior_at(t_epoch),
            self.config.ambiguity_margin_deg,
        )
        if not res.valid:
            meas.reason = res.reason
            return meas, out_images
        rng_m = float(np.linalg.norm(res.chase_position))
        meas.valid = True
        meas.chase_position = res.chase_position
        meas.target_attitude = res.target_attitude
        meas.position_cov = position_cov(rng_m, cycle.imu.attitude, self.config.yz_constant)
        meas.attitude_cov = attitude_cov(rng_m)
        self._prior = (t_epoch, res.target_attitude.copy())
        return meas, out_images
