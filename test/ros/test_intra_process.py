"""avrd_ros.intra_process: in the publisher's process, a tap hears the very bytes DDS delivers, an in-process
subscription gets them at the next drain, per context and topic."""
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
    from avrd_ros import intra_process as taps
    from avrd_ros import msg_convert as mc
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
    from avrd_ros import cdr
    from avrd_ros import intra_process as taps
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


def test_an_in_process_subscription_gets_each_publication_at_the_next_drain_in_order_nested_ones_too(graph):
    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import intra_process
    from avrd_ros import msg_convert as mc
    from avrd_ros.node_base import advertise, subscribe

    (ctx, node, _executor), (other_ctx, other_node, _) = graph
    intra_process.deliver_in_process(ctx, {tp.CLOCK, tp.RUN_STATUS})
    assert intra_process.in_process(ctx, tp.CLOCK) and not intra_process.in_process(ctx, tp.MEASUREMENT)
    assert not intra_process.in_process(other_ctx, tp.CLOCK), "another run's graph is its own"
    got: list[tuple[str, int]] = []
    relay = advertise(node, Clock, tp.RUN_STATUS)  # any topic: the relay republishes what it gets
    subscribe(node, Clock, tp.CLOCK, lambda m: (got.append(("clock", m.clock.sec)),
                                                relay.publish(mc.wire(mc.clock_to_msg, m.clock.sec + 100.0))))
    subscribe(node, Clock, tp.RUN_STATUS, lambda m: got.append(("relay", m.clock.sec)))
    assert node.count_subscribers(tp.CLOCK) == 0, "no DDS subscription"
    assert intra_process.count(ctx, tp.CLOCK) == 1 and intra_process.count(other_ctx, tp.CLOCK) == 0
    pub = advertise(node, Clock, tp.CLOCK)
    other_pub = advertise(other_node, Clock, tp.CLOCK)
    for t in (1.0, 2.0):
        pub.publish(mc.wire(mc.clock_to_msg, t))
    other_pub.publish(mc.wire(mc.clock_to_msg, 9.0))
    assert got == [] and intra_process.pending(ctx) and not intra_process.pending(other_ctx)
    assert intra_process.drain(ctx) == 4  # two clocks, then the two relays they published meanwhile
    assert got == [("clock", 1), ("clock", 2), ("relay", 101), ("relay", 102)]
    assert not intra_process.pending(ctx) and intra_process.drain(ctx) == 0


def test_a_drain_gives_control_back_within_its_budget_when_deliveries_beget_deliveries(graph):
    """In one process the whole lockstep is in-process deliveries: a drain must not run the docking in one call."""
    import time

    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import intra_process
    from avrd_ros import msg_convert as mc
    from avrd_ros.node_base import advertise, subscribe

    ctx, node, _executor = graph[0]
    intra_process.deliver_in_process(ctx, {tp.CLOCK})
    pub = advertise(node, Clock, tp.CLOCK)
    subscribe(node, Clock, tp.CLOCK, lambda m: pub.publish(mc.wire(mc.clock_to_msg, m.clock.sec + 1.0)))
    pub.publish(mc.wire(mc.clock_to_msg, 0.0))
    t0 = time.perf_counter()
    n = intra_process.drain(ctx, budget_s=0.02)
    assert time.perf_counter() - t0 < 0.5 and n > 1 and intra_process.pending(ctx)
