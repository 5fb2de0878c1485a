"""Predicted motion compensation (the range-closing bias) and the geometric R (σ² (HᵀH)⁻¹)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from avrd_common import quaternion as qt
from avrd_common.constants import FLASH_DT
from avrd_common.geometry import Geometry
from avrd_common.types import (
    ChaseTruth,
    CycleInput,
    FlashTruth,
    ImuSample,
    PositionEstimate,
    TargetTruth,
    VisionInput,
)
from avrd_vision.config import VisionConfig
from avrd_vision.core.camera import lamps_in_camera, make_camera, project
from avrd_vision.core.interpretation.covariance import pose_covariance
from avrd_vision.core.motion import LAMP_LAGS_S, image_shifts
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.scenes import pointing_attitude

GEO = Geometry()
MODERN = VisionConfig(sensor_model="modern", focal_long_m=0.05, focal_short_m=0.0052)


def _closing_cycle(range_m: float, speed: float, cycle: int = 0) -> CycleInput:
    """The chase closing straight along the aid normal at ``speed`` m/s: four flashes with the truth of each."""
    aid = GEO.lamps.mean(axis=0)
    n = GEO.aid_normal / np.linalg.norm(GEO.aid_normal)
    x4 = aid + range_m * n
    q_c = pointing_attitude(aid - (x4 + np.array([-1.0, 0.0, 1.2])), 0.0)
    q_t = np.array([0.0, 0.0, 0.0, 1.0])
    t0 = 10.0 + cycle * 1.2333
    flashes = []
    for i, lamp in enumerate((2, 1, 3, 2)):
        lag = (3 - i) * FLASH_DT
        chase = ChaseTruth(t0 + i * FLASH_DT, x4 + speed * lag * n, -speed * n, q_c, np.zeros(3), 1900.0)
        flashes.append(FlashTruth(i, lamp, chase, TargetTruth(t0 + i * FLASH_DT, q_t, np.zeros(3), np.zeros(3))))
    lens = "long" if range_m > 15 else "short"
    return CycleInput(cycle, t0, flashes, ImuSample(t0 + 3 * FLASH_DT, q_c, np.zeros(3)), lens)


def test_the_model_shift_is_the_true_image_motion_less_the_centre_lamps_share():
    """For a pure closing motion the shift equals the true image motion of each lamp from its flash to the
    epoch, minus the centre lamp's drift interpolated to that flash (what DOCK's compensation adds)."""
    cyc = _closing_cycle(40.0, 1.5)
    ep = cyc.flashes[3]
    cam = make_camera(MODERN, cyc.lens)
    shifts = image_shifts(ep.chase.position, ep.target.attitude, ep.chase.attitude, np.zeros(3),
                          ep.chase.velocity, np.zeros(3), GEO, cam.focal_m)

    def uv(lamp: int, flash: FlashTruth) -> np.ndarray:
        u, v = project(lamps_in_camera(GEO.lamps[lamp - 1][None, :], flash.chase.position, flash.chase.attitude,
                                       flash.target.attitude, GEO.camera_offset), cam.focal_m)
        return np.array([u[0], v[0]])

    drift = uv(2, cyc.flashes[3]) - uv(2, cyc.flashes[0])
    for i, lamp in ((1, 1), (2, 3)):
        lag = LAMP_LAGS_S[lamp]
        expected = uv(lamp, ep) - uv(lamp, cyc.flashes[i]) - drift * lag / (3 * FLASH_DT)
        assert np.allclose(shifts[lamp - 1], expected, atol=1e-9 * cam.focal_m)
        assert np.linalg.norm(shifts[lamp - 1]) > 0.05 * cam.pixel_m  # the growth is there to correct
    assert np.allclose(shifts[1], 0.0)  # lamp 2 is imaged at the epoch


@pytest.mark.parametrize("range_m, speed", [(25.0, 0.8), (60.0, 2.0)])
def test_the_predicted_model_removes_the_range_closing_bias(range_m, speed):
    """Closing at ``speed``: DOCK's centre-lamp compensation measures the range long by 1-2 ṙ/30 s; with the
    filter's velocity the predicted model does not (noiseless frames: the bias alone)."""
    est = PositionEstimate(0, 0.0, np.zeros(6), np.eye(6) * 1e-4, valid=True)
    bias = {}
    for model in ("centre_lamp", "predicted"):
        cfg = dataclasses.replace(MODERN, motion_model=model, read_noise_dn=0.0, shot_noise_gain=0.0)
        stage = VisionStage(cfg, GEO, seed=1)
        cyc = _closing_cycle(range_m, speed)
        ep = cyc.flashes[3]
        n = GEO.aid_normal / np.linalg.norm(GEO.aid_normal)
        est.t = ep.chase.t - 1.2333
        est.state = np.concatenate([ep.chase.position + speed * 1.2333 * n, ep.chase.velocity])
        meas = stage.step(VisionInput(cyc, position_prior=est)).measurement
        assert meas.valid, meas.reason
        bias[model] = float((meas.chase_position - ep.chase.position) @ n)  # + = farther than the truth
    assert 1.0 < bias["centre_lamp"] / (speed * FLASH_DT) < 2.5  # the lamps' lags are 0, 1/30 and 2/30 s
    assert abs(bias["predicted"]) < 0.2 * abs(bias["centre_lamp"])


def test_the_geometric_covariance_is_sigma_squared_inverse_normal_matrix_and_knows_the_view():
    q_t = qt.IDENTITY
    aid = GEO.lamps.mean(axis=0)
    n = GEO.aid_normal / np.linalg.norm(GEO.aid_normal)
    cam = make_camera(MODERN, "long")
    x = aid + 50.0 * n
    q_c = pointing_attitude(aid - x, 0.0)
    pos1, att1 = pose_covariance(x, q_t, q_c, GEO, cam.focal_m, cam.pixel_m, 1.0)
    pos2, att2 = pose_covariance(x, q_t, q_c, GEO, cam.focal_m, cam.pixel_m, 0.1)
    assert np.allclose(pos2, 0.01 * pos1) and np.allclose(att2[:3, :3], 0.01 * att1[:3, :3])
    assert np.all(np.linalg.eigvalsh(pos1) > 0) and np.all(np.linalg.eigvalsh(att1) > 0)
    # along the line of sight (range) is the worst-determined position direction, as eq [30] vs [31] says
    w, v = np.linalg.eigh(pos1)
    assert abs(v[:, -1] @ n) > 0.95
    # the IMU's attitude error adds the line-of-sight term: variance σ² r² across the line of sight
    pos3, att3 = pose_covariance(x, q_t, q_c, GEO, cam.focal_m, cam.pixel_m, 1.0, imu_sigma_rad=1e-3)
    across = np.cross(n, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    assert across @ (pos3 - pos1) @ across == pytest.approx(1e-6 * 50.0**2, rel=0.05)
    assert np.allclose(att3[:3, :3] - att1[:3, :3], 0.25e-6 * np.eye(3))


def test_the_geometric_r_is_reported_and_needs_the_fit():
    cfg = dataclasses.replace(MODERN, reported_noise="geometric")
    cyc = _closing_cycle(40.0, 0.0)
    meas = VisionStage(cfg, GEO, seed=2).step(VisionInput(cyc)).measurement
    curves = VisionStage(MODERN, GEO, seed=2).step(VisionInput(cyc)).measurement
    assert meas.valid and not np.allclose(meas.position_cov, curves.position_cov)
    assert meas.attitude_cov[0, 0] != meas.attitude_cov[1, 1]  # roll about the line of sight ≠ tilt


@pytest.mark.parametrize("noise_range", ["estimated", "measured"])
def test_r_is_evaluated_at_the_predicted_range_unless_told_otherwise(noise_range):
    """``estimated`` (default): R from the filter's predicted range, not from the measurement's own (which would
    make a short measurement claim a small R); ``measured``: ATITUD's range."""
    cfg = dataclasses.replace(VisionConfig(sensor_model="paper"), noise_range=noise_range)
    cyc = _closing_cycle(40.0, 0.0)
    ep = cyc.flashes[3]
    far = PositionEstimate(0, ep.chase.t, np.concatenate([ep.chase.position * 1.2, np.zeros(3)]),
                           np.eye(6) * 9.0, valid=True)  # σ 3 m: too loose to choose a pose, not to give a range
    meas = VisionStage(cfg, GEO, seed=3).step(VisionInput(cyc, position_prior=far)).measurement
    assert meas.valid, meas.reason
    from avrd_common.noise_models import noise_model

    r = np.linalg.norm(far.state[:3]) if noise_range == "estimated" else np.linalg.norm(meas.chase_position)
    expected = noise_model("paper").position_cov(r, cyc.imu.attitude, "long")
    assert np.allclose(meas.position_cov, expected)
