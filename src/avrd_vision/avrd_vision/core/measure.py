"""The flight software of the vision stage: four frames → lamp centroids → pose → NavMeasurement (DOCK 410-450).

It sees only what the camera delivers (:class:`~avrd_vision.core.sensor.Frames`: the images, the lens it
commanded, the IMU sample) and the attitude prior, never the truth:

1. a centroid per frame (:func:`.centroid.find_centroid`; the flash order FLASH_SEQUENCE names the lamp);
2. motion compensation with the twice-imaged centre lamp (:func:`.centroid.compensate_motion`);
3. ATITUD + MPROVE with the P3P starts and the choice among solutions (:mod:`.interpretation`);
4. the measurement covariances of eq [19]-[20], [30]-[33] (:mod:`avrd_common.noise_models`).

Any of the four flashes without a valid centroid makes the measurement invalid (the filters dead-reckon, as
after FLASH returns VALID = false); so does a failed interpretation. The last valid attitude, or the prior
offered with :meth:`PoseMeasurer.set_attitude_prior`, chooses among the 3-point pose solutions.
"""
from __future__ import annotations

import numpy as np

from avrd_common.constants import FLASH_SEQUENCE, MEASUREMENT_OFFSET
from avrd_common.geometry import Geometry
from avrd_common.noise_models import attitude_cov, position_cov
from avrd_common.types import LampCentroid, NavMeasurement

from ..config import VisionConfig
from .camera import Camera, make_camera
from .centroid import compensate_motion, find_centroid
from .frames import Frames
from .interpretation import interpret


def _finite(*arrays: object) -> bool:
    try:
        return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
    except (TypeError, ValueError):
        return False


def invalid_lamp_reason(flash: int, c: LampCentroid) -> str:
    """Why a measurement is invalid when the centroid of ``flash`` is."""
    return f"lamp {c.lamp} (flash {flash}) invalid: {c.reason}"


class PoseMeasurer:
    """Centroids, interpretation and covariances for one cycle's frames (flight software, no truth)."""

    def __init__(self, config: VisionConfig, geometry: Geometry) -> None:
        self.config = config
        self.geometry = geometry
        self._cameras: dict[str, Camera] = {lens: make_camera(config, lens) for lens in ("long", "short")}
        self.reset()

    def reset(self) -> None:
        self._prior: tuple[float, np.ndarray] | None = None

    def set_attitude_prior(self, t: float, attitude: np.ndarray | None) -> None:
        """Offer a prior target attitude (e.g. the attitude-filter estimate) to pick among pose solutions."""
        self._prior = None if attitude is None or not _finite(attitude) else (float(t), np.asarray(attitude, float))

    def _prior_at(self, t: float) -> np.ndarray | None:
        if not self.config.use_prior or self._prior is None:
            return None
        t_prior, q = self._prior
        return q if abs(t - t_prior) <= self.config.prior_max_age_s else None

    def step(self, frames: Frames) -> NavMeasurement:
        t_epoch = frames.t0 + MEASUREMENT_OFFSET if _finite(frames.t0) else float("nan")
        meas = NavMeasurement(cycle=frames.cycle, t=t_epoch, valid=False, imu=frames.imu, lens=frames.lens)
        if frames.fault:
            meas.reason = frames.fault
            return meas
        cam = self._cameras[frames.lens]
        lamps = [find_centroid(image, lamp, cam, self.config)
                 for image, lamp in zip(frames.images, FLASH_SEQUENCE, strict=True)]
        meas.centroids = lamps
        bad = [(i, c) for i, c in enumerate(lamps) if not c.valid]
        if bad:
            meas.reason = invalid_lamp_reason(*bad[0])
            return meas
        assert frames.imu is not None  # Frames without a fault always carry the IMU sample
        uv = compensate_motion(lamps, self.config.motion_compensation)
        res = interpret(
            uv,
            frames.imu.attitude,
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
            return meas
        assert res.chase_position is not None and res.target_attitude is not None
        rng_m = float(np.linalg.norm(res.chase_position))
        meas.valid = True
        meas.chase_position = res.chase_position
        meas.target_attitude = res.target_attitude
        meas.position_cov = position_cov(rng_m, frames.imu.attitude, self.config.yz_constant)
        meas.attitude_cov = attitude_cov(rng_m)
        self._prior = (t_epoch, res.target_attitude.copy())
        return meas
