"""guidance_node: answers every lockstep cycle with a ThrusterCommand (and a GuidanceStatus).

Inputs per cycle k, gated by cycle number:
* paper guidance, phase3: measurement k (IMU, raw attitude), position estimate k, attitude estimate k;
* paper guidance, phase2: measurement k and position estimate k (no attitude filter in the old system);
* oracle: the truth of cycle k only.
The command takes effect at the thruster command change, COMMAND_OFFSET after the cycle's first flash.
"""
from __future__ import annotations

from typing import Any

from rclpy.node import Node

from avrd_common import constants as c
from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.cycle_gate import CycleGate
from avrd_common.profile import has_attitude_filter
from avrd_common.ros_node import LOCKSTEP_QOS, node_options, run_standalone
from avrd_msgs.msg import (
    AttitudeEstimate,
    CycleTruth,
    GuidanceStatus,
    NavMeasurement,
    PositionEstimate,
    ThrusterCommand,
)

from .stages import make_guidance


class GuidanceNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        super().__init__(tp.GUIDANCE, context=context, **node_options(scenario))
        self.oracle = scenario.get("guidance_mode") == "oracle"
        self.guidance = make_guidance(scenario)
        q = LOCKSTEP_QOS
        self.pub_cmd = self.create_publisher(ThrusterCommand, tp.THRUSTER_COMMAND, q)
        self.pub_status = self.create_publisher(GuidanceStatus, tp.GUIDANCE_STATUS, q)
        if self.oracle:
            self.gate = CycleGate({"truth"}, self._oracle_step)
            self.create_subscription(CycleTruth, tp.CYCLE_TRUTH, lambda m: self.gate.put("truth", m.cycle, m), q)
            return
        required = {"meas", "pos"} | ({"att"} if has_attitude_filter(scenario.get("profile", "phase3")) else set())
        self.gate = CycleGate(required, self._paper_step)
        self.create_subscription(NavMeasurement, tp.MEASUREMENT, lambda m: self.gate.put("meas", m.cycle, m), q)
        self.create_subscription(PositionEstimate, tp.POSITION_ESTIMATE, lambda m: self.gate.put("pos", m.cycle, m), q)
        if "att" in required:
            self.create_subscription(AttitudeEstimate, tp.ATTITUDE_ESTIMATE,
                                     lambda m: self.gate.put("att", m.cycle, m), q)

    def _oracle_step(self, cycle: int, inputs: dict[str, Any]) -> None:
        ci = mc.cycle_from_msg(inputs["truth"])
        epoch = ci.flashes[-1]
        cmd = self.guidance.step(cycle, ci.t0 + c.COMMAND_OFFSET, epoch.chase, epoch.target)
        self._publish(cmd, {"mode": cmd.mode, "hold_reason": cmd.hold_reason})

    def _paper_step(self, cycle: int, inputs: dict[str, Any]) -> None:
        meas = mc.measurement_from_msg(inputs["meas"])
        pos = mc.position_from_msg(inputs["pos"])
        att = mc.attitude_from_msg(inputs["att"]) if "att" in inputs else None
        t_cmd = meas.t - c.MEASUREMENT_OFFSET + c.COMMAND_OFFSET
        cmd, status = self.guidance.step(cycle, t_cmd, pos, att, meas)
        self._publish(cmd, status)

    def _publish(self, cmd, status: dict) -> None:
        self.pub_cmd.publish(mc.command_to_msg(cmd))
        self.pub_status.publish(mc.guidance_status_to_msg(cmd.cycle, cmd.t, status))


def main(argv: list[str] | None = None) -> int:
    return run_standalone(GuidanceNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
