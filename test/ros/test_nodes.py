"""Each node adapter on its own, driven by an rclpy executor: messages in, outputs and cycle gating checked.

A probe node plays the rest of the graph: it publishes the node's inputs one by one and records what the node
publishes. Every node must (1) not answer cycle k before all of cycle k's inputs are in, whatever their order,
and (2) answer with exactly what its stage's ``step`` gives for the same inputs (the pure stage, through the
wire), so the node is only a message adapter.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from avrd_common import topics as tp

pytestmark = pytest.mark.ros


class Harness:
    """One context, one executor, the node under test and a probe node."""

    def __init__(self, node_cls, scenario):
        import rclpy

        from avrd_bringup.assembly import node_parameter
        from avrd_ros.node_base import LOCKSTEP_QOS, make_executor

        self.qos = LOCKSTEP_QOS
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=_free_domain())
        self.sc = node_parameter(scenario)
        self.node = node_cls(self.sc, context=self.ctx)
        self.probe = rclpy.create_node("probe", context=self.ctx)
        self.exe = make_executor(self.ctx)
        self.exe.add_node(self.node)
        self.exe.add_node(self.probe)
        self.got: dict[str, list] = {}
        self.pubs: dict[str, object] = {}

    def listen(self, msg_type, topic: str) -> None:
        self.got[topic] = []
        self.probe.create_subscription(msg_type, topic, self.got[topic].append, self.qos)

    def publisher(self, msg_type, topic: str):
        self.pubs[topic] = self.probe.create_publisher(msg_type, topic, self.qos)
        return self.pubs[topic]

    def send(self, topic: str, msg) -> None:
        self.pubs[topic].publish(msg)

    def spin(self, until=None, timeout: float = 3.0) -> None:
        """Spin until ``until()`` holds (or, without it, for a short quiet while)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.exe.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return
        if until is not None:
            raise AssertionError("the node did not answer in time")

    def matched(self) -> None:
        """Wait until every probe publisher reaches the node and the probe hears the node."""
        self.spin(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()), timeout=10.0)

    def close(self) -> None:
        import rclpy

        self.exe.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.ctx)


def _free_domain() -> int:
    import os

    return 150 + os.getpid() % 50


def _pure_cycles(scenario, n: int):
    """The first ``n`` cycles of the pure pipeline: the inputs each node sees and what its stage answers."""
    from avrd_bringup import pipeline

    return pipeline.run_pure(scenario, record=True).history[:n]


@pytest.fixture
def nominal():
    from avrd_bringup import scenario

    return scenario.load("nominal", ["run.image_every_cycles=1"], seed=2)


def test_position_filter_node_waits_for_measurement_and_previous_command(nominal):
    from avrd_estimation.node import PositionFilterNode
    from avrd_msgs.msg import NavMeasurement, PositionEstimate, ThrusterCommand
    from avrd_ros import msg_convert as mc

    hist = _pure_cycles(nominal, 3)
    h = Harness(PositionFilterNode, nominal)
    try:
        h.listen(PositionEstimate, tp.POSITION_ESTIMATE)
        h.publisher(NavMeasurement, tp.MEASUREMENT)
        h.publisher(ThrusterCommand, tp.THRUSTER_COMMAND)
        h.matched()
        out = h.got[tp.POSITION_ESTIMATE]
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[0].measurement))
        h.spin(lambda: len(out) == 1)
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[1].measurement))  # cycle 1 needs command 0 first
        h.spin()
        assert len(out) == 1, "cycle 1 answered before command 0 arrived"
        h.send(tp.THRUSTER_COMMAND, mc.command_to_msg(hist[0].command))
        h.spin(lambda: len(out) == 2)
        for msg, rec in zip(out, hist, strict=False):
            est = mc.position_from_msg(msg)
            assert est.cycle == rec.cycle and np.array_equal(est.state, rec.position.state)
            assert np.array_equal(est.cov, rec.position.cov) and est.t == rec.position.t
    finally:
        h.close()


def test_attitude_filter_node_answers_what_its_stage_answers(nominal):
    from avrd_estimation.node import AttitudeFilterNode
    from avrd_msgs.msg import AttitudeEstimate, NavMeasurement, ThrusterCommand
    from avrd_ros import msg_convert as mc

    hist = _pure_cycles(nominal, 3)
    h = Harness(AttitudeFilterNode, nominal)
    try:
        h.listen(AttitudeEstimate, tp.ATTITUDE_ESTIMATE)
        h.publisher(NavMeasurement, tp.MEASUREMENT)
        h.publisher(ThrusterCommand, tp.THRUSTER_COMMAND)
        h.matched()
        out = h.got[tp.ATTITUDE_ESTIMATE]
        # out of order: command 0 and measurement 2 before measurement 1
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[0].measurement))
        h.send(tp.THRUSTER_COMMAND, mc.command_to_msg(hist[0].command))
        h.send(tp.THRUSTER_COMMAND, mc.command_to_msg(hist[1].command))
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[2].measurement))
        h.spin(lambda: len(out) >= 1)
        h.spin()
        assert [m.cycle for m in out] == [0], "cycle 2 answered before cycle 1"
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[1].measurement))
        h.spin(lambda: len(out) == 3)
        assert [m.cycle for m in out] == [0, 1, 2]
        for msg, rec in zip(out, hist, strict=True):
            est = mc.attitude_from_msg(msg)
            assert np.array_equal(est.state, rec.attitude.state) and np.array_equal(est.cov, rec.attitude.cov)
    finally:
        h.close()


def test_vision_node_gates_on_truth_and_the_previous_estimate(nominal):
    from sensor_msgs.msg import CompressedImage

    from avrd_msgs.msg import AttitudeEstimate, CycleTruth, NavMeasurement, PositionEstimate
    from avrd_ros import msg_convert as mc
    from avrd_vision.node import VisionNode

    hist = _pure_cycles(nominal, 2)
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput

    st = build_stages(nominal)
    cycles = [st.sim.step(SimInput())]
    cycles.append(st.sim.step(SimInput(hist[0].command, hist[0].measurement)))
    h = Harness(VisionNode, nominal)
    try:
        h.listen(NavMeasurement, tp.MEASUREMENT)
        h.listen(CompressedImage, tp.CAMERA_IMAGE)
        h.publisher(CycleTruth, tp.CYCLE_TRUTH)
        h.publisher(AttitudeEstimate, tp.ATTITUDE_ESTIMATE)
        h.publisher(PositionEstimate, tp.POSITION_ESTIMATE)
        h.matched()
        out = h.got[tp.MEASUREMENT]
        h.send(tp.CYCLE_TRUTH, mc.cycle_to_msg(cycles[0].cycle))
        h.spin(lambda: len(out) == 1)
        h.send(tp.CYCLE_TRUTH, mc.cycle_to_msg(cycles[1].cycle))
        h.send(tp.ATTITUDE_ESTIMATE, mc.attitude_to_msg(hist[0].attitude))
        h.spin()
        assert len(out) == 1, "cycle 1 imaged before the position estimate of cycle 0 (its pose prior)"
        h.send(tp.POSITION_ESTIMATE, mc.position_to_msg(hist[0].position))
        h.spin(lambda: len(out) == 2)
        for msg, rec in zip(out, hist, strict=True):
            m = mc.measurement_from_msg(msg)
            assert m.valid == rec.measurement.valid and m.t == rec.measurement.t
            assert np.array_equal(m.chase_position, rec.measurement.chase_position, equal_nan=True)
        h.spin(lambda: len(h.got[tp.CAMERA_IMAGE]) == 2)  # image_every_cycles=1: one PNG per cycle
    finally:
        h.close()


def test_guidance_node_answers_once_all_three_inputs_are_in(nominal):
    from avrd_guidance.node import GuidanceNode
    from avrd_msgs.msg import AttitudeEstimate, GuidanceStatus, NavMeasurement, PositionEstimate, ThrusterCommand
    from avrd_ros import msg_convert as mc

    hist = _pure_cycles(nominal, 2)
    h = Harness(GuidanceNode, nominal)
    try:
        h.listen(ThrusterCommand, tp.THRUSTER_COMMAND)
        h.listen(GuidanceStatus, tp.GUIDANCE_STATUS)
        h.publisher(NavMeasurement, tp.MEASUREMENT)
        h.publisher(PositionEstimate, tp.POSITION_ESTIMATE)
        h.publisher(AttitudeEstimate, tp.ATTITUDE_ESTIMATE)
        h.matched()
        out = h.got[tp.THRUSTER_COMMAND]
        for k, rec in enumerate(hist):
            h.send(tp.MEASUREMENT, mc.measurement_to_msg(rec.measurement))
            h.send(tp.ATTITUDE_ESTIMATE, mc.attitude_to_msg(rec.attitude))
            h.spin()
            assert len(out) == k, f"cycle {k} commanded without its position estimate"
            h.send(tp.POSITION_ESTIMATE, mc.position_to_msg(rec.position))
            h.spin(lambda k=k: len(out) == k + 1)
            cmd = mc.command_from_msg(out[k])
            assert cmd.cycle == rec.cycle and cmd.t == rec.command.t
            assert np.array_equal(cmd.durations, rec.command.durations) and cmd.lens == rec.command.lens
        h.spin(lambda: len(h.got[tp.GUIDANCE_STATUS]) == 2)
        assert h.got[tp.GUIDANCE_STATUS][0].mode == hist[0].status.mode
    finally:
        h.close()


def test_sim_node_waits_for_the_graph_then_for_command_and_measurement(nominal):
    from avrd_common.wiring import Wiring
    from avrd_msgs.msg import (
        AttitudeEstimate,
        CycleTruth,
        NavMeasurement,
        PositionEstimate,
        RunStatus,
        ThrusterCommand,
    )
    from avrd_ros import msg_convert as mc
    from avrd_sim.node import SimNode

    hist = _pure_cycles(nominal, 2)
    h = Harness(SimNode, nominal)
    try:
        h.listen(CycleTruth, tp.CYCLE_TRUTH)
        types = {tp.CYCLE_TRUTH: CycleTruth, tp.MEASUREMENT: NavMeasurement, tp.POSITION_ESTIMATE: PositionEstimate,
                 tp.ATTITUDE_ESTIMATE: AttitudeEstimate, tp.THRUSTER_COMMAND: ThrusterCommand,
                 tp.RUN_STATUS: RunStatus}
        for topic in (tp.MEASUREMENT, tp.POSITION_ESTIMATE, tp.ATTITUDE_ESTIMATE, tp.THRUSTER_COMMAND):
            h.publisher(types[topic], topic)
        h.matched()
        out = h.got[tp.CYCLE_TRUTH]
        h.spin()
        assert out == [], "the sim started before the graph it expects was there"
        # play the rest of the graph's subscribers until every expected endpoint is matched
        sink: list = []
        for topic, (_pubs, subs) in Wiring.of(h.sc).expected_graph().items():
            while h.node.count_subscribers(topic) < subs:
                h.probe.create_subscription(types[topic], topic, sink.append, h.qos)
                h.spin(timeout=0.2)
        h.spin(lambda: len(out) == 1, timeout=10.0)
        truth0 = mc.cycle_from_msg(out[0])
        assert np.array_equal(truth0.flashes[-1].chase.position, hist[0].truth.chase.position)
        h.send(tp.THRUSTER_COMMAND, mc.command_to_msg(hist[0].command))
        h.spin()
        assert len(out) == 1, "cycle 0 closed without its measurement (the target-lost monitor needs it)"
        h.send(tp.MEASUREMENT, mc.measurement_to_msg(hist[0].measurement))
        h.spin(lambda: len(out) == 2)
        truth1 = mc.cycle_from_msg(out[1])
        assert truth1.cycle == 1 and np.array_equal(truth1.flashes[-1].chase.position, hist[1].truth.chase.position)
    finally:
        h.close()
