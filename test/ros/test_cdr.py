"""avrd_ros.cdr (rosbags' serde): the nodes' decoding and encoding of serialised messages reads and writes exactly what
rclpy does (every field, every float bit), for every message type of the graph, with random contents."""
from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest

pytestmark = pytest.mark.ros


def _cls(name: str):
    pkg, _, cls = name.replace("/msg/", "/").partition("/")
    return getattr(__import__(f"{pkg}.msg", fromlist=[cls]), cls)


def _prim(t: str, rnd: random.Random):
    if t == "boolean":
        return rnd.random() < 0.5
    if t == "double":
        return rnd.choice([rnd.uniform(-1e6, 1e6), math.nan, -0.0, 1e-300, math.inf, 5e-324])
    if t == "float":
        return float(np.float32(rnd.uniform(-10, 10)))
    if t.startswith("uint"):
        return rnd.randrange(0, 2 ** int(t[4:]))
    if t.startswith("int"):
        bits = int(t[3:])
        return rnd.randrange(-(2 ** (bits - 1)), 2 ** (bits - 1))
    raise KeyError(t)


def _value(t: str, current, rnd: random.Random):
    if t.startswith("string"):
        return "".join(rnd.choice("abcé xyz/") for _ in range(rnd.randrange(0, 9)))
    m = re.match(r"^sequence<([^,>]+)", t) or re.match(r"^(.+)\[(\d+)\]$", t)
    if m:
        elem = m.group(1)
        n = int(m.group(2)) if t.endswith("]") else rnd.randrange(0, 4)
        if "/" in elem:
            return [_fill(_cls(elem)(), rnd) for _ in range(n)]
        return [_prim(elem, rnd) for _ in range(n)]
    if "/" in t:
        return _fill(type(current)(), rnd)
    return _prim(t, rnd)


def _fill(msg, rnd: random.Random):
    for name, t in msg.get_fields_and_field_types().items():
        setattr(msg, name, _value(t, getattr(msg, name), rnd))
    return msg


_NUMERIC = {"boolean": np.bool_, "octet": np.uint8, "uint8": np.uint8, "int8": np.int8, "uint16": np.uint16,
            "int16": np.int16, "uint32": np.uint32, "int32": np.int32, "uint64": np.uint64, "int64": np.int64,
            "float": np.float32, "double": np.float64}


def _same(got, ref, path: str, strict: bool = True, ftype: str = "") -> None:
    """``got`` has ``ref``'s fields, bit for bit; ``strict``: as rosbags gives them (what the nodes' decoder gives:
    plain Python scalars, numeric arrays as numpy arrays of the field's type)."""
    if hasattr(ref, "get_fields_and_field_types"):
        for name, t in ref.get_fields_and_field_types().items():
            _same(getattr(got, name), getattr(ref, name), f"{path}.{name}", strict, t)
    elif isinstance(ref, (list, tuple, np.ndarray, bytes)) or type(ref).__name__ == "array":
        assert len(got) == len(ref), path
        elem = re.sub(r"^sequence<([^,>]+).*$|^(.+)\[\d+\]$", lambda m: m.group(1) or m.group(2), ftype)
        if strict and elem in _NUMERIC:
            assert isinstance(got, np.ndarray) and got.dtype == _NUMERIC[elem], (path, type(got))
        for i, (a, b) in enumerate(zip(got, ref, strict=True)):
            _same(a, b, f"{path}[{i}]", strict and elem not in _NUMERIC, elem)
    elif isinstance(ref, (float, np.floating)):
        assert not strict or type(got) is float, (path, type(got))
        assert np.float64(got).tobytes() == np.float64(ref).tobytes(), (path, got, ref)
    elif isinstance(ref, (bool, np.bool_)):
        assert (not strict or type(got) is bool) and bool(got) == bool(ref), (path, got, ref)
    elif isinstance(ref, (int, np.integer)):
        assert (not strict or type(got) is int) and int(got) == int(ref), (path, got, ref)
    else:
        assert type(got) is type(ref) and got == ref, (path, got, ref)


def _types() -> list[str]:
    from avrd_common import topics as tp

    return sorted({t.type for t in tp.GRAPH})


@pytest.mark.parametrize("name", _types())
def test_decoding_and_encoding_match_rclpy(name):
    """What rclpy writes, rosbags reads (every field, every float bit); what rosbags writes, rclpy reads: the
    nodes' inputs decoded, and their outputs readable by any rclpy subscriber (examples/minimal_guidance.py)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from avrd_ros import cdr

    cls = _cls(name)
    rnd = random.Random(name)
    decode = cdr.decoder(cls)
    for _ in range(60):
        msg = _fill(cls(), rnd)
        raw = serialize_message(msg)
        ref = deserialize_message(raw, cls)
        got = decode(raw)
        assert type(got) is cdr.message_class(cls)
        _same(got, ref, name)  # what rclpy reads, we read
        mine = cdr.encode(got)
        # rosbags' own two-pass serialisation, byte for byte (encode writes once into a scratch buffer re-zeroed
        # after each message: these messages come in random sizes, so stale padding would show)
        assert mine == bytes(cdr.typestore().serialize_cdr(got, cdr.typename(cls), little_endian=True))
        # the same layout (rclpy leaves the alignment padding uninitialised, so compare lengths and contents)
        assert len(mine) == len(raw) and mine[:4] == b"\x00\x01\x00\x00"
        _same(deserialize_message(mine, cls), ref, name, strict=False)  # rclpy reads what we write


def test_a_message_larger_than_the_scratch_buffer_is_encoded_by_rosbags_and_the_next_small_one_is_right():
    """A message that does not fit the scratch buffer is partly written there before the writer fails: it takes
    rosbags' own path, and the buffer is zeroed again for the next one."""
    from avrd_ros import cdr

    types = cdr.typestore().types
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=1, nanosec=2),
                                          frame_id="camera")
    for n in (10, cdr.SCRATCH_BYTES + 100, 3, 2 * cdr.SCRATCH_BYTES, 0):
        msg = types["sensor_msgs/msg/CompressedImage"](header=header, format="png",
                                                       data=np.arange(n, dtype=np.uint8))
        want = bytes(cdr.typestore().serialize_cdr(msg, msg.__msgtype__, little_endian=True))
        got = cdr.encode(msg)
        assert got == want and got.message is msg, n
        assert not any(cdr._scratch()[4:]), "the scratch buffer is left zeroed (the next message's padding)"


def test_big_endian_payloads_decode_the_same():
    from rclpy.serialization import serialize_message

    from avrd_msgs.msg import NavMeasurement, RunStatus
    from avrd_ros import cdr

    store = cdr.typestore()
    for cls, msg in ((RunStatus, RunStatus(state="running", detail="x", sim_time=1.25)),
                     (NavMeasurement, _fill(NavMeasurement(), random.Random(5)))):
        le = cdr.decoder(cls)(serialize_message(msg))
        be = bytes(store.serialize_cdr(le, cdr.typename(cls), little_endian=False))
        assert be[1] == 0  # encapsulation CDR_BE
        _same(cdr.decoder(cls)(be), msg, cls.__name__)


def test_wire_is_the_message_to_msg_builds():
    """``msg_convert.wire(to_msg, ...)`` gives the bytes of the message ``to_msg(...)`` returns: rclpy reads from them
    that very message, field for field and bit for bit, from as many bytes as its own serialisation (rclpy leaves the
    alignment padding uninitialised, rosbags writes zeros: the bytes can differ only there); the rosbags objects it
    builds meanwhile do not escape (the next call builds rclpy messages again)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from avrd_bringup import pipeline, scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput
    from avrd_ros import msg_convert as mc

    sc = scenario.load("short_oracle")
    r = pipeline.run_pure(sc, record=True)
    ci = build_stages(sc).sim.step(SimInput()).cycle
    calls = [(mc.cycle_to_msg, ci, 0.25)]
    for h in r.history[:: max(len(r.history) // 5, 1)]:
        calls += [(mc.measurement_to_msg, h.measurement), (mc.position_to_msg, h.position),
                  (mc.command_to_msg, h.command), (mc.guidance_status_to_msg, h.status),
                  (mc.centroids_to_msg, h.measurement, [h.truth.chase.t] * 2),  # padded with not-imaged centroids
                  (mc.chase_to_msg, h.truth.chase, h.cycle, 1.5), (mc.target_to_msg, h.truth.target, h.cycle),
                  (mc.run_status_to_msg, h.truth.chase.t, h.cycle, "running", "", 1.5, None, 3.25 + h.cycle, "")]
        if h.attitude is not None:
            calls.append((mc.attitude_to_msg, h.attitude))
    for fn, *args in calls:
        raw = mc.wire(fn, *args)
        msg = fn(*args)
        assert type(msg).__module__.startswith("avrd_msgs.msg."), "a generated (rclpy) message, not rosbags'"
        assert isinstance(raw, bytes) and len(raw) == len(serialize_message(msg)), fn.__name__
        _same(deserialize_message(raw, type(msg)), msg, fn.__name__, strict=False)


def test_the_sims_truth_topics_are_the_cycle_messages_epoch_bytes_for_bytes():
    """The sim sends its truth topics from the cycle message's 4th flash (``wire_part``) and the chase transform from
    that state's vectors (``transform_of``): the bytes ``wire`` gives for them built afresh."""
    from avrd_bringup import scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput
    from avrd_ros import msg_convert as mc

    sim = build_stages(scenario.load("nominal", seed=3)).sim
    ci = sim.step(SimInput()).cycle
    epoch, fuel = ci.flashes[3], 0.125
    sent = mc.wire(mc.cycle_to_msg, ci, fuel).message.flashes[3]
    assert mc.wire_part(sent.chase) == mc.wire(mc.chase_to_msg, epoch.chase, ci.cycle, fuel)
    assert mc.wire_part(sent.target) == mc.wire(mc.target_to_msg, epoch.target, ci.cycle)
    t = epoch.chase.t
    assert (mc.wire(mc.transform_of, t, "primary", "chase", sent.chase.position, sent.chase.attitude)
            == mc.wire(mc.transform_to_msg, t, "primary", "chase", epoch.chase.position, epoch.chase.attitude))


def test_the_generated_writers_write_rosbags_bytes_for_every_installed_message_type():
    """``cdr_writer``'s writers (one pack per run of fixed-size fields, nested messages inline) against rosbags' own
    serialisation, for every message type of the typestore whose rclpy class is installed (strings, fixed and
    variable arrays of numbers and of messages, padding after strings and empty sequences: ~200 layouts), random
    contents; a type they do not handle keeps rosbags' writer, with the same bytes."""
    from rclpy.serialization import serialize_message

    from avrd_ros import cdr, cdr_writer

    store = cdr.typestore()
    generated = fallback = checked = 0
    for name in sorted(store.fielddefs):
        try:
            cls = _cls(name)
        except (ImportError, AttributeError, ValueError):
            continue
        if not hasattr(cls, "get_fields_and_field_types"):
            continue
        write = cdr_writer.writer(store, name)
        generated, fallback = (generated + 1, fallback) if hasattr(write, "source") else (generated, fallback + 1)
        rnd = random.Random(name)
        for _ in range(4):
            try:
                msg = _fill(cls(), rnd)
                decoded = cdr.decoder(cls)(serialize_message(msg))
            except Exception:  # noqa: BLE001 - a field the filler cannot fill (wstring, bounds), or rosbags cannot
                continue  # read rclpy's bytes of (rcl_interfaces/ParameterEventDescriptors): another sample
            assert cdr.encode(decoded) == bytes(store.serialize_cdr(decoded, name, little_endian=True)), name
            checked += 1
    assert generated > 100 and fallback >= 1, (generated, fallback)  # e.g. sensor_msgs/JointState: string[] name
    assert checked > 3 * generated, (checked, generated)
