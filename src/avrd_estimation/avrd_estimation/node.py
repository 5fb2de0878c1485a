"""The two filter nodes: gate cycle k on (measurement k, command k−1), ``step`` the filter, publish its estimate.

Cycle k's estimate needs the thrust of command k−1 (it fires between the epochs), so the gate waits for both;
the command always arrives first in practice (the sim only starts cycle k after it), but gating by the cycle
number keeps the result independent of delivery order. What the filter does with the two inputs (start at
the first measurement, propagate, update) is the stage's ``step`` (avrd_estimation.core.filter_base).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy.node import Node

from avrd_common import topics as tp
from avrd_common.cycle_gate import CycleGate
from avrd_common.sensor_types import RangeDirection as RangeDirectionData
from avrd_common.sensor_types import VelocityIncrement as VelocityIncrementData
from avrd_common.types import FilterInput
from avrd_common.wiring import Wiring
from avrd_msgs.msg import (
    AttitudeEstimate,
    NavMeasurement,
    PositionEstimate,
    RangeDirection,
    ThrusterCommand,
    VelocityIncrement,
)
from avrd_ros import msg_convert as mc
from avrd_ros.node_base import LOCKSTEP_QOS, advertise, node_options, section, subscribe

from .config import AttitudeFilterConfig, EstimationConfig
from .core.filter_base import FilterStage
from .stage import make_attitude_filter, make_position_filter


def rf_from_msg(m: RangeDirection) -> RangeDirectionData:
    return RangeDirectionData(int(m.cycle), mc.seconds(m.header.stamp), bool(m.valid), float(m.range),
                              mc.arr3(m.direction), float(m.range_sigma), float(m.direction_sigma), str(m.reason))


def accel_from_msg(m: VelocityIncrement) -> VelocityIncrementData:
    return VelocityIncrementData(int(m.cycle), mc.seconds(m.header.stamp), bool(m.valid),
                                 mc.seconds(m.interval_start), mc.arr3(m.delta_p), mc.arr3(m.delta_v),
                                 np.array(m.covariance, dtype=float).reshape(6, 6))


class FilterNode(Node):
    def __init__(self, name: str, scenario: dict[str, Any], stage: FilterStage, out_type, out_topic: str,
                 to_msg: Callable, context=None, inputs: set[str] | None = None) -> None:
        super().__init__(name, context=context, **node_options(scenario))
        self.stage = stage
        self._to_msg = to_msg
        self.pub = advertise(self, out_type, out_topic, LOCKSTEP_QOS)
        self.gate = CycleGate(inputs or {"meas", "cmd"}, self._process)
        self.gate.put("cmd", 0, None)  # no command precedes cycle 0
        subscribe(self, NavMeasurement, tp.MEASUREMENT, lambda m: self.gate.put("meas", m.cycle, m),
                                 LOCKSTEP_QOS)
        subscribe(self, ThrusterCommand, tp.THRUSTER_COMMAND,
                                 lambda m: self.gate.put("cmd", m.cycle + 1, m), LOCKSTEP_QOS)

    def _step(self, filter_input: FilterInput, inputs: dict[str, Any]):
        return self.stage.step(filter_input)

    def _process(self, cycle: int, inputs: dict[str, Any]) -> None:
        meas = mc.measurement_from_msg(inputs["meas"])
        cmd = inputs["cmd"]
        estimate = self._step(FilterInput(meas, mc.command_from_msg(cmd) if cmd is not None else None), inputs)
        if estimate.reason and not estimate.measurement_used and meas.valid:
            # refused input (gate, NaN, non-unit quaternion, bad covariance, stamp): say why, counted in the estimate
            self.get_logger().warn(f"cycle {cycle}: measurement not used: {estimate.reason} "
                                   f"({estimate.rejected_total} refused so far)", throttle_duration_sec=5.0)
        self.pub.publish(mc.wire(self._to_msg, estimate))  # serialised by rosbags (mc.wire): the same message


class PositionFilterNode(FilterNode):
    """position_filter_node: the position filter (INCORP, PROPES)."""

    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        stage = make_position_filter(section(scenario, "estimation", EstimationConfig))
        wiring = Wiring.of(scenario)
        super().__init__(tp.POSITION, scenario, stage, PositionEstimate, tp.POSITION_ESTIMATE, mc.position_to_msg,
                         context=context, inputs=wiring.position_filter_inputs())
        if wiring.rf:
            subscribe(self, RangeDirection, tp.RF, lambda m: self.gate.put("rf", m.cycle, m), LOCKSTEP_QOS)
        if wiring.accelerometer:
            subscribe(self, VelocityIncrement, tp.ACCELEROMETER,
                                     lambda m: self.gate.put("accel", m.cycle, m), LOCKSTEP_QOS)

    def _step(self, filter_input: FilterInput, inputs: dict[str, Any]):
        rf, accel = inputs.get("rf"), inputs.get("accel")
        if rf is None and accel is None:
            return self.stage.step(filter_input)
        return self.stage.step(filter_input, rf_from_msg(rf) if rf is not None else None,  # type: ignore[call-arg]
                               accel_from_msg(accel) if accel is not None else None)


class AttitudeFilterNode(FilterNode):
    """attitude_filter_node: the target-attitude filter (INCRPA, PRPESA); not started when it is disabled."""

    def __init__(self, scenario: dict[str, Any], context=None) -> None:
        stage = make_attitude_filter(section(scenario, "estimation.attitude", AttitudeFilterConfig))
        super().__init__(tp.ATTITUDE, scenario, stage, AttitudeEstimate, tp.ATTITUDE_ESTIMATE, mc.attitude_to_msg,
                         context=context)
