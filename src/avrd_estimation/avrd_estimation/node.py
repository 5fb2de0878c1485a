"""The two filter nodes: gate cycle k on (measurement k, command k−1), ``step`` the filter, publish its estimate.

Cycle k's estimate needs the thrust of command k−1 (it fires between the epochs), so the gate waits for both;
the command always arrives first in practice (the sim only starts cycle k after it), but gating by the cycle
number keeps the result independent of delivery order. What the filter does with the two inputs (start at
the first measurement, propagate, update) is the stage's ``step`` (avrd_estimation.core.filter_base).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from avrd_common import topics as tp
from avrd_common.cycle_gate import CycleGate
from avrd_common.types import FilterInput
from avrd_msgs.msg import AttitudeEstimate, NavMeasurement, PositionEstimate, ThrusterCommand
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, node_options, section

from .config import AttitudeFilterConfig, EstimationConfig
from .core.filter_base import FilterStage
from .stage import make_attitude_filter, make_position_filter


class FilterNode(Node):
    def __init__(self, name: str, scenario: dict[str, Any], stage: FilterStage, out_type, out_topic: str,
                 to_msg: Callable, context=None) -> None:
        super().__init__(name, context=context, **node_options(scenario))
        self.stage = stage
        self._to_msg = to_msg
        self.pub = self.create_publisher(out_type, out_topic, LOCKSTEP_QOS)
        self.gate = CycleGate({"meas", "cmd"}, self._process)
        self.gate.put("cmd", 0, None)  # no command precedes cycle 0
        self.create_subscription(NavMeasurement, tp.MEASUREMENT, lambda m: self.gate.put("meas", m.cycle, m),
                                 LOCKSTEP_QOS)
        self.create_subscription(ThrusterCommand, tp.THRUSTER_COMMAND,
                                 lambda m: self.gate.put("cmd", m.cycle + 1, m), LOCKSTEP_QOS)

    def _process(self, cycle: int, inputs: dict[str, Any]) -> None:
        meas = mc.measurement_from_msg(inputs["meas"])
        cmd = inputs["cmd"]
        estimate = self.stage.step(FilterInput(meas, mc.command_from_msg(cmd) if cmd is not None else None))
        if estimate.reason and not estimate.measurement_used and meas.valid:
            # refused input (gate, NaN, non-unit quaternion, bad covariance, stamp): say why, counted in the estimate
            self.get_logger().warn(f"cycle {cycle}: measurement not used: {estimate.reason} "
                                   f"({estimate.rejected_total} refused so far)", throttle_duration_sec=5.0)
        self.pub.publish(self._to_msg(estimate))


class PositionFilterNode(FilterNode):
    """position_filter_node: the position filter (INCORP, PROPES)."""

    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        stage = make_position_filter(section(scenario, "estimation", EstimationConfig))
        super().__init__(tp.POSITION, scenario, stage, PositionEstimate, tp.POSITION_ESTIMATE, mc.position_to_msg,
                         context=context)


class AttitudeFilterNode(FilterNode):
    """attitude_filter_node: the target-attitude filter (INCRPA, PRPESA); not started when it is disabled."""

    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        stage = make_attitude_filter(section(scenario, "estimation.attitude", AttitudeFilterConfig))
        super().__init__(tp.ATTITUDE, scenario, stage, AttitudeEstimate, tp.ATTITUDE_ESTIMATE, mc.attitude_to_msg,
                         context=context)
