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


def _spin_until(executor, done, timeout=10.0) -> bool:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return done()


def test_with_skip_unheard_rmw_gets_a_publication_only_while_a_dds_reader_has_matched_but_the_rmw_always_ones(graph):
    """rclcpp's rule for an intra-process publisher: nobody outside the process listens, nothing goes to rmw; a
    reader matching later gets what is published from then on (not the transient-local history), except on the
    ``rmw_always`` topics; the in-process listeners hear everything either way."""
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import intra_process
    from avrd_ros import msg_convert as mc
    from avrd_ros.node_base import LOCKSTEP_QOS, advertise

    ctx, node, executor = graph[0]
    intra_process.deliver_in_process(ctx, {tp.CLOCK, tp.RUN_STATUS}, skip_unheard=True, rmw_always={tp.RUN_STATUS})
    tapped: list[str] = []
    intra_process.add(ctx, tp.CLOCK, lambda topic, data: tapped.append(topic))
    quiet, always = advertise(node, Clock, tp.CLOCK), advertise(node, Clock, tp.RUN_STATUS)
    quiet.publish(mc.wire(mc.clock_to_msg, 1.0))  # nobody outside hears it: not sent
    always.publish(mc.wire(mc.clock_to_msg, 1.0))  # sent, and kept for a late reader (transient local)
    reader = Node("late_reader", context=ctx)
    got: dict[str, list[int]] = {tp.CLOCK: [], tp.RUN_STATUS: []}
    for topic in got:
        reader.create_subscription(Clock, topic, lambda m, topic=topic: got[topic].append(m.clock.sec), LOCKSTEP_QOS)
    executor.add_node(reader)
    try:
        assert _spin_until(executor, lambda: quiet.get_subscription_count() and always.get_subscription_count())
        time.sleep(intra_process.HEARD_RECHECK_S)  # the publisher asks rmw again after this long
        quiet.publish(mc.wire(mc.clock_to_msg, 2.0))
        assert _spin_until(executor, lambda: got[tp.CLOCK] and got[tp.RUN_STATUS])
        assert got == {tp.CLOCK: [2], tp.RUN_STATUS: [1]}
        assert tapped == [tp.CLOCK, tp.CLOCK], "the tap heard both"
    finally:
        executor.remove_node(reader)
        reader.destroy_node()


def test_a_wired_publication_reaches_an_in_process_subscription_as_its_own_message_plain_bytes_decoded(graph):
    """``mc.wire``'s bytes carry the message they were encoded from (cdr.Encoded): an in-process subscription gets
    that object, no decoding; bytes without it are decoded, to an equal message."""
    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import cdr, intra_process
    from avrd_ros import msg_convert as mc
    from avrd_ros.node_base import advertise, subscribe

    ctx, node, _executor = graph[0]
    intra_process.deliver_in_process(ctx, {tp.CLOCK})
    got: list = []
    subscribe(node, Clock, tp.CLOCK, got.append)
    pub = advertise(node, Clock, tp.CLOCK)
    data = mc.wire(mc.clock_to_msg, 3.25)
    assert type(data) is cdr.Encoded and data.message.clock.nanosec == 250_000_000
    pub.publish(data)
    pub.publish(bytes(mc.wire(mc.clock_to_msg, 3.25)))
    assert intra_process.drain(ctx) == 2
    assert got[0] is data.message
    assert got[1] is not data.message and got[1] == data.message


def test_sim_time_follows_clock_in_process_when_the_sim_is_in_the_process_else_through_dds(graph):
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from avrd_common import topics as tp
    from avrd_ros import intra_process
    from avrd_ros import msg_convert as mc
    from avrd_ros.node_base import advertise, node_options

    (ctx, node, _executor), (other_ctx, _other, _) = graph
    intra_process.deliver_in_process(ctx, {tp.CLOCK})
    timed = Node("sim_timed", context=ctx, **node_options({}))
    also = Node("sim_timed_too", context=ctx, **node_options({}))
    elsewhere = Node("sim_timed_elsewhere", context=other_ctx, **node_options({}))
    try:
        assert timed.count_subscribers(tp.CLOCK) == 2, "rclpy's TimeSource subscribes through DDS"
        assert intra_process.sim_time_in_process(timed) and intra_process.sim_time_in_process(also)
        assert timed.count_subscribers(tp.CLOCK) == 0 and intra_process.count(ctx, tp.CLOCK) == 2
        clock = advertise(node, Clock, tp.CLOCK)
        clock.publish(mc.wire(mc.clock_to_msg, 12.5))
        assert timed.get_clock().now().nanoseconds == 0, "at the next drain, not inside the publish"
        intra_process.drain(ctx)
        assert timed.get_clock().now().nanoseconds == also.get_clock().now().nanoseconds == 12_500_000_000
        clock.publish(mc.wire(mc.clock_to_msg, 13.25))  # each node its own clock, from one shared message
        intra_process.drain(ctx)
        assert timed.get_clock().now().nanoseconds == also.get_clock().now().nanoseconds == 13_250_000_000
        assert not intra_process.sim_time_in_process(elsewhere), "no in-process /clock there"
        assert elsewhere.count_subscribers(tp.CLOCK) == 1
    finally:
        timed.destroy_node()
        also.destroy_node()
        elsewhere.destroy_node()
