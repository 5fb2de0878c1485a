"""The flight software of the vision stage: four frames → lamp centroids → pose → NavMeasurement (DOCK 410-450).

It sees only what the camera delivers (:class:`~avrd_vision.core.sensor.Frames`: the images, the lens it
commanded, the IMU sample) and the attitude prior, never the truth:

1. a centroid per frame (:func:`.centroid.find_centroid`; the flash order FLASH_SEQUENCE names the lamp);
2. motion compensation with the twice-imaged centre lamp (:func:`.centroid.compensate_motion`), and with the
   ``predicted`` model a second solution with each lamp moved to the epoch by the estimated motion
   (:mod:`.motion`);
3. ATITUD + MPROVE with the P3P starts and the choice among solutions (:mod:`.interpretation`);
4. the measurement covariances of eq [19]-[20], [30]-[33] in form, with the sensor model's coefficients
   (``paper``: the report's; ``modern``: fitted; :mod:`avrd_common.noise_models`), or the solution's own
   geometric covariance (``reported_noise: geometric``, :mod:`.interpretation.covariance`).

The choice among pose solutions uses the filters' estimates of the previous cycle carried to this epoch
(:mod:`avrd_vision.prior`: attitude and position, each with its covariance and this measurement's R), and,
without them, the last valid measurement's attitude.

Any of the four flashes without a valid centroid makes the measurement invalid (the filters dead-reckon, as
after FLASH returns VALID = false); so does a failed interpretation. The last valid attitude, or the prior
offered with :meth:`PoseMeasurer.set_attitude_prior`, chooses among the 3-point pose solutions.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from avrd_common.constants import FLASH_SEQUENCE, MEASUREMENT_OFFSET
from avrd_common.geometry import Geometry
from avrd_common.noise_models import NoiseCurves, noise_model
from avrd_common.rigid_body import body_rate
from avrd_common.types import AttitudeEstimate, LampCentroid, NavMeasurement, PositionEstimate

from ..config import VisionConfig
from ..prior import predicted_attitude, predicted_position
from .camera import Camera, make_camera
from .centroid import compensate_motion, find_centroid
from .frames import Frames
from .interpretation import Interpretation, PosePrior, interpret, interpret_closed_form
from .interpretation.covariance import pose_covariance
from .motion import compensate_predicted, image_shifts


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
        name = config.sensor_model if config.reported_noise == "sensor" else config.reported_noise
        self.geometric = name == "geometric"
        noise = noise_model("modern" if self.geometric else name)
        if self.geometric and (noise.centroid_long is None or noise.centroid_short is None):
            raise ValueError("vision.reported_noise=geometric needs the modern camera's fitted centroid noise "
                             "(run ./avrd fit-sensor-models --only modern)")
        if noise.name in ("paper", "paper_angle", "paper_old"):  # eq [31]'s constant: text .016, listing .0016
            curves = NoiseCurves(v2_const=config.yz_constant)
            noise = dataclasses.replace(noise, long=curves, short=curves)
        self.noise = noise
        self.reset()

    def reset(self) -> None:
        self._prior: tuple[float, np.ndarray] | None = None
        self._estimates: tuple[AttitudeEstimate | None, PositionEstimate | None] = (None, None)

    def set_estimates(self, attitude: AttitudeEstimate | None, position: PositionEstimate | None) -> None:
        """The filters' estimates of the previous cycle, carried to the next epoch as the statistical prior."""
        self._estimates = (attitude, position)

    def _pose_prior(self, t: float, lens: str) -> PosePrior | None:
        """The filters' prediction at ``t`` with this measurement's R added (None: no informative term)."""
        if not self.config.use_prior:
            return None
        att_est, pos_est = self._estimates
        att = predicted_attitude(att_est, t, self.config.target_inertia_diag)
        pos = predicted_position(pos_est, t)
        if att is None and pos is None:
            return None
        rng = float(np.linalg.norm(pos[0])) if pos is not None else None
        if rng is None and pos_est is not None and np.all(np.isfinite(pos_est.state[:3])):
            rng = float(np.linalg.norm(pos_est.state[:3]))
        if rng is None:
            return None
        q_att, p_att = (att if att is not None else (None, None))
        x_pos, p_pos = (pos if pos is not None else (None, None))
        if p_att is not None:
            p_att = p_att + self.noise.rotation_variance(rng, lens) * np.eye(3)
        if p_pos is not None:
            v1, v2 = self.noise.curves(lens).position_variances(rng)
            p_pos = p_pos + np.diag([max(v1, v2)] * 3)  # R's largest variance on every axis: a loose bound
        return PosePrior(q_att, p_att, x_pos, p_pos)

    def _noise_range(self, measured_position: np.ndarray, t: float) -> float:
        """The range R is evaluated at (``vision.noise_range``): the filter's prediction, or the measured one."""
        if self.config.noise_range == "estimated":
            pos = predicted_position(self._estimates[1], t, max_sigma_m=float("inf"))
            if pos is not None:
                return float(np.linalg.norm(pos[0]))
        return float(np.linalg.norm(measured_position))

    def _relative_motion(self, frames: Frames) -> tuple[np.ndarray, np.ndarray] | None:
        """(chase velocity, primary m/s; target body rate, rad/s) from the previous cycle's estimates, for the
        predicted motion model (None without a valid position estimate: the centre-lamp model is kept)."""
        att_est, pos_est = self._estimates
        if pos_est is None or not pos_est.valid or not _finite(pos_est.state):
            return None
        w_t = np.zeros(3)
        if att_est is not None and att_est.valid and _finite(att_est.state):
            q = np.asarray(att_est.state[:4], dtype=float)
            w_t = body_rate(q / np.linalg.norm(q), att_est.state[4:], 1.0 / np.asarray(self.config.target_inertia_diag))
        return np.asarray(pos_est.state[3:6], dtype=float), w_t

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
        prior = self._pose_prior(t_epoch, frames.lens)

        def solve(uv: np.ndarray) -> Interpretation:
            assert frames.imu is not None
            if self.config.interpretation == "closed_form":
                return interpret_closed_form(uv, frames.imu.attitude, self.geometry, cam.focal_m, cam.pixel_m,
                                             self._prior_at(t_epoch), self.config.ambiguity_margin_deg)
            return interpret(uv, frames.imu.attitude, self.geometry, cam.focal_m, cam.pixel_m,
                             self.config.mprove_passes, self.config.mprove_max_passes, self.config.newton_tol_px,
                             self._prior_at(t_epoch), self.config.ambiguity_margin_deg, prior=prior)

        uv = compensate_motion(lamps, self.config.motion_compensation)
        res = solve(uv)
        motion = self._relative_motion(frames) if self.config.motion_model == "predicted" else None
        if res.valid and motion is not None and self.config.motion_compensation:
            assert res.chase_position is not None and res.target_attitude is not None
            shifts = image_shifts(res.chase_position, res.target_attitude, frames.imu.attitude,
                                  frames.imu.rate_body, motion[0], motion[1], self.geometry, cam.focal_m)
            res = solve(compensate_predicted(uv, shifts))
        if not res.valid:
            meas.reason = res.reason
            return meas
        assert res.chase_position is not None and res.target_attitude is not None
        rng_m = self._noise_range(res.chase_position, t_epoch)
        meas.valid = True
        meas.chase_position = res.chase_position
        meas.target_attitude = res.target_attitude
        meas.position_cov = self.noise.position_cov(rng_m, frames.imu.attitude, frames.lens)
        meas.attitude_cov = self.noise.attitude_cov(rng_m, frames.lens)
        if self.geometric:
            centroid = self.noise.centroid(frames.lens)
            assert centroid is not None  # checked at construction
            cov = pose_covariance(res.chase_position, res.target_attitude, frames.imu.attitude, self.geometry,
                                  cam.focal_m, cam.pixel_m, centroid.at(rng_m),
                                  np.radians(self.config.imu_attitude_sigma_deg))
            if cov is not None:
                meas.position_cov, meas.attitude_cov = cov
        self._prior = (t_epoch, res.target_attitude.copy())
        return meas
