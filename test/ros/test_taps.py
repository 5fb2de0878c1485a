"""avrd_ros.taps: a listener in the publisher's process hears the very bytes DDS delivers, per context and topic."""
from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def graph():
    """Two contexts (two runs in one process), each with a node and an executor."""
    import contextlib

    import rclpy
    from rclpy.node import Node

    from avrd_bringup.isolation import domain_lease
    from avrd_ros.node_base import make_executor

    made = []
    with contextlib.ExitStack() as leases:
        for i in range(2):
            ctx = rclpy.Context()
            rclpy.init(context=ctx, domain_id=int(leases.enter_context(domain_lease())))
            node = Node(f"taps_test_{i}", context=ctx)
            made.append((ctx, node, make_executor(ctx)))
        yield made
        for ctx, node, executor in made:
            executor.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=ctx)


def _received(executor, node, msg_type, topic, publish, n=1, timeout=5.0):
    from avrd_ros.node_base import LOCKSTEP_QOS

    got: list[bytes] = []
    node.create_subscription(msg_type, topic, got.append, LOCKSTEP_QOS, raw=True)
    executor.add_node(node)
    publish()
    end = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return got


def test_a_tap_hears_the_bytes_a_dds_subscriber_gets_and_only_of_its_context_and_topic(graph):
    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import msg_convert as mc
    from avrd_ros import taps
    from avrd_ros.node_base import advertise

    (ctx, node, executor), (other_ctx, other_node, _) = graph
    heard: list[tuple[str, bytes]] = []
    elsewhere: list[tuple[str, bytes]] = []
    taps.add(ctx, tp.CLOCK, lambda topic, data: heard.append((topic, data)))
    taps.add(ctx, tp.RUN_STATUS, lambda topic, data: elsewhere.append((topic, data)))  # another topic: silent
    taps.add(other_ctx, tp.CLOCK, lambda topic, data: elsewhere.append((topic, data)))  # another run: silent
    assert taps.count(ctx, tp.CLOCK) == 1 and taps.count(ctx, tp.MEASUREMENT) == 0
    pub = advertise(node, Clock, tp.CLOCK)
    data = mc.wire(mc.clock_to_msg, 12.5)
    got = _received(executor, node, Clock, tp.CLOCK, lambda: pub.publish(data))
    assert heard == [(tp.CLOCK, data)]  # in the publish call itself, before any spinning
    assert got == [data], "DDS delivers the same bytes the tap heard"
    assert elsewhere == []
    assert other_node.count_subscribers(tp.CLOCK) == 0


def test_a_generated_message_reaches_a_tap_as_the_same_bytes_every_time_and_a_removed_tap_hears_nothing(graph):
    from visualization_msgs.msg import Marker

    from avrd_common import topics as tp
    from avrd_ros import cdr, taps
    from avrd_ros.node_base import advertise
    from avrd_sim import viz

    ctx, node, executor = graph[0]
    heard: list[bytes] = []

    def tap(topic, data):
        heard.append(data)

    taps.add(ctx, tp.AID_MARKER, tap)
    pub = advertise(node, Marker, tp.AID_MARKER)
    lamps = [[[1.0, 0.5, -0.25], [1.0, -0.5, 0.0], [1.0, 0.0, 0.75]]]
    for _ in range(3):  # rclpy's serialiser leaves the padding as it finds it; what is published is zero-padded
        pub.publish(viz.aid_in_use_marker(lamps, 0, True, 4.5))
    assert len(heard) == 3 and heard[0] == heard[1] == heard[2]
    back = cdr.decoder(Marker)(heard[0])
    assert back.ns == "aid_in_use" and back.header.stamp.sec == 4 and len(back.points) == 3
    assert cdr.encode(back) == heard[0]
    taps.remove(ctx, tap)
    assert taps.count(ctx, tp.AID_MARKER) == 0
    pub.publish(viz.aid_in_use_marker(lamps, 0, False, 5.0))
    assert len(heard) == 3
