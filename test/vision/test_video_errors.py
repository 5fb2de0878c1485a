"""The paper sensor model: the 1984 video chain's error modes, and that they reach the measurement."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import facing_scene

from avrd_common.types import VisionInput
from avrd_vision.config import VisionConfig
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.core.video_errors import (
    MOUNT_SIGMA_M,
    VideoErrorModes,
    calibrated_modes,
    cycle_offsets,
    mount_displacement,
)

MODES = VideoErrorModes(tracker_px=(1.0, 2.0, 4.0, 8.0, 16.0), sync_px=(0.5,) * 5, scale=(0.01,) * 5)


def test_sizes_interpolate_in_log_range_between_the_calibration_ranges_and_hold_beyond():
    assert MODES.at(10.0) == pytest.approx((1.0, 0.5, 0.01))
    assert MODES.at(np.sqrt(10.0 * 25.0))[0] == pytest.approx(1.5)  # geometric mid-point: the mean
    zero_at_10 = dataclasses.replace(MODES, tracker_px=(0.0, 2.0, 4.0, 8.0, 16.0))
    assert zero_at_10.at(np.sqrt(10.0 * 25.0))[0] == pytest.approx(1.0)
    assert MODES.at(3.0) == MODES.at(10.0) and MODES.at(1000.0) == MODES.at(286.0)


def test_the_committed_calibration_loads_and_every_mode_is_used():
    m = calibrated_modes()
    assert m.ranges_m == (10.0, 25.0, 50.0, 100.0, 286.0)
    assert all(v >= 0 for v in (*m.tracker_px, *m.sync_px, *m.scale))
    assert all(max(v) > 0 for v in (m.tracker_px, m.sync_px, m.scale))


def test_each_mode_moves_the_pattern_the_way_its_cause_does():
    lamps = np.array([[100.0, 200.0], [140.0, 200.0], [120.0, 230.0], [100.0, 200.0]])
    centre = np.tile([118.0, 210.0], (4, 1))
    sync_only = dataclasses.replace(MODES, tracker_px=(0.0,) * 5, scale=(0.0,) * 5)
    off = cycle_offsets(sync_only, 25.0, lamps, centre, np.random.default_rng(1))
    assert np.allclose(off, off[0]) and np.linalg.norm(off[0]) > 0  # common to the four flashes: line of sight
    scale_only = dataclasses.replace(MODES, tracker_px=(0.0,) * 5, sync_px=(0.0,) * 5)
    off = cycle_offsets(scale_only, 25.0, lamps, centre, np.random.default_rng(1))
    ratio = off / (lamps - centre)
    assert np.allclose(ratio, ratio[0, 0])  # a scaling about the aid's centre: range
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    cycle_offsets(MODES, 25.0, lamps, centre, a)
    cycle_offsets(MODES, 25.0, np.zeros((4, 2)), np.zeros((4, 2)), b)
    assert a.standard_normal() == b.standard_normal()  # draws do not depend on what is seen


def test_the_mount_displacement_has_its_stated_size():
    d = np.array([mount_displacement(np.random.default_rng(k)) for k in range(4000)])
    assert np.allclose(d.std(axis=0), MOUNT_SIGMA_M, rtol=0.06)


def _scatter(sensor: str, range_m: float, n: int = 40) -> np.ndarray:
    from avrd_common.geometry import Geometry

    geometry = Geometry()
    stage = VisionStage(VisionConfig(sensor_model=sensor), geometry, seed=3)
    cycle = facing_scene(range_m, geometry, lens="long" if range_m > 15 else "short")
    errs = []
    for k in range(n):
        meas = stage.step(VisionInput(dataclasses.replace(cycle, cycle=k))).measurement
        assert meas.valid, meas.reason
        errs.append(meas.chase_position - cycle.flashes[3].chase.position)
    return np.asarray(errs)


def test_the_paper_sensor_is_much_noisier_than_the_modern_camera_through_the_same_pipeline():
    paper, modern = _scatter("paper", 25.0), _scatter("modern", 25.0)
    assert paper.std(axis=0)[1] > 5 * modern.std(axis=0)[1]
    assert 0.03 < paper.std(axis=0)[1] < 0.3  # Table IV-1 at 25 m: y/z σ 0.1 m
