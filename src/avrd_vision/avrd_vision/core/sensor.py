"""The camera as a sensor model: the truth of one cycle's four flashes → four video frames (FLASH, 410).

This is the only part of the vision stage that sees the truth. It renders each flash (:mod:`.render`: lamp
PSF, 1/r² brightness, read and shot noise, optional sunlit silhouette), applies the camera's auto-iris
(:mod:`.exposure`, closed on the frames it produced) and hands the frames, the lens they were taken with
and the IMU sample of the 4th flash to the flight software (:mod:`.measure`). What it knows about why a lamp
was not drawn (behind the camera, occluded, out of view) travels as ``notes``: diagnostics for the bag and
the reader, returned beside the frames: the flight software never receives them.

Randomness: ``np.random.SeedSequence(seed).spawn(2)`` gives the pixel-noise stream and the silhouette
texture (independent, so toggling ``clutter`` does not change the noise). Deterministic per seed.
"""
from __future__ import annotations

import numpy as np

from avrd_common.constants import FLASH_SEQUENCE
from avrd_common.geometry import Geometry
from avrd_common.types import CycleInput

from ..config import VisionConfig
from .camera import Camera, make_camera
from .exposure import AutoExposure
from .frames import Frames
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


class CameraSensor:
    """Render one cycle's four flash frames from the truth (the sensor model of the vision stage)."""

    def __init__(self, config: VisionConfig, geometry: Geometry, seed: int) -> None:
        self.config = config
        self.geometry = geometry
        self._seed = int(seed)
        self._cameras: dict[str, Camera] = {lens: make_camera(config, lens) for lens in ("long", "short")}
        self.reset()

    def reset(self) -> None:
        noise_ss, texture_ss = np.random.SeedSequence(self._seed).spawn(2)
        self._rng = np.random.default_rng(noise_ss)
        self._texture = make_texture(self._cameras["long"], self.config, np.random.default_rng(texture_ss))
        self.exposure = AutoExposure(enabled=self.config.auto_exposure)

    def camera(self, lens: str) -> Camera:
        """The camera model for a lens (``long``/``short``)."""
        return self._cameras[lens]

    def step(self, cycle: CycleInput, keep_all: bool = False) -> tuple[Frames, list[str]]:
        """The frames of ``cycle`` and, per flash, why its lamp was not drawn ('' if it was: truth, for the reader
        only); the auto-iris then adjusts to what it saw.

        ``keep_all``: the auto-iris looks at all four frames (else only the last one).
        """
        lens = cycle.lens if cycle.lens in ("long", "short") else "long"
        t0 = float(cycle.t0) if _finite(cycle.t0) else float("nan")
        frames = Frames(cycle=cycle.cycle, t0=t0, lens=lens, imu=cycle.imu)  # type: ignore[arg-type]
        why = check_cycle(cycle)
        notes: list[str] = []
        if why:
            frames.fault = why
            return frames, notes
        cam = self._cameras[lens]
        texture = self._texture if self.config.clutter else None  # both lenses share the sensor
        for flash in cycle.flashes:
            image, info = render_flash(flash, self.config, cam, self.geometry, self._rng, texture,
                                       exposure=self.exposure.gain)
            frames.images.append(image)
            notes.append(info.reason)
        self.exposure.update(frames.images if keep_all else frames.images[-1:])
        return frames, notes
