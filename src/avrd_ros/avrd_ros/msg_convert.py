"""Conversions between the pure stage data (avrd_common.types) and avrd_msgs messages.

This is the ROS shell's only knowledge of message layouts: nodes call ``to_msg``/``from_msg`` helpers and
hand the plain dataclasses to their pure cores. Imports avrd_msgs, so only ROS code imports this module.
What a round trip does to the data (times in whole nanoseconds) is :func:`avrd_common.wire.through_wire`.

Messages are built with :func:`_new`: the generated constructors first build a default value of every nested field
(a ``CycleTruth`` builds ~35 throw-away Headers, Vectors and Quaternions, and imports inside ``__init__``) before
the given value replaces it; ``_new`` sets every field once through the same property setters, so the message is
the same (equal, and serialised to the same bytes: tested) at a fraction of the cost.

The nodes publish what they send through :func:`wire` (``publisher.publish(wire(to_msg, ...))``): the same
``to_msg`` function builds rosbags' message dataclasses instead (:func:`avrd_ros.cdr.message_class`) and rosbags
serialises them (:func:`avrd_ros.cdr.encode`), so the layout still lives here only, and rclpy's field-by-field
conversion of the Python message is skipped.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import struct
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Transform, TransformStamped, Vector3
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from avrd_common import types as ty
from avrd_common.wire import stamp_ns, stamp_seconds
from avrd_msgs import msg as am

from . import cdr

PRIMARY_FRAME = "primary"
_CHECK_FIELDS = os.getenv("ROS_PYTHON_CHECK_FIELDS", default="") == "1"  # what the generated constructors read
_FIELDS: dict[type, tuple[tuple[str, ...], frozenset[str]]] = {}  # names, their set


_LIGHT = threading.local()  # .on, set by wire() in its thread: _new builds rosbags' message dataclasses


_LIGHT_CLASSES: dict[type, tuple[type, tuple[tuple[str, np.dtype], ...]]] = {}


def _new(cls, **fields):
    """``cls(**fields)`` when ``fields`` names every field of the message, without the generated constructor's
    default values for the fields it is given (see the module docstring); any other call is the constructor's.
    Inside :func:`wire`, rosbags' dataclass of ``cls``'s type (:func:`avrd_ros.cdr.message_class`) with those
    fields, the numeric arrays as numpy arrays of their type; there every field must be given (rosbags' classes
    have no defaults). The light path comes first and is one dict lookup: a cycle builds ~150 messages."""
    if getattr(_LIGHT, "on", False):
        light = _LIGHT_CLASSES.get(cls) or _light(cls)
        for k, dtype in light[1]:
            fields[k] = np.array(fields[k], dtype=dtype)  # a copy: an in-process subscriber gets this very message
        return light[0](**fields)
    known = _FIELDS.get(cls)
    if known is None:
        names = tuple(cls.get_fields_and_field_types())
        known = _FIELDS[cls] = (names, frozenset(names))
    names, every = known
    if fields.keys() != every:
        return cls(**fields)
    msg = cls.__new__(cls)
    msg._check_fields = _CHECK_FIELDS
    for k in names:
        setattr(msg, k, fields[k])  # the property setter: its checks (if enabled) and conversions
    return msg


new_message = _new
"""For the shell's other message builders (avrd_sim.viz): a message with every field given, built as the generated
class or, inside :func:`wire`, as rosbags' dataclass."""


WIRE_SPENT = [0.0, 0]
"""Wall time (s) spent in :func:`wire`, building and serialising, and the messages it made, since the process
started: ``./avrd bench`` reads what a run adds (``RunResult.messaging_per_cycle_ms``)."""


def wire(to_msg: Callable[..., Any], *args: Any) -> bytes:
    """``to_msg(*args)`` serialised, for ``publisher.publish(bytes)``: the same message on the wire (the same field
    values, read back identically by rclpy: tested), built as rosbags' message dataclasses and serialised by
    rosbags (:mod:`avrd_ros.cdr`) instead of as generated messages that rclpy then converts field by field."""
    started = time.perf_counter()
    prev, _LIGHT.on = getattr(_LIGHT, "on", False), True
    try:
        msg = to_msg(*args)
    finally:
        _LIGHT.on = prev
    return _counted(cdr.encode(msg), started)


def wire_part(msg: Any) -> bytes:
    """A message that :func:`wire` built as a part of another (the 4th flash's ChaseState in a CycleTruth: the
    sim's truth topics send that very state) serialised like ``wire``'s, without building it again (~15 µs a
    cycle for the chase and target states). Shared with the message it is part of, so read only, like any."""
    return _counted(cdr.encode(msg), time.perf_counter())


def _counted(data: bytes, started: float) -> bytes:
    """``data``, one more message made for the wire since ``started`` (:data:`WIRE_SPENT`)."""
    WIRE_SPENT[0] += time.perf_counter() - started
    WIRE_SPENT[1] += 1
    return data


_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time in little-endian CDR (what cdr.encode writes)


def wire_restamped(cache: dict[Any, bytes], key: Any, t: float, to_msg: Callable[..., Any], *args: Any) -> bytes:
    """``wire(to_msg, *args)`` for a message that, for one ``key``, differs from the previous ones only in its header's
    stamp (``t``, the message's first field a std_msgs/Header): the first one is built and serialised (kept in
    ``cache``), the next ones are its bytes with the stamp's 8 bytes replaced (the stamp sits at the same offset in
    every message that starts with a header; the bytes are those ``wire`` gives: tested), carrying a shallow copy of
    its message with their own header. For a marker re-sent every cycle (the aid in use: ~0.08 ms a cycle to build
    and serialise) or a fixed transform (the camera's)."""
    base = cache.get(key)
    if base is None:
        base = cache[key] = wire(to_msg, *args)
        return base
    started = time.perf_counter()
    message = copy.copy(base.message)  # type: ignore[attr-defined]
    prev, _LIGHT.on = getattr(_LIGHT, "on", False), True
    try:
        message.header = header(t, message.header.frame_id)
    finally:
        _LIGHT.on = prev
    data = cdr.Encoded(base[:4] + _STAMP.pack(message.header.stamp.sec, message.header.stamp.nanosec) + base[12:])
    data.message = message
    return _counted(data, started)


def stamp(t: float) -> Time:
    """Sim time (s) → builtin_interfaces/Time, rounded to the nanosecond (avrd_common.wire.stamp_ns)."""
    sec, nanosec = stamp_ns(t)
    return _new(Time, sec=sec, nanosec=nanosec)


def seconds(s: Time) -> float:
    return stamp_seconds(s.sec, s.nanosec)


_LIGHT_HEADERS: dict[tuple[float, str], Any] = {}  # inside wire(): the headers built lately, by (t, frame)
_LIGHT_HEADERS_KEPT = 64


def header(t: float, frame: str = PRIMARY_FRAME) -> Header:
    """std_msgs/Header at sim time ``t`` in ``frame``. Inside :func:`wire` one object per (t, frame) is shared by the
    messages that need it (a cycle's messages carry ~23 headers of ~11 distinct stamps; a message is read only once
    built, like a decoded one): ~3 µs each saved."""
    if getattr(_LIGHT, "on", False):
        key = (t, frame)
        made = _LIGHT_HEADERS.get(key)
        if made is None:
            if len(_LIGHT_HEADERS) >= _LIGHT_HEADERS_KEPT:
                _LIGHT_HEADERS.clear()
            made = _LIGHT_HEADERS[key] = _new(Header, stamp=stamp(t), frame_id=frame)
        return made
    return _new(Header, stamp=stamp(t), frame_id=frame)


_F64 = np.dtype(np.float64)


def _light(cls: type) -> tuple[type, tuple[tuple[str, np.dtype], ...]]:
    """rosbags' dataclass of ``cls``'s type (what :func:`_new` builds inside :func:`wire`) and its numeric arrays."""
    light = _LIGHT_CLASSES.get(cls)
    if light is None:
        light = _LIGHT_CLASSES[cls] = (cdr.message_class(cls), cdr.array_fields(cls))
    return light


_SHAPE3, _SHAPE4 = (3,), (4,)
_ZERO3 = np.zeros(3)  # read only
_ZERO3.flags.writeable = False


def vec3(v) -> Vector3:
    # the common case, a float64 array of shape (3,) inside wire(), converted at once (tolist: the same floats,
    # ~1 µs less than one by one): ~37 a cycle
    if getattr(_LIGHT, "on", False) and type(v) is np.ndarray and v.shape == _SHAPE3 and v.dtype == _F64:
        return (_LIGHT_CLASSES.get(Vector3) or _light(Vector3))[0](*v.tolist())  # x, y, z: declaration order
    return _new(Vector3, x=float(v[0]), y=float(v[1]), z=float(v[2]))


def arr3(v: Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def quat(q) -> Quaternion:
    if getattr(_LIGHT, "on", False) and type(q) is np.ndarray and q.shape == _SHAPE4 and q.dtype == _F64:
        return (_LIGHT_CLASSES.get(Quaternion) or _light(Quaternion))[0](*q.tolist())  # x, y, z, w
    return _new(Quaternion, x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def arr4(q: Quaternion) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w])


def clock_to_msg(t: float) -> Clock:
    """Sim time (s) → rosgraph_msgs/Clock (what the sim publishes on /clock)."""
    return _new(Clock, clock=stamp(t))


def transform_to_msg(t: float, parent: str, child: str, position, attitude) -> TransformStamped:
    """geometry_msgs/TransformStamped of ``child`` in ``parent`` at sim time ``t``: ``position`` (m), ``attitude``
    (quaternion x, y, z, w; child → parent)."""
    return transform_of(t, parent, child, vec3(position), quat(attitude))


def transform_of(t: float, parent: str, child: str, translation: Vector3, rotation: Quaternion) -> TransformStamped:
    """:func:`transform_to_msg` from a Vector3 and a Quaternion already built (a ChaseState's position and
    attitude: the sim's transforms carry the states it has just sent)."""
    return _new(TransformStamped, header=header(t, parent), child_frame_id=child,
                transform=_new(Transform, translation=translation, rotation=rotation))


def _flat(a: np.ndarray, n: int) -> list[float] | np.ndarray:
    """The ``n`` values of ``a`` flattened: a list for a generated message, the float64 array itself inside
    :func:`wire` (which copies it into the message: a list would only be turned back into an array)."""
    out = np.asarray(a, dtype=float).reshape(-1)
    if out.size != n:
        raise ValueError(f"expected {n} values, got {out.size}")
    return out if getattr(_LIGHT, "on", False) else out.tolist()


# --- truth -------------------------------------------------------------------------------------
def chase_to_msg(c: ty.ChaseTruth, cycle: int, fuel_used: float, angular_momentum=None) -> am.ChaseState:
    return _new(am.ChaseState,
        header=header(c.t),
        cycle=cycle,
        position=vec3(c.position),
        velocity=vec3(c.velocity),
        angular_momentum=vec3(angular_momentum if angular_momentum is not None else _ZERO3),
        attitude=quat(c.attitude),
        angular_rate=vec3(c.rate_body),
        mass=float(c.mass),
        fuel_used=float(fuel_used),
    )


def chase_from_msg(m: am.ChaseState) -> ty.ChaseTruth:
    return ty.ChaseTruth(
        seconds(m.header.stamp), arr3(m.position), arr3(m.velocity), arr4(m.attitude), arr3(m.angular_rate), m.mass
    )


def target_to_msg(tg: ty.TargetTruth, cycle: int) -> am.TargetState:
    return _new(am.TargetState,
        header=header(tg.t),
        cycle=cycle,
        attitude=quat(tg.attitude),
        angular_momentum=vec3(tg.angular_momentum),
        angular_rate=vec3(tg.rate_body),
    )


def target_from_msg(m: am.TargetState) -> ty.TargetTruth:
    return ty.TargetTruth(seconds(m.header.stamp), arr4(m.attitude), arr3(m.angular_momentum), arr3(m.angular_rate))


def imu_to_msg(s: ty.ImuSample) -> am.ImuSample:
    return _new(am.ImuSample, stamp=stamp(s.t), attitude=quat(s.attitude), angular_rate=vec3(s.rate_body))


def imu_from_msg(m: am.ImuSample) -> ty.ImuSample:
    return ty.ImuSample(seconds(m.stamp), arr4(m.attitude), arr3(m.angular_rate))


def cycle_to_msg(ci: ty.CycleInput, fuel_used: float = 0.0) -> am.CycleTruth:
    flashes = [
        _new(am.FlashTruth,
            index=f.index,
            lamp=f.lamp,
            chase=chase_to_msg(f.chase, ci.cycle, fuel_used),
            target=target_to_msg(f.target, ci.cycle),
        )
        for f in ci.flashes
    ]
    return _new(am.CycleTruth, header=header(ci.t0), cycle=ci.cycle, flashes=flashes, imu=imu_to_msg(ci.imu),
                lens=ci.lens)


def cycle_from_msg(m: am.CycleTruth) -> ty.CycleInput:
    flashes = [ty.FlashTruth(f.index, f.lamp, chase_from_msg(f.chase), target_from_msg(f.target)) for f in m.flashes]
    return ty.CycleInput(m.cycle, seconds(m.header.stamp), flashes, imu_from_msg(m.imu), m.lens)  # type: ignore[arg-type]


# --- vision ------------------------------------------------------------------------------------
def centroids_to_msg(meas: ty.NavMeasurement, flash_times: list[float]) -> am.LampCentroids:
    flashes = []
    for i, c in enumerate(meas.centroids[:4]):
        flashes.append(
            _new(am.LampCentroid,
                stamp=stamp(flash_times[i] if i < len(flash_times) else meas.t),
                lamp=c.lamp,
                valid=bool(c.valid),
                u=float(c.u),
                v=float(c.v),
                col=float(c.col),
                row=float(c.row),
                intensity=float(c.intensity),
                reason=c.reason,
            )
        )
    while len(flashes) < 4:
        flashes.append(
            _new(am.LampCentroid, stamp=_new(Time, sec=0, nanosec=0), lamp=0, valid=False, u=math.nan, v=math.nan,
                 col=math.nan, row=math.nan, intensity=0.0, reason="not imaged")  # the defaults, all given
        )
    return _new(am.LampCentroids, header=header(meas.t, "camera"), cycle=meas.cycle, lens=meas.lens, flashes=flashes)


def measurement_to_msg(meas: ty.NavMeasurement) -> am.NavMeasurement:
    imu = meas.imu or ty.ImuSample(meas.t, np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))
    return _new(am.NavMeasurement,
        header=header(meas.t),
        cycle=meas.cycle,
        valid=bool(meas.valid),
        reason=meas.reason,
        chase_position=vec3(meas.chase_position),
        position_covariance=_flat(meas.position_cov, 9),
        target_attitude=quat(meas.target_attitude),
        attitude_covariance=_flat(meas.attitude_cov, 16),
        imu=imu_to_msg(imu),
        lens=meas.lens,
        aid=int(meas.aid),
    )


def _once_per_message(from_msg: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """``from_msg`` converting each message object once: the value is kept on the message (rosbags' dataclasses,
    what the nodes receive, take attributes; a generated message does not, and is converted each time).

    In one process several nodes receive the very same object (a decoded message is shared: :func:`avrd_ros.cdr.
    decoder`): the measurement reaches the sim, both filters and guidance, the estimates and the command two or
    three nodes each, ~0.03 ms a cycle of conversions. They then share the value, as the pure pipeline's stages
    share each stage's output (``avrd_bringup.pipeline``): the stages read their inputs and never change them."""
    key = f"_avrd_{from_msg.__name__}"

    @functools.wraps(from_msg)
    def convert(m: Any) -> Any:
        value = getattr(m, key, None)
        if value is None:
            value = from_msg(m)
            try:
                setattr(m, key, value)
            except AttributeError:  # a generated message (slots)
                pass
        return value

    return convert


@_once_per_message
def measurement_from_msg(m: am.NavMeasurement) -> ty.NavMeasurement:
    return ty.NavMeasurement(
        cycle=m.cycle,
        t=seconds(m.header.stamp),
        valid=m.valid,
        reason=m.reason,
        chase_position=arr3(m.chase_position),
        position_cov=np.array(m.position_covariance).reshape(3, 3),
        target_attitude=arr4(m.target_attitude),
        attitude_cov=np.array(m.attitude_covariance).reshape(4, 4),
        imu=imu_from_msg(m.imu),
        lens=m.lens,  # type: ignore[arg-type]
        aid=int(m.aid),
    )


# --- estimates ---------------------------------------------------------------------------------
# PositionEstimate (6 states) and AttitudeEstimate (7) share one layout: state, covariance, update bookkeeping.
def _estimate_to_msg(cls, e, n: int):
    return _new(
        cls,
        header=header(e.t),
        cycle=e.cycle,
        state=_flat(e.state, n),
        covariance=_flat(e.cov, n * n),
        measurement_used=bool(e.measurement_used),
        rejected_total=int(e.rejected_total),
        nis=float(e.nis),
        valid=bool(e.valid),
        reason=e.reason,
        recovered=bool(e.recovered),
        recoveries_total=int(e.recoveries_total),
    )


def _estimate_from_msg(cls, m, n: int):
    return cls(
        m.cycle,
        seconds(m.header.stamp),
        np.array(m.state),
        np.array(m.covariance).reshape(n, n),
        m.measurement_used,
        m.rejected_total,
        m.nis,
        m.valid,
        m.reason,
        m.recovered,
        m.recoveries_total,
    )


def position_to_msg(e: ty.PositionEstimate) -> am.PositionEstimate:
    return _estimate_to_msg(am.PositionEstimate, e, 6)


@_once_per_message
def position_from_msg(m: am.PositionEstimate) -> ty.PositionEstimate:
    return _estimate_from_msg(ty.PositionEstimate, m, 6)


def attitude_to_msg(e: ty.AttitudeEstimate) -> am.AttitudeEstimate:
    return _estimate_to_msg(am.AttitudeEstimate, e, 7)


@_once_per_message
def attitude_from_msg(m: am.AttitudeEstimate) -> ty.AttitudeEstimate:
    return _estimate_from_msg(ty.AttitudeEstimate, m, 7)


# --- guidance ----------------------------------------------------------------------------------
def command_to_msg(c: ty.ThrusterCommand) -> am.ThrusterCommand:
    d = np.asarray(c.durations, dtype=float).reshape(14)
    return _new(am.ThrusterCommand,
        header=header(c.t, "chase"),
        cycle=c.cycle,
        on=d > 0.0 if getattr(_LIGHT, "on", False) else [bool(x > 0.0) for x in d],  # as _flat: arrays in wire()
        durations=_flat(d, 14),
        lens=c.lens,
        mode=c.mode,
        hold_reason=c.hold_reason,
    )


@_once_per_message
def command_from_msg(m: am.ThrusterCommand) -> ty.ThrusterCommand:
    return ty.ThrusterCommand(
        m.cycle,
        seconds(m.header.stamp),
        np.array(m.durations),
        m.lens,  # type: ignore[arg-type]
        m.mode,
        m.hold_reason,
    )


def guidance_status_to_msg(status: ty.GuidanceStatus) -> am.GuidanceStatus:
    """The message's named fields, and every other field of the status as JSON in ``detail``."""
    extra = {name: (v.tolist() if type(v) is np.ndarray else v)  # as _json_default would: the same JSON, sooner
             for name in _status_detail_fields(type(status)) for v in (getattr(status, name),)}
    roll, pitch, yaw = (float(x) for x in np.asarray(status.rpy_errors, dtype=float).reshape(3))
    # through _new like the others: the byte differences once seen against the generated constructor were in the
    # alignment padding, which rclpy's serialisation leaves uninitialised (the test now compares every field)
    return _new(am.GuidanceStatus,
        header=header(status.t),
        cycle=status.cycle,
        mode=status.mode,
        goal=vec3(status.goal),
        range_estimate=float(status.range_m),
        attitude_error=[yaw, pitch, roll],
        safety_margin=float(status.sigma_margin_m),
        misalignment_allowance=float(status.misalign_allowance_m),
        anticipation_time=float(status.anticipation_s),
        hold_reason=status.hold_reason,
        detail=_detail_json(extra),
    )


@functools.cache
def _status_detail_fields(cls: type) -> tuple[str, ...]:
    """The fields of GuidanceStatus (``cls``) that go into ``detail`` (every one the message has no field of), in
    order."""
    import dataclasses

    named = {"cycle", "t", "mode", "goal", "range_m", "rpy_errors", "sigma_margin_m", "misalign_allowance_m",
             "anticipation_s", "hold_reason"}
    return tuple(f.name for f in dataclasses.fields(cls) if f.name not in named)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


_detail_json = json.JSONEncoder(default=_json_default).encode
"""``json.dumps(o, default=_json_default)``: the same text (dumps builds this very encoder on every call that
passes ``default``), without building it again each cycle (~5 µs)."""


# --- run status ---------------------------------------------------------------------------------------
def run_status_to_msg(t: float, cycle: int, state: str, outcome: str, fuel_used: float, end: ty.EndState | None,
                      range_m: float, detail: str = "") -> am.RunStatus:
    """RunStatus: the run's state, the docking metrics once it ended, the fixture-tip range now (``range_m``: the
    truth's ``tip_distance()``)."""
    return _new(am.RunStatus,
        header=header(t), cycle=cycle, state=state, outcome=outcome, sim_time=float(t), fuel_used=float(fuel_used),
        misalignment_deg=float(end.misalignment_deg) if end else math.nan,
        closing_speed=float(end.closing_speed_mps) if end else math.nan,
        lateral_miss=float(end.lateral_miss_m) if end else math.nan,
        range=float(range_m), detail=detail,
    )


def run_status_fields(msg) -> dict:
    """The RunResult fields a final RunStatus carries (any object with RunStatus's attributes: a message or a
    decoded bag record)."""
    from avrd_common.outcomes import Outcome

    def num(x: float) -> float | None:
        x = float(x)
        return x if math.isfinite(x) else None

    return {"state": str(msg.state), "outcome": Outcome.parse(msg.outcome) or Outcome.ABORTED,
            "sim_time_s": num(msg.sim_time), "fuel_used_kg": num(msg.fuel_used),
            "misalignment_deg": num(msg.misalignment_deg), "closing_speed_mps": num(msg.closing_speed),
            "lateral_miss_m": num(msg.lateral_miss), "final_range_m": num(msg.range), "cycles": int(msg.cycle),
            "detail": str(msg.detail)}
