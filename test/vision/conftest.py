"""Shared helpers for the vision tests: simple scenes with both bodies still."""
from __future__ import annotations

import numpy as np
import pytest

from avrd_common.geometry import Geometry
from avrd_vision.config import VisionConfig
from avrd_vision.core.camera import make_camera
from avrd_vision.core.visibility import lamp_visibility
from avrd_vision.scenes import place_chase, pointing_attitude, static_cycle


@pytest.fixture
def geometry() -> Geometry:
    return Geometry()


MODERN = VisionConfig(sensor_model="modern", focal_long_m=0.050, focal_short_m=0.0052)


@pytest.fixture
def config() -> VisionConfig:
    """The image pipeline's own behaviour is tested on the ideal (``modern``) camera with the modern profile's lenses
    (50 mm, 5.2 mm): the ``paper`` sensor model adds the 1984 video electronics' errors on top
    (test_video_errors.py, test/analysis/test_measurement_errors.py)."""
    return MODERN


def facing_scene(range_m: float, geometry: Geometry, lens: str = "long", t0: float = 0.0, cycle: int = 0):
    """Chase on the aid normal at ``range_m`` from the target centre, camera pointed at the aid centre."""
    aid = geometry.lamps.mean(axis=0)
    x = np.array([range_m, 0.0, aid[2]])
    q_c = pointing_attitude(aid - (x + np.array([-1.0, 0.0, 1.2])), 0.0)  # camera roughly above the centre
    return static_cycle(x, q_c, np.array([0.0, 0.0, 0.0, 1.0]), lens, t0=t0, cycle=cycle)


def random_scene(range_m: float, geometry: Geometry, rng: np.random.Generator, half_fov_rad: float = 0.05):
    """Table IV-1 placement, redrawn until all three lamps are really visible (facing the camera)."""
    cam = make_camera(MODERN, "long" if range_m > 15 else "short")
    for _ in range(1000):
        x, q_c, q_t = place_chase(range_m, geometry, half_fov_rad, 0.15, rng)
        if lamp_visibility([1, 2, 3], x, q_c, q_t, geometry, cam, 2.0)[0].all():
            return x, q_c, q_t
    raise RuntimeError(f"no visible placement at {range_m} m")


def process(stage, cycle, keep_images: bool = False):
    """One cycle through the stage's two objects (camera sensor → flight software), keeping all four frames.

    Returns (measurement, the four frames or None), as the stage's ``step`` would measure it.
    """
    from avrd_vision.core.pipeline import annotate

    frames, notes = stage.sensor.step(cycle)
    meas = stage.measurer.step(frames)
    annotate(meas, notes)
    return meas, (frames.images if keep_images else None)
