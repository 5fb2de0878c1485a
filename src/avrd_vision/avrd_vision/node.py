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
from sensor_msgs.msg import CameraInfo, CompressedImage

from avrd_common import topics as tp
from avrd_common.aids import aids_of
from avrd_common.cycle_gate import CycleGate
from avrd_common.faults import FaultsConfig
from avrd_common.run_config import RunConfig
from avrd_common.types import VisionInput
from avrd_common.wiring import Wiring
from avrd_msgs.msg import AttitudeEstimate, CycleTruth, LampCentroids, NavMeasurement, PositionEstimate
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, node_options, run_standalone, section, subscribe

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
        self.pub_meas = self.create_publisher(NavMeasurement, tp.MEASUREMENT, q)
        self.pub_centroids = self.create_publisher(LampCentroids, tp.CENTROIDS, q)
        self.pub_image = self.create_publisher(CompressedImage, tp.CAMERA_IMAGE, q)
        self.pub_info = self.create_publisher(CameraInfo, tp.CAMERA_INFO, q)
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
        self.pub_image.publish(CompressedImage(header=mc.header(t, "camera"), format="mono8; png compressed",
                                               data=png.tobytes()))
        self.pub_info.publish(camera_info(self.stage.camera(lens), t))


def camera_info(cam: Camera, t: float) -> CameraInfo:
    """Pinhole intrinsics in pixels (the optical frame convention of CameraInfo: x right, y down)."""
    fx, fy = cam.focal_m / cam.pitch_x_m, cam.focal_m / cam.pitch_y_m
    info = CameraInfo(header=mc.header(t, "camera"), width=cam.width_px, height=cam.height_px,
                      distortion_model="plumb_bob")
    info.d = [0.0] * 5
    info.k = [fx, 0.0, cam.cx, 0.0, fy, cam.cy, 0.0, 0.0, 1.0]
    info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.p = [fx, 0.0, cam.cx, 0.0, 0.0, fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return info


def main(argv: list[str] | None = None) -> int:
    return run_standalone(VisionNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
