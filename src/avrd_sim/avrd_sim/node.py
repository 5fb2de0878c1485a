"""sim_node: owns /clock and the truth; advances one decision cycle (DOCK, 400) per guidance answer.

Lockstep: publish cycle k's flash truth → wait for ThrusterCommand k → propagate 0.5 s → cycle k+1.
A node that does not answer within ``run.node_timeout_s`` (wall clock) ends the run as ``aborted``,
naming the first stage of the chain whose cycle-k output never arrived.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.clock import Clock as RclClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import Marker, MarkerArray

from avrd_common import geometry as geo
from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.profile import has_attitude_filter
from avrd_common.quaternion import rotate_to_primary
from avrd_common.ros_node import LOCKSTEP_QOS, node_options, run_standalone
from avrd_msgs.msg import (
    AttitudeEstimate,
    ChaseState,
    CycleTruth,
    NavMeasurement,
    PositionEstimate,
    RunStatus,
    TargetState,
    ThrusterCommand,
)

from . import viz
from .core.lost_target import LostTargetMonitor
from .stage import make_truth


class SimNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        super().__init__(tp.SIM, context=context, **node_options(scenario))
        self.scenario = scenario
        run = scenario.get("run", {})
        self.node_timeout = float(run.get("node_timeout_s", 5.0))
        self.discovery_timeout = float(run.get("discovery_timeout_s", 30.0))
        self.expected_graph: dict[str, list[int]] = scenario.get("_graph", {})
        self.oracle = scenario.get("guidance_mode") == "oracle"
        self.attitude_filter = has_attitude_filter(scenario.get("profile", "phase3"))
        self.truth = make_truth(scenario)
        self.lost = LostTargetMonitor(float(run.get("lost_target_after_s", 0.0)))
        self._lost_at_cycle = -1
        self.geometry = geo.Geometry()
        q = LOCKSTEP_QOS
        self.pub_clock = self.create_publisher(Clock, tp.CLOCK, 10)
        self.pub_cycle = self.create_publisher(CycleTruth, tp.CYCLE_TRUTH, q)
        self.pub_chase = self.create_publisher(ChaseState, tp.CHASE_TRUTH, q)
        self.pub_target = self.create_publisher(TargetState, tp.TARGET_TRUTH, q)
        self.pub_status = self.create_publisher(RunStatus, tp.RUN_STATUS, q)
        self.pub_tf = {name: self.create_publisher(TransformStamped, topic, q)
                       for name, topic in (("target", tp.TF_TARGET), ("chase", tp.TF_CHASE), ("camera", tp.TF_CAMERA))}
        self.pub_markers = self.create_publisher(MarkerArray, tp.MARKERS, q)
        self.pub_path = self.create_publisher(Marker, tp.PATH_MARKER, q)
        self.create_subscription(ThrusterCommand, tp.THRUSTER_COMMAND, self._on_command, q)
        # progress of the other stages, only to name the one that stops answering
        self.seen = {"measurement": -1, "position": -1, "attitude": -1}
        self.create_subscription(NavMeasurement, tp.MEASUREMENT, lambda m: self._saw("measurement", m), q)
        self.create_subscription(PositionEstimate, tp.POSITION_ESTIMATE, lambda m: self._saw("position", m), q)
        self.create_subscription(AttitudeEstimate, tp.ATTITUDE_ESTIMATE, lambda m: self._saw("attitude", m), q)
        self.state = "discovery"
        self.done = False
        self.result: dict[str, Any] = {}
        self.path: list[np.ndarray] = []
        self.cycle = -1
        self._since = time.monotonic()
        self.wall_per_cycle: list[float] = []
        self.busy_s = 0.0  # wall time in the sim's own work (propagation and publishing)
        # a wall-clock (steady) timer: with use_sim_time a ROS-time timer would wait for the /clock we publish
        self._timer = self.create_timer(0.02, self._tick, clock=RclClock(clock_type=ClockType.STEADY_TIME))

    # --- lockstep ------------------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        if self.state == "discovery":
            missing = self._graph_missing()
            if not missing:
                self.pub_markers.publish(viz.scene_markers(self.geometry))
                self._start_cycle()
            elif now - self._since > self.discovery_timeout:
                self._abort(f"discovery: no match within {self.discovery_timeout:.0f} s for {', '.join(missing)}")
        elif self.state == "waiting" and now - self._since > self.node_timeout:
            self._abort(f"{self._who_is_late()} did not answer cycle {self.cycle} within {self.node_timeout:g} s")

    def _graph_missing(self) -> list[str]:
        missing = []
        for topic, (pubs, subs) in self.expected_graph.items():
            n_pub, n_sub = self.count_publishers(topic), self.count_subscribers(topic)
            if n_pub < pubs:
                publisher = tp.BY_NAME[topic].publisher if topic in tp.BY_NAME else "?"
                missing.append(f"{topic} (no publisher: {publisher})")
            elif n_sub < subs:
                missing.append(f"{topic} ({n_sub} of {subs} subscribers)")
        return missing

    def _who_is_late(self) -> str:
        if self.oracle:
            return tp.GUIDANCE
        if self.seen["measurement"] < self.cycle:
            return tp.VISION
        if self.seen["position"] < self.cycle:
            return tp.POSITION
        if self.attitude_filter and self.seen["attitude"] < self.cycle:
            return tp.ATTITUDE
        return tp.GUIDANCE

    def _saw(self, key: str, msg) -> None:
        if key == "measurement" and msg.cycle > self.seen[key] and self.lost.update(mc.seconds(msg.header.stamp),
                                                                                   msg.valid):
            self._lost_at_cycle = int(msg.cycle)
        self.seen[key] = max(self.seen[key], int(msg.cycle))

    def _start_cycle(self) -> None:
        ci = self.truth.begin_cycle()
        self.cycle = ci.cycle
        self._publish_cycle(ci)
        if self.truth.outcome is not None:
            self._finish()
            return
        self.state = "waiting"
        self._since = time.monotonic()

    def _on_command(self, msg: ThrusterCommand) -> None:
        if self.state != "waiting" or msg.cycle != self.cycle:
            return
        started = time.perf_counter()
        try:
            self._advance(msg)
        finally:
            self.busy_s += time.perf_counter() - started

    def _advance(self, msg: ThrusterCommand) -> None:
        self.wall_per_cycle.append(time.monotonic() - self._since)
        if 0 <= self._lost_at_cycle <= self.cycle:
            self.truth.stop("target_lost")
            self._finish()
            return
        self.truth.end_cycle(mc.command_from_msg(msg))
        if self.truth.outcome is not None:
            self._finish()
        else:
            self._start_cycle()

    # --- output --------------------------------------------------------------------------------
    def _publish_cycle(self, ci) -> None:
        fuel = float(self.truth.fuel_used)
        self.pub_cycle.publish(mc.cycle_to_msg(ci, fuel))
        epoch = ci.flashes[3]
        self.pub_chase.publish(mc.chase_to_msg(epoch.chase, ci.cycle, fuel))
        self.pub_target.publish(mc.target_to_msg(epoch.target, ci.cycle))
        t = epoch.chase.t
        self.pub_tf["target"].publish(viz.transform(t, "primary", "target", (0, 0, 0), epoch.target.attitude))
        self.pub_tf["chase"].publish(viz.transform(t, "primary", "chase", epoch.chase.position, epoch.chase.attitude))
        self.pub_tf["camera"].publish(viz.transform(t, "chase", "camera", self.geometry.camera_offset, (0, 0, 0, 1)))
        self.path.append(epoch.chase.position.copy())
        if ci.cycle % 5 == 0:
            self.pub_path.publish(viz.path_marker(t, self.path))
        self.pub_clock.publish(Clock(clock=mc.stamp(self.truth.t)))
        self.pub_status.publish(self._status("running"))

    def _status(self, state: str, outcome: str = "", detail: str = "") -> RunStatus:
        o = self.truth.outcome
        chase, target = self.truth.chase_truth(), self.truth.target_truth()
        tip_c = chase.position + rotate_to_primary(chase.attitude, self.geometry.chase_docking_tip)
        tip_t = rotate_to_primary(target.attitude, self.geometry.target_docking_tip)
        return RunStatus(
            header=mc.header(self.truth.t), cycle=max(self.cycle, 0), state=state, outcome=outcome,
            sim_time=float(self.truth.t), fuel_used=float(self.truth.fuel_used),
            misalignment_deg=float(o.misalignment_deg) if o else float("nan"),
            closing_speed=float(o.closing_speed_mps) if o else float("nan"),
            lateral_miss=float(o.lateral_miss_m) if o else float("nan"),
            range=float(np.linalg.norm(tip_c - tip_t)), detail=detail,
        )

    def _finish(self) -> None:
        o = self.truth.outcome
        self.pub_path.publish(viz.path_marker(self.truth.t, self.path))
        self._end("finished", o.kind, "")

    def _abort(self, why: str) -> None:
        self.get_logger().error(f"run aborted: {why}")
        self._end("aborted", "aborted", why)

    def _end(self, state: str, outcome: str, detail: str) -> None:
        msg = self._status(state, outcome, detail)
        self.pub_status.publish(msg)
        self.state = "done"
        self.done = True
        self._timer.cancel()
        self.result = status_dict(msg)


def status_dict(msg: RunStatus) -> dict[str, Any]:
    return {
        "state": msg.state, "outcome": msg.outcome, "sim_time_s": msg.sim_time, "fuel_used_kg": msg.fuel_used,
        "misalignment_deg": msg.misalignment_deg, "closing_speed_mps": msg.closing_speed,
        "lateral_miss_m": msg.lateral_miss, "final_range_m": msg.range, "cycles": msg.cycle, "detail": msg.detail,
    }


def main(argv: list[str] | None = None) -> int:
    return run_standalone(SimNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
