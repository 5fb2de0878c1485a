"""The auto-iris keeps a close lamp below saturation, and its absence reproduces the saturation refusal."""
import dataclasses

import numpy as np
from conftest import process

from avrd_common.geometry import Geometry
from avrd_vision.config import VisionConfig
from avrd_vision.core.exposure import AutoExposure
from avrd_vision.core.pipeline import VisionStage
from avrd_vision.scenes import pointing_attitude, static_cycle


def test_controller_halves_on_saturation_and_recovers_in_the_dark():
    ae = AutoExposure()
    assert ae.update([np.full((4, 4), 255, np.uint8)]) == 0.5
    assert ae.update([np.full((4, 4), 255, np.uint8)]) == 0.25
    assert ae.update([np.full((4, 4), 200, np.uint8)]) == 0.25  # in range: kept
    assert ae.update([np.full((4, 4), 45, np.uint8)]) == 0.5  # dark: at most doubled
    assert AutoExposure(enabled=False).update([np.full((4, 4), 255, np.uint8)]) == 1.0


def _close_cycle(k: int, t: float):
    """Chase 0.2 m short of the docking tip, aligned: the centre lamp is ~0.85 m from the camera (short lens)."""
    g = Geometry()
    target_q = np.array([0.0, 0.0, 1.0, 0.0])  # docking face toward -x
    chase_pos = np.array([-(g.target_docking_tip[0] + g.chase_docking_tip[0] + 0.2), 0.0, 0.0])
    return static_cycle(chase_pos, pointing_attitude(np.array([1.0, 0.0, 0.0]), 0.0), target_q, "short", t0=t,
                        cycle=k)


def test_close_lamps_saturate_without_the_iris_and_are_measured_with_it():
    results = {}
    for auto in (False, True):
        cfg = dataclasses.replace(VisionConfig(sensor_model="modern", focal_long_m=0.05, focal_short_m=0.0052),
                                  auto_exposure=auto)
        pipe = VisionStage(cfg, Geometry(), seed=3)
        out = [process(pipe, _close_cycle(k, 1.2333 * k))[0] for k in range(8)]
        results[auto] = out
    centre = {auto: [m.centroids[0] for m in out] for auto, out in results.items()}  # flash 0 images lamp 2
    assert all(c.reason == "saturated" for c in centre[False]), [c.reason for c in centre[False]]
    assert all(c.valid for c in centre[True][-4:]), [c.reason for c in centre[True]]
