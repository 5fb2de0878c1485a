"""The sim's markers, transforms and auxiliary sensors and the vision node's image and camera info are published
through ``mc.wire`` (rosbags' dataclasses, serialised by rosbags): the same message as the generated classes give,
byte for byte once rclpy's uninitialised padding is zeroed (avrd_ros.intra_process.serialised)."""
from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def _cases():
    from avrd_common import geometry as geo
    from avrd_common.sensor_types import RangeDirection, VelocityIncrement
    from avrd_ros import msg_convert as mc
    from avrd_sim import viz
    from avrd_sim.node import accel_to_msg, rf_to_msg
    from avrd_vision.config import VisionConfig
    from avrd_vision.core.camera import make_camera
    from avrd_vision.node import camera_info, png_image

    g = geo.Geometry()
    lamps = [np.asarray(g.lamps, dtype=float), np.asarray(g.lamps, dtype=float) + 1.5]
    path = [np.array([1.0, 2.0, 3.0]), np.array([1.5, 2.5, 2.75])]
    cases = [
        (viz.scene_markers, (g, 3.25)), (viz.aid_markers, (lamps, 7.0)), (viz.path_marker, (12.5, path, 4)),
        (viz.aid_in_use_marker, (lamps, 1, True, 2.0)), (viz.aid_in_use_marker, (lamps, 9, False, 2.0)),
        (mc.transform_to_msg, (1.25, "primary", "chase", (1.0, -2.0, 3.5), (0.1, 0.2, -0.3, 0.927))),
        (png_image, (np.arange(40, dtype=np.uint8).reshape(-1, 1), 4.5)),
        (camera_info, (make_camera(VisionConfig(), "short"), 4.5)),
        (rf_to_msg, (RangeDirection(7, 8.6, True, 41.25, np.array([0.6, 0.0, 0.8]), 0.5, 1e-3, ""),)),
        (accel_to_msg, (VelocityIncrement(7, 8.6, False, 7.4, np.array([0.1, 0.2, 0.3]), np.array([1.0, -2.0, 0.5]),
                                          np.arange(36, dtype=float).reshape(6, 6)),)),
    ]
    return cases


def test_every_builder_gives_the_same_message_inside_and_outside_wire():
    from avrd_ros import msg_convert as mc
    from avrd_ros.intra_process import serialised

    for build, args in _cases():
        generated = build(*args)  # outside wire: the generated (rclpy) classes
        assert not hasattr(generated, "__msgtype__"), build.__name__
        assert mc.wire(build, *args) == serialised(generated), build.__name__


def test_the_re_stamped_aid_marker_is_the_one_built_afresh():
    from avrd_common import geometry as geo
    from avrd_ros import msg_convert as mc
    from avrd_ros.intra_process import serialised
    from avrd_sim import viz

    lamps = [np.asarray(geo.Geometry().lamps, dtype=float)]
    light, generated = viz.AidInUseMarkers(lamps), viz.AidInUseMarkers(lamps)
    for aid, valid, t in ((0, True, 1.0), (0, False, 2.25), (0, True, 3.5), (4, True, 4.0)):
        fresh = mc.wire(viz.aid_in_use_marker, lamps, aid, valid, t)
        assert mc.wire(light, aid, valid, t) == fresh
        assert serialised(generated(aid, valid, t)) == fresh


def test_re_stamped_bytes_are_the_bytes_built_afresh():
    """mc.wire_restamped (the aid in use, the camera's transform): the first message's bytes with another stamp are
    what serialising the message afresh gives, and they carry a message with that stamp (the in-process view)."""
    from avrd_common import geometry as geo
    from avrd_ros import msg_convert as mc
    from avrd_sim import viz

    lamps = [np.asarray(geo.Geometry().lamps, dtype=float), np.asarray(geo.Geometry().lamps, dtype=float) + 1.0]
    markers, cache = viz.AidInUseMarkers(lamps), {}
    for aid, valid, t in ((0, True, 1.0), (0, False, 2.25), (0, True, 3.5), (1, True, 4.0), (0, True, 1e3 + 1 / 30)):
        fresh = mc.wire(viz.aid_in_use_marker, lamps, aid, valid, t)
        got = markers.wire(aid, valid, t)
        assert got == fresh and got.message.header == fresh.message.header, (aid, valid, t)
        assert got.message.points == fresh.message.points and got.message.color == fresh.message.color
        args = ("chase", "camera", (0.5, 0.0, 1.25), (0, 0, 0, 1))
        tf = mc.wire_restamped(cache, "camera", t, mc.transform_to_msg, t, *args)
        assert tf == mc.wire(mc.transform_to_msg, t, *args) and mc.seconds(tf.message.header.stamp) == pytest.approx(t)
    assert len(cache) == 1
