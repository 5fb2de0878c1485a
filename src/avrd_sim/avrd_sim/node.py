"""sim_node: owns /clock and the truth; advances one decision cycle (DOCK, 400) per guidance answer.

Lockstep: publish cycle k's flash truth → wait for measurement k and ThrusterCommand k → ``SimStage.step``
(close cycle k, open k+1) → publish. A node that does not answer within ``run.node_timeout_s`` (wall clock)
ends the run as ``aborted``, naming the first stage of the chain whose cycle-k output never arrived.

Pacing (``./avrd run --live --pace X``: someone watches): the sim computes cycle k+1 as soon as its inputs are in,
exactly as unpaced, and only *publishes* it once X times real time allows (sim time since the pacing anchor / X
of wall time since it). Nothing else waits on wall time, so a paced run is the unpaced run, slower: the same
outcome and trajectory (tested). The schedule is anchored, not per cycle, so timer latency does not accumulate;
when the graph itself is slower than X (a slow external node), the anchor moves to that cycle instead of
bursting to catch up. In its own process the sim reads X from ``$AVRD_PACE`` (the runner sets it).
"""
from __future__ import annotations

import math
import os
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
from avrd_common import topics as tp
from avrd_common.aids import aid_geometries, aids_of
from avrd_common.cycle_gate import CycleGate
from avrd_common.faults import FaultsConfig
from avrd_common.outcomes import Outcome
from avrd_common.run_config import RunConfig
from avrd_common.sensor_types import RangeDirection as RangeDirectionData
from avrd_common.sensor_types import VelocityIncrement as VelocityIncrementData
from avrd_common.types import SimInput, SimOutput
from avrd_common.wiring import Wiring
from avrd_msgs.msg import (
    AttitudeEstimate,
    ChaseState,
    CycleTruth,
    NavMeasurement,
    PositionEstimate,
    RangeDirection,
    RunStatus,
    TargetState,
    ThrusterCommand,
    VelocityIncrement,
)
from avrd_ros import intra_process
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, advertise, node_options, run_standalone, section, subscribe

from . import viz
from .config import ChaseConfig, ImuConfig, SensorsConfig, TargetConfig
from .stage import make_sim

PACE_VAR = "AVRD_PACE"
"""Environment variable a sim in its own process reads its pace from (unset or empty: unpaced)."""


def rf_to_msg(x: RangeDirectionData) -> RangeDirection:
    """The RF aid's sample as its message (avrd_msgs/RangeDirection)."""
    return mc.new_message(RangeDirection, header=mc.header(x.t), cycle=int(x.cycle), valid=bool(x.valid),
                          reason=str(x.reason), range=float(x.range_m), direction=mc.vec3(x.direction_body),
                          range_sigma=float(x.range_sigma_m), direction_sigma=float(x.direction_sigma_rad))


def accel_to_msg(x: VelocityIncrementData) -> VelocityIncrement:
    """The accelerometers' sample as its message (avrd_msgs/VelocityIncrement)."""
    return mc.new_message(VelocityIncrement, header=mc.header(x.t), cycle=int(x.cycle), valid=bool(x.valid),
                          interval_start=mc.stamp(x.t_start), delta_p=mc.vec3(x.delta_p), delta_v=mc.vec3(x.delta_v),
                          covariance=[float(v) for v in np.asarray(x.cov, dtype=float).reshape(36)])


def check_pace(pace: float | None) -> float | None:
    """``pace`` if it is a positive finite number (or None: unpaced); ValueError otherwise."""
    if pace is None:
        return None
    pace = float(pace)
    if not (math.isfinite(pace) and pace > 0.0):
        raise ValueError(f"pace must be a positive number (times real time), got {pace!r}")
    return pace


class SimNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None, pace: float | None = None) -> None:
        super().__init__(tp.SIM, context=context, **node_options(scenario))
        self.pace = check_pace(pace)
        self._pace_anchor: tuple[float, float] | None = None  # (wall, sim t0) the schedule counts from
        self._paced: tuple[SimOutput, float] | None = None  # a computed cycle waiting for its wall time
        self.run_config = section(scenario, "run", RunConfig)
        self.wiring = Wiring.of(scenario)
        self.stage = make_sim(section(scenario, "target", TargetConfig), section(scenario, "chase", ChaseConfig),
                              section(scenario, "imu", ImuConfig), self.run_config, int(scenario["seed"]),
                              faults=section(scenario, "faults", FaultsConfig),
                              sensors=section(scenario, "sensors", SensorsConfig) if "sensors" in scenario else None)
        self.truth = self.stage.truth
        self.geometry = geo.Geometry()
        # every docking aid's lamps (target frame) for Foxglove: all dimmed at start, the measured one each cycle
        self.aid_lamps = [g.lamps for g in aid_geometries(self.geometry, aids_of(scenario["target"]))]
        self.aid_in_use = viz.AidInUseMarkers(self.aid_lamps)  # built inside mc.wire: rosbags' classes
        self._camera_tf: dict[str, bytes] = {}  # the camera's fixed transform, serialised once (mc.wire_restamped)
        q = LOCKSTEP_QOS
        self.pub_clock = advertise(self, Clock, tp.CLOCK, 10)
        self.pub_cycle = advertise(self, CycleTruth, tp.CYCLE_TRUTH, q)
        self.pub_chase = advertise(self, ChaseState, tp.CHASE_TRUTH, q)
        self.pub_target = advertise(self, TargetState, tp.TARGET_TRUTH, q)
        self.pub_status = advertise(self, RunStatus, tp.RUN_STATUS, q)
        self.pub_tf = {name: advertise(self, TransformStamped, topic, q)
                       for name, topic in (("target", tp.TF_TARGET), ("chase", tp.TF_CHASE), ("camera", tp.TF_CAMERA))}
        self.pub_markers = advertise(self, MarkerArray, tp.MARKERS, q)
        self.pub_path = advertise(self, Marker, tp.PATH_MARKER, q)
        self.pub_aid = advertise(self, Marker, tp.AID_MARKER, q)
        # the auxiliary sensors (issue 13), each on its own topic when the scenario enables it
        self.pub_rf = advertise(self, RangeDirection, tp.RF, q) if self.wiring.rf else None
        self.pub_accel = advertise(self, VelocityIncrement, tp.ACCELEROMETER, q) if self.wiring.accelerometer \
            else None
        # cycle k closes when guidance's command k and the measurement k (target-lost monitor) are both in
        self.gate = CycleGate({"cmd", "meas"}, self._close_cycle)
        subscribe(self, ThrusterCommand, tp.THRUSTER_COMMAND, lambda m: self.gate.put("cmd", m.cycle, m), q)
        subscribe(self, NavMeasurement, tp.MEASUREMENT, self._on_measurement, q)
        # progress of the other stages, only to name the one that stops answering
        self.seen = {"measurement": -1, "position": -1, "attitude": -1}
        subscribe(self, PositionEstimate, tp.POSITION_ESTIMATE, lambda m: self._saw("position", m), q)
        subscribe(self, AttitudeEstimate, tp.ATTITUDE_ESTIMATE, lambda m: self._saw("attitude", m), q)
        self.state = "discovery"
        self.done = False
        self.final_status: RunStatus | None = None
        self.path: list[np.ndarray] = []
        self._path_sent = 0  # points of self.path already sent in a segment (viz.path_marker)
        self.cycle = -1
        self._since = time.monotonic()
        self.wall_per_cycle: list[float] = []
        self.busy_s = 0.0  # wall time in the sim's own work (propagation and publishing)
        # a wall-clock (steady) timer: with use_sim_time a ROS-time timer would wait for the /clock we publish;
        # finer when paced (it releases the cycles waiting for their wall time)
        self._timer = self.create_timer(0.02 if self.pace is None else 0.005, self._tick,
                                        clock=RclClock(clock_type=ClockType.STEADY_TIME))

    # --- lockstep ------------------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        if self.state == "discovery":
            missing = self._graph_missing()
            if not missing:
                self.pub_markers.publish(mc.wire(self._scene))
                self._release(self.stage.step(SimInput()))
            elif now - self._since > self.run_config.discovery_timeout_s:
                self._abort(f"discovery: no match within {self.run_config.discovery_timeout_s:.0f} s for "
                            f"{', '.join(missing)}")
        elif self.state == "pacing" and self._paced is not None and now >= self._paced[1]:
            out, _ = self._paced
            self._paced = None
            self._publish(out)
        elif self.state == "waiting" and now - self._since > self.run_config.node_timeout_s:
            self._abort(f"{self._who_is_late()} did not answer cycle {self.cycle} within "
                        f"{self.run_config.node_timeout_s:g} s")

    def _scene(self) -> MarkerArray:
        """The scene (viz.scene_markers) and every docking aid's lamps (viz.aid_markers), in one MarkerArray."""
        scene = viz.scene_markers(self.geometry)
        scene.markers.extend(viz.aid_markers(self.aid_lamps).markers)
        return scene

    def _graph_missing(self) -> list[str]:
        """The topics not yet matched as the wiring expects; an in-process listener (``--mode single``: the recorder's
        tap, the other nodes' in-process subscriptions; avrd_ros.intra_process) counts as a subscriber."""
        missing = []
        for topic, (pubs, subs) in self.wiring.expected_graph().items():
            n_pub = self.count_publishers(topic)
            n_sub = self.count_subscribers(topic) + intra_process.count(self.context, topic)
            if n_pub < pubs:
                missing.append(f"{topic} (no publisher: {tp.BY_NAME[topic].publisher})")
            elif n_sub < subs:
                missing.append(f"{topic} ({n_sub} of {subs} subscribers)")
        return missing

    def _who_is_late(self) -> str:
        if self.wiring.oracle:
            return tp.GUIDANCE
        if self.seen["measurement"] < self.cycle:
            return tp.VISION
        if self.seen["position"] < self.cycle:
            return tp.POSITION
        if self.wiring.attitude_filter and self.seen["attitude"] < self.cycle:
            return tp.ATTITUDE
        return tp.GUIDANCE

    def _saw(self, key: str, msg) -> None:
        self.seen[key] = max(self.seen[key], int(msg.cycle))

    def _on_measurement(self, msg: NavMeasurement) -> None:
        self._saw("measurement", msg)
        self.gate.put("meas", msg.cycle, msg)

    def _close_cycle(self, cycle: int, inputs: dict[str, Any]) -> None:
        if self.state != "waiting" or cycle != self.cycle:
            return
        started = time.perf_counter()
        self.wall_per_cycle.append(time.monotonic() - self._since)
        try:
            meas = inputs["meas"]
            self.pub_aid.publish(self.aid_in_use.wire(int(meas.aid), bool(meas.valid), self.truth.t))
            out = self.stage.step(SimInput(mc.command_from_msg(inputs["cmd"]), mc.measurement_from_msg(meas)))
            self._release(out)
        finally:
            self.busy_s += time.perf_counter() - started

    def _release(self, out: SimOutput) -> None:
        """Publish ``out`` now, or — paced — keep it until its wall time comes (``_tick`` publishes it then).

        The end of the run is never held back, nor is anything when unpaced.
        """
        if self.pace is None or out.cycle is None or out.end is not None:
            self._publish(out)
            return
        now, t0 = time.monotonic(), float(out.cycle.t0)
        if self._pace_anchor is None:
            self._pace_anchor = (now, t0)
        due = self._pace_anchor[0] + (t0 - self._pace_anchor[1]) / self.pace
        if now >= due:  # the graph is at or behind the schedule: go on from here, no burst to catch up
            self._pace_anchor = (now, t0)
            self._publish(out)
            return
        self._paced = (out, due)
        self.state = "pacing"

    # --- output --------------------------------------------------------------------------------
    def _publish(self, out: SimOutput) -> None:
        if out.cycle is not None:
            self.cycle = out.cycle.cycle
            self._publish_cycle(out)
        if out.end is not None:
            self.pub_path.publish(mc.wire(viz.path_marker, self.truth.t, self.path))
            self._end("finished", out.end.outcome, "")
            return
        self.state = "waiting"
        self._since = time.monotonic()

    def _publish_cycle(self, out: SimOutput) -> None:
        ci = out.cycle
        assert ci is not None
        fuel = float(out.fuel_used_kg)
        if self.pub_rf is not None and self.stage.rf is not None:  # before the truth: they gate the same cycle
            self.pub_rf.publish(mc.wire(rf_to_msg, self.stage.rf))
        if self.pub_accel is not None and self.stage.accel is not None:
            self.pub_accel.publish(mc.wire(accel_to_msg, self.stage.accel))
        # published serialised (mc.wire: rosbags' serde): the same messages, without rclpy's field-by-field conversion
        cycle = mc.wire(mc.cycle_to_msg, ci, fuel)
        self.pub_cycle.publish(cycle)
        # the truth topics: the 4th flash's states (the epoch), as the cycle message has them (mc.wire_part)
        epoch, sent = ci.flashes[3], cycle.message.flashes[3]  # type: ignore[attr-defined]
        self.pub_chase.publish(mc.wire_part(sent.chase))
        self.pub_target.publish(mc.wire_part(sent.target))
        t = epoch.chase.t
        self.pub_tf["target"].publish(mc.wire(mc.transform_to_msg, t, "primary", "target", (0, 0, 0),
                                              epoch.target.attitude))
        self.pub_tf["chase"].publish(mc.wire(mc.transform_of, t, "primary", "chase", sent.chase.position,
                                             sent.chase.attitude))
        self.pub_tf["camera"].publish(mc.wire_restamped(self._camera_tf, "camera", t, mc.transform_to_msg, t, "chase",
                                                        "camera", self.geometry.camera_offset, (0, 0, 0, 1)))
        self.path.append(epoch.chase.position.copy())
        if ci.cycle % viz.PATH_EVERY_CYCLES == 0 and len(self.path) > 1:
            segment = self.path[max(self._path_sent - 1, 0):]  # from the previous segment's last point: they join
            self.pub_path.publish(mc.wire(viz.path_marker, t, segment, ci.cycle // viz.PATH_EVERY_CYCLES))
            self._path_sent = len(self.path)
        self.pub_clock.publish(mc.wire(mc.clock_to_msg, self.truth.t))
        self.pub_status.publish(mc.wire(self._status, "running"))

    def _status(self, state: str, outcome: str = "", detail: str = "") -> RunStatus:
        return mc.run_status_to_msg(self.truth.t, max(self.cycle, 0), state, outcome, float(self.truth.fuel_used),
                                    self.truth.outcome, self.truth.tip_distance(), detail)

    def _abort(self, why: str) -> None:
        self.get_logger().error(f"run aborted: {why}")
        self._end("aborted", Outcome.ABORTED, why)

    def _end(self, state: str, outcome: str, detail: str) -> None:
        msg = self._status(state, str(outcome), detail)
        self.pub_status.publish(msg)
        self.state = "done"
        self.done = True
        self._timer.cancel()
        self.final_status = msg


def main(argv: list[str] | None = None) -> int:
    pace = check_pace(float(os.environ[PACE_VAR])) if os.environ.get(PACE_VAR) else None
    return run_standalone(lambda scenario, context=None: SimNode(scenario, context=context, pace=pace), argv)


if __name__ == "__main__":
    raise SystemExit(main())
