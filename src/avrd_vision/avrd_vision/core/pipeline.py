"""The vision stage of one decision cycle: camera (sensor model) → frames → flight software → NavMeasurement.

Two objects with the image passing between them: :class:`~.sensor.CameraSensor` (the only one that sees the
truth) renders the four flashes; :class:`~.measure.PoseMeasurer` (flight software) finds the centroids and
interprets them. The stage also

* takes the filters' estimates of the previous cycle as the pose prior, once they mean something
  (:mod:`avrd_vision.prior`);
* keeps the 4th flash's frame every ``image_every_cycles`` cycles, for the bag;
* commands, with several docking aids, the one aid the flight software chose to flash this cycle
  (:meth:`~.measure.PoseMeasurer.select_aid`, from the prior; the camera model renders only that aid's lamps, the
  measurement names it: ``NavMeasurement.aid``);
* copies the sensor's notes (why a lamp was not drawn) into the reasons of the invalid centroids, for the
  reader: the flight software's decisions never depend on them.

``step`` never raises for bad input: an invalid measurement says why.
"""
from __future__ import annotations

from avrd_common.aids import AidSpec, aid_geometries
from avrd_common.constants import MEASUREMENT_OFFSET
from avrd_common.faults import FaultsConfig
from avrd_common.geometry import Geometry
from avrd_common.types import NavMeasurement, VisionInput, VisionOutput

from ..config import VisionConfig
from ..prior import prior_from_estimate
from .camera import Camera
from .measure import PoseMeasurer, invalid_lamp_reason
from .sensor import CameraSensor
from .video_errors import VideoErrorModes


class VisionStage:
    """Camera, lamp centroids and image interpretation for each cycle (the vision node's core)."""

    def __init__(self, config: VisionConfig, geometry: Geometry, seed: int, image_every_cycles: int = 0,
                 video_modes: VideoErrorModes | None = None, faults: FaultsConfig | None = None,
                 aids: tuple[AidSpec, ...] = ()) -> None:
        """``faults``: the scenario's faults section, for the camera sensor model (None: none); ``aids``: the docking
        aids on the target (empty: the single docking-face aid of ``geometry``). Both the target (sensor side) and
        the flight software know the aids' layout: it is the cooperative target's design."""
        self.config = config
        geometries = aid_geometries(geometry, aids) if aids else (geometry,)
        self.sensor = CameraSensor(config, geometry, seed, video_modes, faults, aids=geometries)
        self.measurer = PoseMeasurer(config, geometry, aids=geometries)
        self.image_every_cycles = int(image_every_cycles)

    def reset(self) -> None:
        self.sensor.reset()
        self.measurer.reset()

    def camera(self, lens: str) -> Camera:
        return self.sensor.camera(lens)

    def wants_image(self, cycle: int) -> bool:
        """Is this cycle's 4th frame recorded (``run.image_every_cycles``)?"""
        return self.image_every_cycles > 0 and cycle % self.image_every_cycles == 0

    def step(self, inputs: VisionInput) -> VisionOutput:
        if inputs.prior is not None:  # with the attitude filter: estimate k-1 is the pose prior of cycle k
            self.measurer.set_attitude_prior(inputs.prior.t, prior_from_estimate(inputs.prior))
        self.measurer.set_estimates(inputs.prior, inputs.position_prior)
        keep = self.wants_image(inputs.cycle.cycle)
        # the flight software commands one aid to flash (always aid 0 with a single aid)
        aid = self.measurer.select_aid(inputs.cycle.cycle, float(inputs.cycle.t0) + MEASUREMENT_OFFSET,
                                       inputs.cycle.lens)
        frames, notes = self.sensor.step(inputs.cycle, aid)
        meas = self.measurer.step(frames)
        annotate(meas, notes)
        image = frames.images[-1] if keep and frames.images else None
        return VisionOutput(meas, image)


def annotate(meas: NavMeasurement, notes: list[str]) -> None:
    """Append the sensor's note to each invalid centroid's reason (and to the measurement's, if it is that one)."""
    first_bad = next((i for i, c in enumerate(meas.centroids) if not c.valid), None)
    for i, c in enumerate(meas.centroids):
        note = notes[i] if i < len(notes) else ""
        if not c.valid and note:
            c.reason = f"{c.reason} ({note})"
    if first_bad is not None and not meas.valid:
        meas.reason = invalid_lamp_reason(first_bad, meas.centroids[first_bad])

