"""guidance_node: answers every lockstep cycle with a ThrusterCommand (and a GuidanceStatus).

Inputs per cycle k, gated by cycle number (avrd_common.wiring): the paper guidance takes measurement k and
position estimate k, and attitude estimate k when the attitude filter runs; the oracle takes the truth of
cycle k only. The stage computes the command time itself (the thruster command change).
"""
from __future__ import annotations

from typing import Any

from rclpy.node import Node

from avrd_common import topics as tp
from avrd_common.aids import aids_of
from avrd_common.cycle_gate import CycleGate
from avrd_common.types import GuidanceInput
from avrd_common.wiring import Wiring
from avrd_msgs.msg import (
    AttitudeEstimate,
    CycleTruth,
    GuidanceStatus,
    NavMeasurement,
    PositionEstimate,
    ThrusterCommand,
)
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, advertise, node_options, run_standalone, section, subscribe

from .config import GuidanceConfig
from .stage import make_guidance

_INPUTS = {  # gate name: (message type, topic)
    "truth": (CycleTruth, tp.CYCLE_TRUTH),
    "meas": (NavMeasurement, tp.MEASUREMENT),
    "pos": (PositionEstimate, tp.POSITION_ESTIMATE),
    "att": (AttitudeEstimate, tp.ATTITUDE_ESTIMATE),
}


class GuidanceNode(Node):
    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        super().__init__(tp.GUIDANCE, context=context, **node_options(scenario))
        self.guidance = make_guidance(section(scenario, "guidance", GuidanceConfig), scenario["guidance_mode"],
                                      scenario["profile"], aids_of(scenario["target"]))
        q = LOCKSTEP_QOS
        self.pub_cmd = advertise(self, ThrusterCommand, tp.THRUSTER_COMMAND, q)
        self.pub_status = advertise(self, GuidanceStatus, tp.GUIDANCE_STATUS, q)
        inputs = Wiring.of(scenario).guidance_inputs()
        self.gate = CycleGate(inputs, self._step)
        for name in inputs:
            msg_type, topic = _INPUTS[name]
            subscribe(self, msg_type, topic, lambda m, name=name: self.gate.put(name, m.cycle, m), q)

    def _step(self, cycle: int, inputs: dict[str, Any]) -> None:
        def get(name: str, convert):
            return convert(inputs[name]) if name in inputs else None

        out = self.guidance.step(GuidanceInput(
            measurement=get("meas", mc.measurement_from_msg), position=get("pos", mc.position_from_msg),
            attitude=get("att", mc.attitude_from_msg), truth=get("truth", mc.cycle_from_msg)))
        # published serialised (mc.wire: rosbags' serde): the same messages, without rclpy's field-by-field conversion
        self.pub_cmd.publish(mc.wire(mc.command_to_msg, out.command))
        self.pub_status.publish(mc.wire(mc.guidance_status_to_msg, out.status))


def main(argv: list[str] | None = None) -> int:
    return run_standalone(GuidanceNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
