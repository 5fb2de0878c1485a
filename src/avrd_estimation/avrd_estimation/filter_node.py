"""The shell both filter nodes share: gate cycle k on (measurement k, command k−1), propagate, update, publish.

Cycle k's estimate needs the thrust of command k−1 (it fires between the epochs), so the gate waits for both;
the command always arrives first in practice (the sim only starts cycle k after it), but gating by the cycle
number keeps the result independent of delivery order.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from avrd_common import msg_convert as mc
from avrd_common import topics as tp
from avrd_common.cycle_gate import CycleGate
from avrd_common.ros_node import LOCKSTEP_QOS, node_options
from avrd_msgs.msg import NavMeasurement, ThrusterCommand


class FilterNode(Node):
    def __init__(self, name: str, scenario: dict[str, Any], make_stage: Callable[[dict, float], Any],
                 out_type, out_topic: str, to_msg: Callable, context=None) -> None:
        super().__init__(name, context=context, **node_options(scenario))
        self.scenario = scenario
        self._make_stage = make_stage
        self._to_msg = to_msg
        self.stage = None
        self.pub = self.create_publisher(out_type, out_topic, LOCKSTEP_QOS)
        self.gate = CycleGate({"meas", "cmd"}, self._process)
        self.gate.put("cmd", 0, None)  # no command precedes cycle 0
        self.create_subscription(NavMeasurement, tp.MEASUREMENT, lambda m: self.gate.put("meas", m.cycle, m),
                                 LOCKSTEP_QOS)
        self.create_subscription(ThrusterCommand, tp.THRUSTER_COMMAND,
                                 lambda m: self.gate.put("cmd", m.cycle + 1, m), LOCKSTEP_QOS)

    def _process(self, cycle: int, inputs: dict[str, Any]) -> None:
        meas = mc.measurement_from_msg(inputs["meas"])
        if self.stage is None:
            self.stage = self._make_stage(self.scenario, meas.t)
        elif inputs["cmd"] is not None:
            self.stage.on_command(mc.command_from_msg(inputs["cmd"]), meas.t)
        estimate = self.stage.on_measurement(meas)
        if estimate.reason and not estimate.measurement_used and meas.valid:
            # refused input (gate, NaN, non-unit quaternion, bad covariance, stamp): say why, counted in the estimate
            self.get_logger().warn(f"cycle {cycle}: measurement not used: {estimate.reason} "
                                   f"({estimate.rejected_total} refused so far)", throttle_duration_sec=5.0)
        self.pub.publish(self._to_msg(estimate))
