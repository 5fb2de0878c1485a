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

**Several aids** (issue 13 §1, :mod:`avrd_common.aids`): before the flashes, :meth:`PoseMeasurer.select_aid` commands
one aid to flash: the one most squarely facing the camera (its normal against the direction to the chase) by the
filters' prediction of this epoch (or, without a valid attitude estimate, the last valid measurement's attitude),
among those inside the visible cone, preferring an aid predicted inside the camera's field (the last IMU attitude,
the commanded lens: guidance points the camera at the docking port, so close in a side aid leaves the 10° field);
an aid whose last try failed within ``AID_RETRY_CYCLES`` cycles ranks below every other aid within the visible cone
(a dead lamp, a grazing view: the next best is tried); without any prior it keeps an aid that measured and
otherwise takes the next one, in turn. The pose is solved against that aid's lamps, which are in target body
coordinates, so the solution is the target's attitude and the chase's position as always, and R is that aid's (its
own geometry; the range to that aid's centre: the docking-face aid keeps the report's range to the target centre).
With one aid nothing of this runs.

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
from avrd_common.quaternion import dcm, integrate_body_rate
from avrd_common.rigid_body import body_rate
from avrd_common.types import AttitudeEstimate, ImuSample, LampCentroid, NavMeasurement, PositionEstimate

from ..config import VisionConfig
from ..prior import predicted_attitude, predicted_position
from .camera import Camera, lamps_in_camera, make_camera, project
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


AID_RETRY_CYCLES = 8
"""(choice) An aid whose measurement failed is tried again only after this many cycles while another visible aid
can be tried (≈ 10 s: a dead lamp costs one cycle in eight, a short occlusion little)."""


def invalid_lamp_reason(flash: int, c: LampCentroid) -> str:
    """Why a measurement is invalid when the centroid of ``flash`` is."""
    return f"lamp {c.lamp} (flash {flash}) invalid: {c.reason}"


class PoseMeasurer:
    """Centroids, interpretation and covariances for one cycle's frames (flight software, no truth)."""

    def __init__(self, config: VisionConfig, geometry: Geometry, aids: tuple[Geometry, ...] | None = None) -> None:
        """``aids``: the geometry of each docking aid (None: ``geometry``'s own, the single docking-face aid)."""
        self.config = config
        self.geometry = geometry
        self.aids = aids if aids else (geometry,)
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
        self._failed_at: dict[int, int] = {}  # aid → cycle of its last failed measurement
        self._last_position: np.ndarray | None = None  # the last valid measurement's chase position
        self._last_imu: ImuSample | None = None  # the last cycle's IMU sample (where the camera will look)
        self._last_attitude: tuple[float, np.ndarray] | None = None  # (epoch, target attitude) of the last valid one
        self._last_valid = False  # was the last measurement valid (its aid then stays while there is no prior)
        self._robin = -1  # the aid of the last measurement (taking turns without a prior)

    def select_aid(self, cycle: int, t: float, lens: str = "long") -> int:
        """The aid to command for the cycle whose epoch is ``t``, taken with ``lens`` (the lens guidance commanded;
        module docstring; 0 when there is only one)."""
        n = len(self.aids)
        if n == 1:
            return 0
        att_est, pos_est = self._estimates
        att = predicted_attitude(att_est, t, self.config.target_inertia_diag)
        q = att[0] if att is not None else None
        last = self._last_attitude
        if q is None and last is not None and abs(t - last[0]) <= self.config.prior_max_age_s:
            q = last[1]
        x = None
        if pos_est is not None and pos_est.valid and _finite(pos_est.state):
            pos = predicted_position(pos_est, t, max_sigma_m=float("inf"))
            x = pos[0] if pos is not None else None
        if x is None:
            x = self._last_position
        if q is None or x is None:  # no prior: stay on an aid that measures, else take the next one
            if not self._last_valid:
                self._robin = (self._robin + 1) % n
            return self._robin
        view = None
        imu = self._last_imu
        if imu is not None and _finite(imu.attitude, imu.rate_body, imu.t) and np.isfinite(t):
            q_c = integrate_body_rate(imu.attitude, imu.rate_body, max(t - float(imu.t), 0.0))
            view = (q_c, self._cameras[lens if lens in self._cameras else "long"])
        return choose_aid(self.aids, q, x, int(cycle), self._failed_at, view)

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
        """The measurement of ``frames`` (of the aid ``frames.aid``), remembering for :meth:`select_aid` whether
        that aid could be measured."""
        meas = self._measure(frames)
        if len(self.aids) > 1:
            if frames.imu is not None:
                self._last_imu = frames.imu
            self._last_valid, self._robin = bool(meas.valid), int(meas.aid)
            if meas.valid:
                self._failed_at.pop(meas.aid, None)
                self._last_position = np.asarray(meas.chase_position, dtype=float).copy()
                self._last_attitude = (float(meas.t), np.asarray(meas.target_attitude, dtype=float).copy())
            else:
                self._failed_at[meas.aid] = int(frames.cycle)
        return meas

    def _measure(self, frames: Frames) -> NavMeasurement:
        t_epoch = frames.t0 + MEASUREMENT_OFFSET if _finite(frames.t0) else float("nan")
        aid = int(frames.aid) if 0 <= int(frames.aid) < len(self.aids) else 0
        g = self.aids[aid]
        meas = NavMeasurement(cycle=frames.cycle, t=t_epoch, valid=False, imu=frames.imu, lens=frames.lens, aid=aid)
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
                return interpret_closed_form(uv, frames.imu.attitude, g, cam.focal_m, cam.pixel_m,
                                             self._prior_at(t_epoch), self.config.ambiguity_margin_deg)
            return interpret(uv, frames.imu.attitude, g, cam.focal_m, cam.pixel_m,
                             self.config.mprove_passes, self.config.mprove_max_passes, self.config.newton_tol_px,
                             self._prior_at(t_epoch), self.config.ambiguity_margin_deg, prior=prior,
                             refuse_frontal=self.config.frontal_choice == "refuse")

        uv = compensate_motion(lamps, self.config.motion_compensation)
        res = solve(uv)
        motion = self._relative_motion(frames) if self.config.motion_model == "predicted" else None
        if res.valid and motion is not None and self.config.motion_compensation:
            assert res.chase_position is not None and res.target_attitude is not None
            shifts = image_shifts(res.chase_position, res.target_attitude, frames.imu.attitude,
                                  frames.imu.rate_body, motion[0], motion[1], g, cam.focal_m)
            res = solve(compensate_predicted(uv, shifts))
        if not res.valid:
            meas.reason = res.reason
            return meas
        assert res.chase_position is not None and res.target_attitude is not None
        rng_m = self._noise_range(res.chase_position, t_epoch)
        if aid != 0:  # the range to this aid (the docking-face aid keeps the report's range to the target centre)
            rng_m = aid_range(rng_m, res.chase_position, res.target_attitude, g)
        meas.valid = True
        meas.chase_position = res.chase_position
        meas.target_attitude = res.target_attitude
        meas.position_cov = self.noise.position_cov(rng_m, frames.imu.attitude, frames.lens)
        meas.attitude_cov = self.noise.attitude_cov(rng_m, frames.lens)
        if self.geometric:
            centroid = self.noise.centroid(frames.lens)
            assert centroid is not None  # checked at construction
            cov = pose_covariance(res.chase_position, res.target_attitude, frames.imu.attitude, g,
                                  cam.focal_m, cam.pixel_m, centroid.at(rng_m),
                                  np.radians(self.config.imu_attitude_sigma_deg))
            if cov is not None:
                meas.position_cov, meas.attitude_cov = cov
        self._prior = (t_epoch, res.target_attitude.copy())
        return meas


def facing_cosines(aids: tuple[Geometry, ...], q_t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Per aid: the cosine between its normal and the direction from its lamps' centre to the chase at ``x``
    (primary), the target at attitude ``q_t`` (1: head-on)."""
    chase_t = dcm(q_t) @ np.asarray(x, dtype=float)
    out = np.empty(len(aids))
    for i, g in enumerate(aids):
        d = chase_t - g.lamps.mean(axis=0)
        n = g.aid_normal / np.linalg.norm(g.aid_normal)
        out[i] = float(n @ d) / max(float(np.linalg.norm(d)), 1e-9)
    return out


FIELD_MARGIN = 0.8
"""An aid counts as in the field when its lamps are predicted inside this fraction of the half-field (the prior's
pointing and the chase's turn over a cycle are not exact)."""


def in_field(aids: tuple[Geometry, ...], q_t: np.ndarray, x: np.ndarray, q_c: np.ndarray, cam: Camera) -> np.ndarray:
    """Per aid: are its three lamps predicted in front of the camera and inside ``FIELD_MARGIN`` of its field, the
    chase at ``x`` with attitude ``q_c``, the target at ``q_t``?"""
    half_u = FIELD_MARGIN * 0.5 * cam.width_px * cam.pitch_x_m
    half_v = FIELD_MARGIN * 0.5 * cam.height_px * cam.pitch_y_m
    out = np.zeros(len(aids), dtype=bool)
    for i, g in enumerate(aids):
        r = lamps_in_camera(g.lamps, x, q_c, q_t, g.camera_offset)
        if np.all(r[:, 0] > 0.0):
            u, v = project(r, cam.focal_m)
            out[i] = bool(np.all(np.abs(u) < half_u) and np.all(np.abs(v) < half_v))
    return out


def choose_aid(aids: tuple[Geometry, ...], q_t: np.ndarray, x: np.ndarray, cycle: int,
               failed_at: dict[int, int], view: tuple[np.ndarray, Camera] | None = None) -> int:
    """The aid most squarely facing the chase: first the aids inside the visible cone, then (``view`` = the chase's
    predicted attitude and the camera of the commanded lens) those predicted inside the camera's field, then those
    that did not fail within ``AID_RETRY_CYCLES``, then the most squarely facing (the cosine to 0.01: aids within a
    few degrees of each other, such as the two on the docking face, tie); ties go to the lower id (the docking-face
    aid first)."""
    cos = facing_cosines(aids, q_t, x)
    cos_lim = np.cos(np.radians(aids[0].aid_half_angle_deg))
    seen = in_field(aids, q_t, x, view[0], view[1]) if view is not None else np.ones(len(aids), dtype=bool)

    def key(i: int) -> tuple[bool, bool, bool, float, int]:
        recent = i in failed_at and cycle - failed_at[i] <= AID_RETRY_CYCLES
        return (bool(cos[i] < cos_lim), not bool(seen[i]), recent, -round(float(cos[i]), 2), i)

    return min(range(len(aids)), key=key)


def aid_range(centre_range: float, chase_position: np.ndarray, target_attitude: np.ndarray, g: Geometry) -> float:
    """The range to aid ``g``'s lamps' centre: ``centre_range`` (the range to the target centre R is otherwise
    evaluated at) corrected by the aid's offset as the measured pose places it."""
    x = np.asarray(chase_position, dtype=float)
    to_aid = float(np.linalg.norm(g.lamps.mean(axis=0) @ dcm(target_attitude) - x))
    return max(centre_range + to_aid - float(np.linalg.norm(x)), 1e-3)
