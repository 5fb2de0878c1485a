"""Faults of the docking aid and the camera (issue 12 §1): dead and dim lamps, lost frames, a blackout.

Pure (no ROS). The faults live in the camera sensor model (CameraSensor): the flight software only gets worse
frames. Each fault is compared with a healthy camera of the same seed: it changes the frames it breaks and no
other (the pixel-noise stream stays aligned), and a section at its defaults changes nothing.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import facing_scene

from avrd_common.constants import CYCLE_DT
from avrd_common.faults import FaultsConfig
from avrd_vision.core.measure import PoseMeasurer
from avrd_vision.core.pipeline import VisionStage, annotate
from avrd_vision.core.sensor import CameraSensor


def _cycles(geometry, n: int, range_m: float = 200.0, lens: str = "long"):
    return [facing_scene(range_m, geometry, lens=lens, cycle=k, t0=k * CYCLE_DT) for k in range(n)]


def _frames(sensor: CameraSensor, cycles) -> list[tuple[list[np.ndarray], list[str]]]:
    out = []
    for ci in cycles:
        frames, notes = sensor.step(ci)
        out.append((frames.images, notes))
    return out


def _measure(config, geometry, faults, cycle):
    stage = VisionStage(config, geometry, seed=4, faults=faults)
    frames, notes = stage.sensor.step(cycle)
    meas = stage.measurer.step(frames)
    annotate(meas, notes)
    return meas


def test_faults_at_their_defaults_change_nothing_bit_for_bit(geometry, config):
    cycles = _cycles(geometry, 3, 30.0) + _cycles(geometry, 2, 8.0, lens="short")
    a = _frames(CameraSensor(config, geometry, 7), cycles)
    b = _frames(CameraSensor(config, geometry, 7, faults=FaultsConfig()), cycles)
    assert all(np.array_equal(x, y) for (fa, _), (fb, _) in zip(a, b, strict=True) for x, y in zip(fa, fb, strict=True))


def test_a_dead_lamp_never_lights_and_the_other_frames_are_untouched(geometry, config):
    cycles = _cycles(geometry, 3)
    healthy = _frames(CameraSensor(config, geometry, 2), cycles)
    dead = _frames(CameraSensor(config, geometry, 2, faults=FaultsConfig(dead_lamps=(2,))), cycles)
    bg = config.background_dn
    for (fh, _), (fd, notes) in zip(healthy, dead, strict=True):
        for k, lamp in enumerate((2, 1, 3, 2)):
            if lamp == 2:
                assert fh[k].max() > bg + 30 and fd[k].max() < bg + 6 * config.read_noise_dn  # noise only
                assert notes[k] == "lamp dead (fault)"
            else:
                assert np.array_equal(fh[k], fd[k]) and notes[k] == ""
    meas = _measure(config, geometry, FaultsConfig(dead_lamps=(2,)), cycles[0])
    assert not meas.valid and "lamp dead (fault)" in meas.reason
    assert _measure(config, geometry, FaultsConfig(), cycles[0]).valid


def test_dim_lamps_scale_the_signal_and_are_lost_far_out_but_seen_close_in(geometry, config):
    quiet = dataclasses.replace(config, read_noise_dn=0.0, shot_noise_gain=0.0)
    ci = _cycles(geometry, 1)[0]  # 200 m: the far lamp's floor brightness, 45 DN
    (full, _), = _frames(CameraSensor(quiet, geometry, 1), [ci])
    (half, _), = _frames(CameraSensor(quiet, geometry, 1, faults=FaultsConfig(dim_lamps_factor=0.5)), [ci])
    for f, h in zip(full, half, strict=True):
        s_full, s_half = (float((img.astype(float) - quiet.background_dn).sum()) for img in (f, h))
        assert s_half == pytest.approx(0.5 * s_full, rel=0.05)
    assert _measure(config, geometry, FaultsConfig(dim_lamps_factor=0.5), ci).valid  # 22 DN: above the threshold
    far = _measure(config, geometry, FaultsConfig(dim_lamps_factor=0.3), ci)  # 13.5 DN: below it
    assert not far.valid and "lamp dimmed ×0.3 (fault)" in far.reason
    close = _measure(config, geometry, FaultsConfig(dim_lamps_factor=0.3), facing_scene(12.0, geometry, lens="short"))
    assert close.valid, close.reason
    one = _measure(config, geometry, FaultsConfig(dim_lamps_factor=(1.0, 1.0, 0.2)), ci)
    assert not one.valid and "lamp 3" in one.reason  # a factor per lamp


def test_lost_frames_are_black_drawn_from_their_own_stream(geometry, config):
    cycles = _cycles(geometry, 60)
    healthy = _frames(CameraSensor(config, geometry, 5), cycles)
    lossy = _frames(CameraSensor(config, geometry, 5, faults=FaultsConfig(frame_drop_probability=0.3)), cycles)
    lost = 0
    for (fh, _), (fl, notes) in zip(healthy, lossy, strict=True):
        for k in range(4):
            if notes[k] == "frame lost (fault)":
                lost += 1
                assert not fl[k].any()  # a black frame: no video at all
            else:
                assert np.array_equal(fh[k], fl[k]) and notes[k] == ""
    assert 0.2 < lost / 240 < 0.4
    again = _frames(CameraSensor(config, geometry, 5, faults=FaultsConfig(frame_drop_probability=0.3)), cycles)
    assert [n for _, n in again] == [n for _, n in lossy]  # deterministic per seed
    every = _frames(CameraSensor(config, geometry, 5, faults=FaultsConfig(frame_drop_probability=1.0)), cycles[:2])
    assert all(not img.any() for frames, _ in every for img in frames)
    meas = PoseMeasurer(config, geometry).step(CameraSensor(config, geometry, 5, faults=FaultsConfig(
        frame_drop_probability=1.0)).step(cycles[0])[0])
    assert not meas.valid and "no blob" in meas.reason


def test_a_blackout_loses_every_frame_of_its_window_only(geometry, config):
    cycles = _cycles(geometry, 8)
    window = (2.0, 5.0)
    healthy = _frames(CameraSensor(config, geometry, 6), cycles)
    out = _frames(CameraSensor(config, geometry, 6, faults=FaultsConfig(camera_blackout_s=window)), cycles)
    seen_black = 0
    for ci, (fh, _), (fo, notes) in zip(cycles, healthy, out, strict=True):
        for k, flash in enumerate(ci.flashes):
            if window[0] <= flash.chase.t <= window[1]:
                seen_black += 1
                assert not fo[k].any() and notes[k] == "camera blackout (fault)"
            else:
                assert np.array_equal(fh[k], fo[k])
    assert seen_black >= 8  # cycles 2 and 3 entirely (2.47-2.57 s, 3.70-3.80 s), the start of cycle 4


def test_camera_faults_wait_for_start_s(geometry, config):
    cycles = _cycles(geometry, 4)
    start = 2 * CYCLE_DT  # from cycle 2 on
    healthy = _frames(CameraSensor(config, geometry, 8), cycles)
    late = _frames(CameraSensor(config, geometry, 8, faults=FaultsConfig(dead_lamps=(1, 2, 3), start_s=start)),
                   cycles)
    for k, ((fh, _), (fl, notes)) in enumerate(zip(healthy, late, strict=True)):
        if k < 2:
            assert all(np.array_equal(x, y) for x, y in zip(fh, fl, strict=True)) and notes == [""] * 4
        else:
            assert notes == ["lamp dead (fault)"] * 4
