"""vision_node: camera + lamp centroids + image interpretation for each cycle (VisionStage).

Gates cycle k on its truth and on the filters' estimates of cycle k−1 (the pose prior; the attitude filter's when
it runs),
publishes the measurement first (it is on the lockstep path), then the centroids and — every
``run.image_every_cycles`` cycles — one PNG image of the 4th flash with its CameraInfo.
"""
from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage, RegionOfInterest

from avrd_common import topics as tp
from avrd_common.aids import aids_of
from avrd_common.cycle_gate import CycleGate
from avrd_common.faults import FaultsConfig
from avrd_common.run_config import RunConfig
from avrd_common.types import VisionInput
from avrd_common.wiring import Wiring
from avrd_msgs.msg import AttitudeEstimate, CycleTruth, LampCentroids, NavMeasurement, PositionEstimate
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, advertise, node_options, run_standalone, section, subscribe

from .config import VisionConfig
from .core.camera import Camera
from .stage import make_vision


class VisionNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        super().__init__(tp.VISION, context=context, **node_options(scenario))
        self.stage = make_vision(section(scenario, "vision", VisionConfig), section(scenario, "run", RunConfig),
                                 int(scenario["seed"]), faults=section(scenario, "faults", FaultsConfig),
                                 aids=aids_of(scenario["target"]))
        q = LOCKSTEP_QOS
        self.pub_meas = advertise(self, NavMeasurement, tp.MEASUREMENT, q)
        self.pub_centroids = advertise(self, LampCentroids, tp.CENTROIDS, q)
        self.pub_image = advertise(self, CompressedImage, tp.CAMERA_IMAGE, q)
        self.pub_info = advertise(self, CameraInfo, tp.CAMERA_INFO, q)
        inputs = Wiring.of(scenario).vision_inputs()
        self.gate = CycleGate(inputs, self._process)
        subscribe(self, CycleTruth, tp.CYCLE_TRUTH, lambda m: self.gate.put("truth", m.cycle, m), q)
        if "prior" in inputs:  # estimate k-1 is the prior of cycle k; none before cycle 0
            self.gate.put("prior", 0, None)
            subscribe(self, AttitudeEstimate, tp.ATTITUDE_ESTIMATE,
                                     lambda m: self.gate.put("prior", m.cycle + 1, m), q)
        self.gate.put("pos_prior", 0, None)
        subscribe(self, PositionEstimate, tp.POSITION_ESTIMATE,
                                 lambda m: self.gate.put("pos_prior", m.cycle + 1, m), q)

    def _process(self, cycle: int, inputs: dict[str, Any]) -> None:
        ci = mc.cycle_from_msg(inputs["truth"])
        prior, pos_prior = inputs.get("prior"), inputs["pos_prior"]
        out = self.stage.step(VisionInput(ci, mc.attitude_from_msg(prior) if prior is not None else None,
                                          mc.position_from_msg(pos_prior) if pos_prior is not None else None))
        # published serialised (mc.wire: rosbags' serde): the same messages, without rclpy's field-by-field conversion
        self.pub_meas.publish(mc.wire(mc.measurement_to_msg, out.measurement))
        self.pub_centroids.publish(mc.wire(mc.centroids_to_msg, out.measurement, [f.chase.t for f in ci.flashes]))
        if out.image is not None:
            self._publish_image(out.image, ci.flashes[-1].chase.t, ci.lens)

    def _publish_image(self, image: np.ndarray, t: float, lens: str) -> None:
        ok, png = cv2.imencode(".png", image)
        if not ok:
            return
        self.pub_image.publish(mc.wire(png_image, png, t))
        self.pub_info.publish(mc.wire(camera_info, self.stage.camera(lens), t))


def png_image(png: np.ndarray, t: float) -> CompressedImage:
    """The 4th flash's frame as sensor_msgs/CompressedImage (PNG, 8-bit mono), in the camera frame."""
    return mc.new_message(CompressedImage, header=mc.header(t, "camera"), format="mono8; png compressed",
                          data=np.asarray(png, dtype=np.uint8).reshape(-1))


def camera_info(cam: Camera, t: float) -> CameraInfo:
    """Pinhole intrinsics in pixels (the optical frame convention of CameraInfo: x right, y down)."""
    fx, fy = cam.focal_m / cam.pitch_x_m, cam.focal_m / cam.pitch_y_m
    return mc.new_message(
        CameraInfo, header=mc.header(t, "camera"), height=cam.height_px, width=cam.width_px,
        distortion_model="plumb_bob", d=[0.0] * 5, k=[fx, 0.0, cam.cx, 0.0, fy, cam.cy, 0.0, 0.0, 1.0],
        r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p=[fx, 0.0, cam.cx, 0.0, 0.0, fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0], binning_x=0, binning_y=0,
        roi=mc.new_message(RegionOfInterest, x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))


def main(argv: list[str] | None = None) -> int:
    return run_standalone(VisionNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
