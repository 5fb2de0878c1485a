"""VisionStage: end-to-end accuracy, determinism, invalid cases, motion compensation, image cadence."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import facing_scene, process, random_scene

from avrd_common.constants import CYCLE_DT, FLASH_DT
from avrd_common.quaternion import angle_between_deg, dcm, integrate_body_rate
from avrd_common.schema import ConfigError, build
from avrd_common.types import AttitudeEstimate, ChaseTruth, CycleInput, FlashTruth, ImuSample, TargetTruth, VisionInput
from avrd_vision.config import VisionConfig
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.scenes import static_cycle


def test_measurement_close_to_truth(geometry, config):
    pipe = VisionStage(config, geometry, seed=1)
    rng = np.random.default_rng(0)
    for range_m in (8.0, 60.0, 250.0):
        lens = "long" if range_m > 15 else "short"
        x, q_c, q_t = random_scene(range_m, geometry, rng)
        pipe.measurer.set_attitude_prior(0.1, q_t)
        meas, images = process(pipe, static_cycle(x, q_c, q_t, lens), keep_images=True)
        assert meas.valid, meas.reason
        assert meas.t == pytest.approx(3 * FLASH_DT)
        assert len(images) == 4 and images[0].shape == (480, 640) and images[0].dtype == np.uint8
        assert [c.lamp for c in meas.centroids] == [2, 1, 3, 2]
        err = meas.chase_position - x
        sigma = np.sqrt(np.diag(meas.position_cov))
        assert np.all(np.abs(err) < 5 * sigma + 1e-3)  # within the eq [30]-[33] covariance
        assert np.radians(angle_between_deg(meas.target_attitude, q_t)) < 5 * np.sqrt(meas.attitude_cov[0, 0])
        np.testing.assert_allclose(meas.position_cov, meas.position_cov.T)


def test_deterministic_per_seed(geometry, config):
    cycles = [facing_scene(r, geometry, cycle=i, t0=1.2333 * i) for i, r in enumerate((200.0, 150.0, 100.0))]

    def run(seed):
        pipe = VisionStage(config, geometry, seed)
        return [process(pipe, c, keep_images=True) for c in cycles]

    a, b, c = run(7), run(7), run(8)
    for (ma, ia), (mb, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ma.chase_position, mb.chase_position)
        assert all(np.array_equal(x, y) for x, y in zip(ia, ib, strict=True))
    assert not np.array_equal(a[0][0].chase_position, c[0][0].chase_position)


def test_line128_images(geometry, config):
    pipe = VisionStage(replace(config, camera="line128"), geometry, seed=2)
    meas, images = process(pipe, facing_scene(100.0, geometry), keep_images=True)
    assert meas.valid, meas.reason
    assert images[3].shape == (128, 170)


def test_clutter_still_measures(geometry, config):
    pipe = VisionStage(replace(config, clutter=True), geometry, seed=3)
    meas, images = process(pipe, facing_scene(40.0, geometry), keep_images=True)
    assert meas.valid, meas.reason
    assert np.count_nonzero(images[0] > config.background_dn + 10) > 100  # the silhouette is there
    assert np.linalg.norm(meas.chase_position - facing_scene(40.0, geometry).flashes[3].chase.position) < 0.5


def _nan_cycle(geometry):
    cyc = facing_scene(50.0, geometry)
    cyc.flashes[2].target.attitude = np.array([np.nan, 0, 0, 1.0])
    return cyc


@pytest.mark.parametrize(
    "make, reason",
    [
        (_nan_cycle, "non-finite state at flash 2"),
        (lambda g: replace(facing_scene(50.0, g), lens="zoom"), "unknown lens 'zoom'"),
        (lambda g: replace(facing_scene(50.0, g), flashes=facing_scene(50.0, g).flashes[::-1][:3]), "expected 4"),
        (lambda g: replace(facing_scene(50.0, g), imu=ImuSample(0.1, np.zeros(4), np.zeros(3))), "invalid IMU"),
        (lambda g: replace(facing_scene(50.0, g), t0=float("nan")), "non-finite t0"),
    ],
)
def test_bad_input_is_invalid_not_an_exception(geometry, config, make, reason):
    stage = VisionStage(config, geometry, 0)
    frames, _ = stage.sensor.step(make(geometry))
    assert frames.fault.startswith(reason) and frames.images == []  # the camera renders nothing
    meas = stage.measurer.step(frames)
    assert not meas.valid and meas.reason.startswith(reason)
    if reason == "non-finite t0":
        assert np.isnan(meas.t)
    else:
        assert meas.t == pytest.approx(3 * FLASH_DT)  # still stamped at the epoch t0 + 0.1 s
    # through step, on an image cycle: the same invalid measurement and no image to record
    out = VisionStage(config, geometry, 0, image_every_cycles=1).step(VisionInput(make(geometry)))
    assert not out.measurement.valid and out.measurement.reason.startswith(reason) and out.image is None


def test_lamp_behind_camera_or_out_of_view(geometry, config):
    cyc = facing_scene(50.0, geometry)
    away = static_cycle(cyc.flashes[0].chase.position, np.array([0.0, 0, 0, 1.0]), np.array([0.0, 0, 0, 1]), "long")
    meas, _ = process(VisionStage(config, geometry, 0), away)  # chase x points away from the target
    assert not meas.valid
    assert meas.reason == "lamp 2 (flash 0) invalid: no blob (lamp behind camera)"
    assert np.all(np.isnan(meas.chase_position))


def _moving_cycle(geometry, yaw_rate):
    """Chase at 120 m, camera on the aid, yawing at yaw_rate: images drift between flashes."""
    base = facing_scene(120.0, geometry)
    q3 = base.flashes[3].chase.attitude
    flashes = []
    for i, f in enumerate(base.flashes):
        q = integrate_body_rate(q3, [0.0, 0.0, -yaw_rate], (3 - i) * FLASH_DT)  # back from the epoch
        chase = ChaseTruth(f.chase.t, f.chase.position, np.zeros(3), q, np.array([0, 0, yaw_rate]), 1900.0)
        target = TargetTruth(f.chase.t, f.target.attitude, np.zeros(3), np.zeros(3))
        flashes.append(FlashTruth(i, f.lamp, chase, target))
    return CycleInput(0, 0.0, flashes, ImuSample(0.1, q3, np.array([0, 0, yaw_rate])), "long"), base


def test_motion_compensation_removes_drift(geometry, config):
    cyc, base = _moving_cycle(geometry, np.radians(1.0))  # ~6 px drift over the 0.1 s
    truth = base.flashes[3].chase.position
    q_t = base.flashes[3].target.attitude
    errs = {}
    for on in (True, False):
        pipe = VisionStage(replace(config, motion_compensation=on), geometry, seed=4)
        pipe.measurer.set_attitude_prior(0.1, q_t)
        meas, _ = process(pipe, cyc)
        assert meas.valid, meas.reason
        e_body = dcm(cyc.imu.attitude) @ (meas.chase_position - truth)
        errs[on] = (np.linalg.norm(e_body), angle_between_deg(meas.target_attitude, q_t))
    assert errs[True][0] < errs[False][0] / 3
    assert errs[True][1] < errs[False][1] / 3


def test_config_schema():
    cfg = build(VisionConfig, {"camera": "line128", "clutter": True, "yz_constant": 0.0016})
    assert cfg.camera == "line128" and cfg.yz_constant == 0.0016
    for bad in ({"camera": "hdtv"}, {"background_kernel_px": 8}, {"mprove_passes": 5, "mprove_max_passes": 3},
                {"lamp_min_peak_dn": 10.0}, {"focal_long_m": -1.0}):
        with pytest.raises(ConfigError):
            build(VisionConfig, bad)


def test_most_random_views_are_measured_with_and_without_clutter(geometry, config):
    """Render + centroid + interpretation of random 20–280 m views (the time per cycle is ./avrd bench's)."""
    rng = np.random.default_rng(5)
    cycles = [static_cycle(*random_scene(r, geometry, rng), "long") for r in rng.uniform(20, 280, 60)]
    for clutter in (False, True):
        pipe = VisionStage(replace(config, clutter=clutter), geometry, seed=5)
        for c in cycles[:5]:
            process(pipe, c)
        n_valid = sum(process(pipe, c)[0].valid for c in cycles)
        assert n_valid > 0.8 * len(cycles)


def test_step_returns_the_4th_frame_on_image_cycles_only(geometry, config):
    cycles = [facing_scene(r, geometry, cycle=k, t0=k * CYCLE_DT) for k, r in enumerate((100.0, 95.0, 90.0, 85.0))]
    stage, twin = VisionStage(config, geometry, 5, image_every_cycles=2), VisionStage(config, geometry, 5)
    assert [stage.wants_image(k) for k in range(5)] == [True, False, True, False, True]
    for cyc in cycles:
        out = stage.step(VisionInput(cyc))
        meas, frames = process(twin, cyc, keep_images=stage.wants_image(cyc.cycle))  # the same frames, by hand
        assert out.measurement.valid and out.measurement.cycle == cyc.cycle
        np.testing.assert_array_equal(out.measurement.chase_position, meas.chase_position)
        if cyc.cycle % 2 == 0:
            assert out.image is not None and out.image.shape == (480, 640)
            np.testing.assert_array_equal(out.image, frames[3])
        else:
            assert out.image is None
    never = VisionStage(config, geometry, 5)  # image_every_cycles = 0: never
    assert all(never.step(VisionInput(cyc)).image is None for cyc in cycles)


def test_step_offers_the_attitude_estimate_as_prior_before_measuring(geometry, config):
    q_t = np.array([0.0, 0.0, 0.0, 1.0])
    sure = AttitudeEstimate(0, 0.1, np.concatenate([q_t, np.zeros(3)]), np.eye(7) * 1e-4)
    vague = AttitudeEstimate(0, 0.1, np.concatenate([q_t, np.zeros(3)]), np.eye(7) * 10.0)  # PA = 10: the start
    stage = VisionStage(config, geometry, 0)
    calls = []
    offer, measure = stage.measurer.set_attitude_prior, stage.measurer.step

    def spy_offer(t, q):
        calls.append(("prior", t, q))
        offer(t, q)

    def spy_measure(frames):
        calls.append(("measure",))
        return measure(frames)

    stage.measurer.set_attitude_prior, stage.measurer.step = spy_offer, spy_measure
    cyc = facing_scene(80.0, geometry, cycle=1, t0=CYCLE_DT)
    assert stage.step(VisionInput(cyc, sure)).measurement.valid
    assert [k[0] for k in calls] == ["prior", "measure"] and calls[0][1] == 0.1
    np.testing.assert_array_equal(calls[0][2], q_t)
    calls.clear()
    stage.step(VisionInput(cyc, vague))  # not informative yet: no prior (prior_from_estimate gives None)
    assert calls[0][0] == "prior" and calls[0][2] is None
    calls.clear()
    stage.step(VisionInput(cyc))  # no attitude filter (phase2): nothing offered
    assert [k[0] for k in calls] == ["measure"]


def test_reset_and_make_vision(geometry, config):
    from avrd_common.run_config import RunConfig
    from avrd_vision.stage import make_vision

    stage = make_vision(config, RunConfig(image_every_cycles=3), seed=9)
    assert stage.image_every_cycles == 3 and stage.wants_image(3) and not stage.wants_image(4)
    cycles = [facing_scene(r, geometry, cycle=k, t0=k * CYCLE_DT) for k, r in enumerate((60.0, 55.0, 50.0))]
    first = [stage.step(VisionInput(cyc)) for cyc in cycles]
    stage.reset()
    again = [stage.step(VisionInput(cyc)) for cyc in cycles]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.measurement.chase_position, b.measurement.chase_position)
        assert (a.image is None) == (b.image is None)
        if a.image is not None:
            np.testing.assert_array_equal(a.image, b.image)
    other = make_vision(config, RunConfig(), seed=10)
    assert not np.array_equal(other.step(VisionInput(cycles[0])).measurement.chase_position,
                              first[0].measurement.chase_position)
