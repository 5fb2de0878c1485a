"""The camera as a sensor model: the truth of one cycle's four flashes → four video frames (FLASH, 410).

This is the only part of the vision stage that sees the truth. It renders each flash (:mod:`.render`: lamp
PSF, 1/r² brightness, read and shot noise, optional sunlit silhouette), applies the camera's auto-iris
(:mod:`.exposure`, closed on the frames it produced) and hands the frames, the lens they were taken with
and the IMU sample of the 4th flash to the flight software (:mod:`.measure`). What it knows about why a lamp
was not drawn (behind the camera, occluded, out of view) travels as ``notes``: diagnostics for the bag and
the reader, returned beside the frames: the flight software never receives them.

With ``sensor_model: paper`` the lamp images are drawn where the 1984 video chain would have put them: seen from
the camera's displaced mount, plus the tracker, sync and scale errors of :mod:`.video_errors`, calibrated to
Table IV-1.

Several aids (issue 13 §1, :mod:`avrd_common.aids`): the target lights only the aid the flight software commanded
(``step``'s ``aid``), so only that aid's lamps are drawn. The lamp faults are on the docking-face aid (aid 0); the
camera's faults hit every aid.

Faults of the aid and the camera (the ``faults`` section, :mod:`avrd_common.faults`, from ``faults.start_s`` on): a
dead lamp is rendered with no signal and a dim one with its signal scaled (both through the renderer's exposure
argument, so the auto-iris sees what the camera saw); a lost frame (``frame_drop_probability``, or inside
``camera_blackout_s``) reaches the flight software as a black frame (0 DN: no video). Every frame is rendered as
without the fault, so the pixel-noise stream stays aligned and a fault changes only what it breaks. The notes
say which fault hid a lamp (for the reader of the bag, not the flight software).

Randomness: ``np.random.SeedSequence(seed).spawn(4)`` gives the pixel-noise stream, the silhouette texture, the
video-chain errors and the frame drops (independent, so toggling ``clutter``, the sensor model or a fault does not
change the pixel noise). Deterministic per seed.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from avrd_common import quaternion as qt
from avrd_common.constants import FLASH_SEQUENCE
from avrd_common.faults import NO_FAULTS, FaultsConfig
from avrd_common.geometry import Geometry
from avrd_common.types import CycleInput, FlashTruth

from ..config import VisionConfig
from .camera import Camera, lamps_in_camera_dcm, make_camera, pixels_of
from .exposure import AutoExposure
from .frames import Frames
from .render import make_texture, render_flash
from .video_errors import VideoErrorModes, calibrated_modes, cycle_offsets, mount_displacement, sync_scale_for


def _finite(*arrays: object) -> bool:
    try:
        return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)
    except (TypeError, ValueError):
        return False


def _states_plainly_fine(flashes: list[FlashTruth]) -> bool:
    """True when every flash's state is finite and no quaternion is anywhere near zero (|q|² > 1e-16): the per-flash
    checks of :func:`check_cycle` would find nothing, so one pass over all of them does (False: look flash by
    flash)."""
    try:
        q = np.array([f.chase.attitude for f in flashes] + [f.target.attitude for f in flashes], dtype=float)
        p = np.array([f.chase.position for f in flashes], dtype=float)
    except (TypeError, ValueError):
        return False
    if q.ndim != 2 or p.ndim != 2 or not (np.isfinite(q).all() and np.isfinite(p).all()):
        return False
    return bool(((q * q).sum(axis=1) > 1e-16).all())


def check_cycle(cycle: CycleInput) -> str:
    """'' when the cycle can be imaged, else why not (bad input must not crash the stage)."""
    if cycle.lens not in ("long", "short"):
        return f"unknown lens {cycle.lens!r}"
    if len(cycle.flashes) != len(FLASH_SEQUENCE):
        return f"expected {len(FLASH_SEQUENCE)} flashes, got {len(cycle.flashes)}"
    if tuple(f.lamp for f in cycle.flashes) != FLASH_SEQUENCE:
        return f"flash order {tuple(f.lamp for f in cycle.flashes)} is not {FLASH_SEQUENCE}"
    if not _states_plainly_fine(cycle.flashes):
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


def _finite_or_zero(a: np.ndarray) -> np.ndarray:
    """``np.nan_to_num(a)``, without its copy and passes when every element is finite (nearly always)."""
    return a if np.isfinite(a).all() else np.nan_to_num(a)


class CameraSensor:
    """Render one cycle's four flash frames from the truth (the sensor model of the vision stage)."""

    def __init__(self, config: VisionConfig, geometry: Geometry, seed: int,
                 video_modes: VideoErrorModes | None = None, faults: FaultsConfig | None = None,
                 aids: tuple[Geometry, ...] | None = None) -> None:
        """``video_modes``: the paper model's error sizes (default: the committed calibration); ``faults``: the
        scenario's faults section (None: none); ``aids``: the geometry of each docking aid (None: ``geometry``'s
        own, the single docking-face aid)."""
        self.config = config
        self.faults = faults if faults is not None else NO_FAULTS
        self._camera_faults = self.faults.camera_faults()
        self._lamp_factors = self.faults.lamp_factors()
        self.geometry = geometry
        self.aids = aids if aids else (geometry,)
        self._seed = int(seed)
        self._cameras: dict[str, Camera] = {lens: make_camera(config, lens) for lens in ("long", "short")}
        self._broadcast_pixel_m = make_camera(dataclasses.replace(config, camera="broadcast"), "long").pixel_m
        self.video_modes = (video_modes or calibrated_modes()) if config.sensor_model == "paper" else None
        self._points: dict[int, tuple[Geometry, list[np.ndarray]]] = {}  # per aid geometry (by identity)
        self.reset()

    def reset(self) -> None:
        noise_ss, texture_ss, video_ss, fault_ss = np.random.SeedSequence(self._seed).spawn(4)
        self._rng = np.random.default_rng(noise_ss)
        self._rng_video = np.random.default_rng(video_ss)
        self._rng_fault = np.random.default_rng(fault_ss)
        self._texture = make_texture(self._cameras["long"], self.config, np.random.default_rng(texture_ss))
        self.exposure = AutoExposure(enabled=self.config.auto_exposure)

    def camera(self, lens: str) -> Camera:
        """The camera model for a lens (``long``/``short``)."""
        return self._cameras[lens]

    def step(self, cycle: CycleInput, aid: int = 0) -> tuple[Frames, list[str]]:
        """The frames of ``cycle`` with aid ``aid`` flashing (the one the flight software commanded) and, per
        flash, why its lamp was not drawn ('' if it was: truth, for the reader only); the auto-iris then adjusts to
        the four frames it saw."""
        lens = cycle.lens if cycle.lens in ("long", "short") else "long"
        t0 = float(cycle.t0) if _finite(cycle.t0) else float("nan")
        aid = int(aid) if 0 <= int(aid) < len(self.aids) else 0
        frames = Frames(cycle=cycle.cycle, t0=t0, lens=lens, imu=cycle.imu, aid=aid)  # type: ignore[arg-type]
        why = check_cycle(cycle)
        notes: list[str] = []
        if why:
            frames.fault = why
            return frames, notes
        cam = self._cameras[lens]
        texture = self._texture if self.config.clutter else None  # both lenses share the sensor
        g = self.aids[aid]
        # A(q) of each flash's chase and target, built once for the mount error, the video errors and the renderer
        dcms = [(qt.dcm(f.chase.attitude), qt.dcm(f.target.attitude)) for f in cycle.flashes]
        flashes = self._displaced(cycle, dcms)
        offsets = self._video_offsets(flashes, cam, g, dcms)
        if self._camera_faults:
            return self._faulty_step(frames, flashes, offsets, cam, texture, g, aid == 0, dcms)
        for k, flash in enumerate(flashes):
            image, info = render_flash(flash, self.config, cam, g, self._rng, texture,
                                       exposure=self.exposure.gain, offset_px=offsets[k], dcms=dcms[k])
            frames.images.append(image)
            notes.append(info.reason)
        self.exposure.update(frames.images)
        return frames, notes

    def _faulty_step(self, frames: Frames, flashes: list[FlashTruth], offsets: np.ndarray, cam: Camera,
                     texture: np.ndarray | None, g: Geometry, lamp_faults: bool,
                     dcms: list[tuple[np.ndarray, np.ndarray]] | None = None) -> tuple[Frames, list[str]]:
        """:meth:`step` with the faults of the aid (``lamp_faults``: the docking-face aid is flashing) and the
        camera (see the module docstring)."""
        f = self.faults
        drops = self._rng_fault.random(len(flashes)) < f.frame_drop_probability  # 4 draws a cycle, always
        notes: list[str] = []
        for k, flash in enumerate(flashes):
            t = float(flash.chase.t)
            factor = self._lamp_factors[flash.lamp - 1] if lamp_faults and f.started(t) else 1.0
            image, info = render_flash(flash, self.config, cam, g, self._rng, texture,
                                       exposure=self.exposure.gain * factor, offset_px=offsets[k],
                                       dcms=dcms[k] if dcms is not None else None)
            note = info.reason
            lost = "camera blackout" if f.blacked_out(t) else ("frame lost" if drops[k] and f.started(t) else "")
            if lost:
                image = np.zeros_like(image)
                note = f"{lost} (fault)"
            elif not note and factor == 0.0:
                note = "lamp dead (fault)"
            elif not note and factor != 1.0:
                note = f"lamp dimmed ×{factor:g} (fault)"
            frames.images.append(image)
            notes.append(note)
        self.exposure.update(frames.images)
        return frames, notes

    def _displaced(self, cycle: CycleInput, dcms: list[tuple[np.ndarray, np.ndarray]] | None = None
                   ) -> list[FlashTruth]:
        """The flashes as the camera takes them: from where it really is (the paper model's mount error).
        ``dcms``: (A_c, A_t) of each flash, when the caller has them."""
        if self.video_modes is None:
            return list(cycle.flashes)
        d = mount_displacement(self._rng_video)
        if dcms is None:
            dcms = [(qt.dcm(f.chase.attitude), qt.dcm(f.target.attitude)) for f in cycle.flashes]
        return [FlashTruth(f.index, f.lamp, dataclasses.replace(
            f.chase, position=np.asarray(f.chase.position, dtype=float) + a_c.T @ np.asarray(d, dtype=float)),
            f.target) for f, (a_c, _) in zip(cycle.flashes, dcms, strict=True)]

    def _aid_points(self, g: Geometry) -> list[np.ndarray]:
        """Per lamp of aid ``g``: the lamp and the aid's centre (2, 3), target axes (the video errors' two points)."""
        cached = self._points.get(id(g))
        if cached is None or cached[0] is not g:
            centre = g.lamps.mean(axis=0)
            cached = self._points[id(g)] = (g, [np.vstack([g.lamps[i], centre]) for i in range(len(g.lamps))])
        return cached[1]

    def _video_offsets(self, flashes: list[FlashTruth], cam: Camera, g: Geometry,
                       dcms: list[tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
        """Image-plane errors of the paper model at each flash (zeros for the modern camera), aid ``g`` flashing.
        ``dcms``: (A_c, A_t) of each flash, when the caller has them."""
        n = len(flashes)
        if self.video_modes is None:
            return np.zeros((n, 2))
        if dcms is None:
            dcms = [(qt.dcm(f.chase.attitude), qt.dcm(f.target.attitude)) for f in flashes]
        points = self._aid_points(g)
        lamp_px, centre_px = [], []
        for f, (a_c, a_t) in zip(flashes, dcms, strict=True):
            lamp, centre = pixels_of(lamps_in_camera_dcm(points[f.lamp - 1], f.chase.position, a_c, a_t,
                                                         g.camera_offset), cam)
            lamp_px.append(lamp)
            centre_px.append(centre)
        range_m = float(np.linalg.norm(flashes[-1].chase.position))
        offsets = cycle_offsets(self.video_modes, range_m, _finite_or_zero(np.array(lamp_px)),
                                _finite_or_zero(np.array(centre_px)), self._rng_video,
                                sync_scale_for(cam.pixel_m, self._broadcast_pixel_m))
        return _finite_or_zero(offsets)
