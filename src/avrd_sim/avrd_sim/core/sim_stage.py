"""The truth stage (DOCK's truth side, 400): one ``step`` closes decision cycle k and opens cycle k+1.

It wraps the :class:`~avrd_sim.core.truth.TruthModel` (flashes, thrust, propagation, DOKCHK) and the
report's "target lost from the field of view for too long to recover" (:class:`LostTargetMonitor`, fed with
each cycle's measurement validity: the truth cannot see the camera). Order within ``step``, as the lockstep
graph runs it: the measurement of cycle k may end the run (target lost) before command k is applied; else
command k acts for the rest of the cycle, then the next cycle's four flashes are taken.

The auxiliary sensors (issue 13, :mod:`.aux_sensors`), when the scenario enables them, measure at each opened
cycle's epoch: ``rf`` and ``accel`` hold that cycle's :class:`RangeDirection` and :class:`VelocityIncrement`
(None when the sensor is off), published by the sim node on their own topics and taken by the position filter.
"""
from __future__ import annotations

from avrd_common.outcomes import Outcome
from avrd_common.sensor_types import RangeDirection, VelocityIncrement
from avrd_common.types import SimInput, SimOutput

from .aux_sensors import Accelerometer, RfSensor
from .lost_target import LostTargetMonitor
from .truth import TruthModel


class SimStage:
    def __init__(self, truth: TruthModel, lost_target_after_s: float, rf: RfSensor | None = None,
                 accelerometer: Accelerometer | None = None) -> None:
        self.truth = truth
        self._lost_after = float(lost_target_after_s)
        self._rf_sensor, self._accel_sensor = rf, accelerometer
        self.reset()

    def reset(self) -> None:
        self.truth.reset()
        self.lost = LostTargetMonitor(self._lost_after)
        self._opened = False
        for sensor in (self._rf_sensor, self._accel_sensor):
            if sensor is not None:
                sensor.reset()
        self.rf: RangeDirection | None = None
        self.accel: VelocityIncrement | None = None

    @property
    def cycle(self) -> int:
        return self.truth.cycle

    def step(self, inputs: SimInput) -> SimOutput:
        """Close the open cycle with ``inputs`` (none for the first call) and open the next one."""
        truth = self.truth
        if self._opened:
            meas = inputs.measurement
            if meas is not None and self.lost.update(meas.t, meas.valid):
                truth.stop(Outcome.TARGET_LOST)
                return SimOutput(None, truth.outcome, truth.fuel_used)
            if inputs.command is None:
                raise ValueError(f"cycle {truth.cycle}: the truth stage needs guidance's command to go on")
            truth.end_cycle(inputs.command)
            if truth.outcome is not None:
                return SimOutput(None, truth.outcome, truth.fuel_used)
        self._opened = True
        ci = truth.begin_cycle()
        epoch = ci.flashes[-1].chase
        if self._rf_sensor is not None:
            self.rf = self._rf_sensor.measure(ci.cycle, epoch)
        if self._accel_sensor is not None:
            self.accel = self._accel_sensor.measure(ci.cycle, epoch, truth.epoch_increment)
        return SimOutput(ci, truth.outcome, truth.fuel_used)
