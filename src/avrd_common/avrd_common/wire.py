"""What crossing a ROS topic does to stage data, without ROS: time stamps become whole nanoseconds.

Every message stamps its sim time as ``builtin_interfaces/Time`` (sec, nanosec), so a time that crosses a
topic comes back as ``sec + nanosec·1e-9`` rounded to the nanosecond; every other field is float64 and
crosses exactly. The pure pipeline passes each stage's output through :func:`through_wire`, so it feeds
the next stage exactly what that stage's node would have received: the pure cores then reproduce the
graph bit for bit (a test checks ``through_wire(x) == from_msg(to_msg(x))`` for every type).
"""
from __future__ import annotations

import dataclasses
from typing import TypeVar

import numpy as np

from .types import (
    AttitudeEstimate,
    ChaseTruth,
    CycleInput,
    FlashTruth,
    ImuSample,
    NavMeasurement,
    PositionEstimate,
    TargetTruth,
    ThrusterCommand,
)

T = TypeVar("T")


def stamp_ns(t: float) -> tuple[int, int]:
    """Sim time (s) → (sec, nanosec), rounded to the nanosecond (builtin_interfaces/Time)."""
    ns = int(round(t * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def stamp_seconds(sec: int, nanosec: int) -> float:
    """(sec, nanosec) → s, computed as the message conversion does."""
    return sec + nanosec * 1e-9


def wire_time(t: float) -> float:
    """A time as it arrives after crossing a topic."""
    return stamp_seconds(*stamp_ns(t))


def _imu(s: ImuSample) -> ImuSample:
    return ImuSample(wire_time(s.t), np.array(s.attitude, dtype=float), np.array(s.rate_body, dtype=float))


def _chase(c: ChaseTruth) -> ChaseTruth:
    return ChaseTruth(wire_time(c.t), np.array(c.position, dtype=float), np.array(c.velocity, dtype=float),
                      np.array(c.attitude, dtype=float), np.array(c.rate_body, dtype=float), float(c.mass))


def _target(t: TargetTruth) -> TargetTruth:
    return TargetTruth(wire_time(t.t), np.array(t.attitude, dtype=float), np.array(t.angular_momentum, dtype=float),
                       np.array(t.rate_body, dtype=float))


def through_wire(x: T) -> T:
    """A copy of ``x`` as its message would deliver it (times in whole ns; fields a message does not carry
    — a measurement's centroids, which travel on their own topic — dropped)."""
    if isinstance(x, CycleInput):
        flashes = [FlashTruth(f.index, f.lamp, _chase(f.chase), _target(f.target)) for f in x.flashes]
        return CycleInput(x.cycle, wire_time(x.t0), flashes, _imu(x.imu), x.lens)  # type: ignore[return-value]
    if isinstance(x, NavMeasurement):
        imu = x.imu or ImuSample(x.t, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))
        return NavMeasurement(x.cycle, wire_time(x.t), bool(x.valid), x.reason,  # type: ignore[return-value]
                              np.array(x.chase_position, dtype=float).reshape(3),
                              np.array(x.position_cov, dtype=float).reshape(3, 3),
                              np.array(x.target_attitude, dtype=float).reshape(4),
                              np.array(x.attitude_cov, dtype=float).reshape(4, 4), [], _imu(imu), x.lens,
                              int(x.aid))
    if isinstance(x, (PositionEstimate, AttitudeEstimate)):
        return dataclasses.replace(x, t=wire_time(x.t), state=np.array(x.state, dtype=float),  # type: ignore
                                   cov=np.array(x.cov, dtype=float), nis=float(x.nis),
                                   rejected_total=int(x.rejected_total),
                                   recoveries_total=int(x.recoveries_total))
    if isinstance(x, ThrusterCommand):
        return dataclasses.replace(x, t=wire_time(x.t),  # type: ignore[return-value]
                                   durations=np.array(x.durations, dtype=float).reshape(-1))
    raise TypeError(f"through_wire: no message for {type(x).__name__}")
