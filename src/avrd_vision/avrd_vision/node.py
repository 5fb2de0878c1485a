"""vision_node: camera + lamp centroids + image interpretation for each cycle (VisionPipeline).

Renders the four flashes of a cycle from the truth, extracts the centroids, interprets them and publishes
the measurement first (it is on the lockstep path), then — every ``run.image_every_cycles`` cycles — one
PNG image of the 4th flash with its CameraInfo, off the critical path.
"""
from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, CompressedImage

from avrd_common import geometry as geo
from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.cycle_gate import CycleGate
from avrd_common.profile import has_attitude_filter
from avrd_common.ros_node import LOCKSTEP_QOS, node_options, run_standalone
from avrd_common.schema import build
from avrd_common.seeds import derive_seed
from avrd_msgs.msg import AttitudeEstimate, CycleTruth, LampCentroids, NavMeasurement

from .config import VisionConfig
from .core.pipeline import VisionPipeline
from .prior import prior_from_estimate


def make_vision(scenario: dict[str, Any]) -> VisionPipeline:
    config = build(VisionConfig, scenario.get("vision"), "vision")
    return VisionPipeline(config, geo.Geometry(), derive_seed(scenario.get("seed", 0), "vision"))


class VisionNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        super().__init__(tp.VISION, context=context, **node_options(scenario))
        self.pipeline = make_vision(scenario)
        self.image_every = int(scenario.get("run", {}).get("image_every_cycles", 10))
        self.pub_meas = self.create_publisher(NavMeasurement, tp.MEASUREMENT, LOCKSTEP_QOS)
        self.pub_centroids = self.create_publisher(LampCentroids, tp.CENTROIDS, LOCKSTEP_QOS)
        self.pub_image = self.create_publisher(CompressedImage, tp.CAMERA_IMAGE, LOCKSTEP_QOS)
        self.pub_info = self.create_publisher(CameraInfo, tp.CAMERA_INFO, LOCKSTEP_QOS)
        # with the attitude filter (phase3), cycle k uses estimate k-1 as the pose prior: gate on both
        self.use_prior = has_attitude_filter(scenario.get("profile", "phase3"))
        self.gate = CycleGate({"truth", "prior"} if self.use_prior else {"truth"}, self._process)
        self.create_subscription(CycleTruth, tp.CYCLE_TRUTH, lambda m: self.gate.put("truth", m.cycle, m), LOCKSTEP_QOS)
        if self.use_prior:
            self.gate.put("prior", 0, None)
            self.create_subscription(AttitudeEstimate, tp.ATTITUDE_ESTIMATE,
                                     lambda m: self.gate.put("prior", m.cycle + 1, m), LOCKSTEP_QOS)

    def _process(self, cycle: int, inputs: dict[str, Any]) -> None:
        ci = mc.cycle_from_msg(inputs["truth"])
        if inputs.get("prior") is not None:
            est = mc.attitude_from_msg(inputs["prior"])
            self.pipeline.set_attitude_prior(est.t, prior_from_estimate(est))
        want_image = self.image_every > 0 and cycle % self.image_every == 0
        meas, images = self.pipeline.process(ci, keep_images=want_image)
        self.pub_meas.publish(mc.measurement_to_msg(meas))
        self.pub_centroids.publish(mc.centroids_to_msg(meas, [f.chase.t for f in ci.flashes]))
        if want_image and images:
            self._publish_image(images[-1], ci.flashes[-1].chase.t, ci.lens)

    def _publish_image(self, image: np.ndarray, t: float, lens: str) -> None:
        ok, png = cv2.imencode(".png", image)
        if not ok:
            return
        self.pub_image.publish(CompressedImage(header=mc.header(t, "camera"), format="mono8; png compressed",
                                               data=png.tobytes()))
        self.pub_info.publish(camera_info(self.pipeline.camera(lens), t))


def camera_info(cam, t: float) -> CameraInfo:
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
