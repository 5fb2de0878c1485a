"""avrd_ros.cdr: the nodes' own decoding and encoding of serialised messages reads and writes exactly what rclpy does
(every field, every float bit), for every message type of the graph, with random contents."""
from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest

pytestmark = pytest.mark.ros

EXTRA_TYPES = ("sensor_msgs/msg/CameraInfo", "visualization_msgs/msg/MarkerArray", "visualization_msgs/msg/Marker")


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


def _same(got, ref, path: str, strict: bool = True) -> None:
    """``got`` has ``ref``'s fields, bit for bit; ``strict``: as plain Python values (what our decoder gives)."""
    if hasattr(ref, "get_fields_and_field_types"):
        for name in ref.get_fields_and_field_types():
            _same(getattr(got, name), getattr(ref, name), f"{path}.{name}", strict)
    elif isinstance(ref, (list, tuple, np.ndarray)) or type(ref).__name__ == "array":
        assert len(got) == len(ref), path
        for i, (a, b) in enumerate(zip(got, ref, strict=True)):
            _same(a, b, f"{path}[{i}]", strict)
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

    return sorted({t.type for t in tp.GRAPH} | set(EXTRA_TYPES))


@pytest.mark.parametrize("name", _types())
def test_decoding_and_encoding_match_rclpy(name):
    from rclpy.serialization import deserialize_message, serialize_message

    from avrd_ros import cdr

    cls = _cls(name)
    rnd = random.Random(name)
    decode, encode = cdr.decoder(cls), cdr.encoder(cls)
    for _ in range(60):
        msg = _fill(cls(), rnd)
        raw = serialize_message(msg)
        ref = deserialize_message(raw, cls)
        _same(decode(raw), ref, name)  # what rclpy reads, we read
        mine = encode(msg)
        # the same layout (rclpy leaves the alignment padding uninitialised, so compare lengths and contents)
        assert len(mine) == len(raw)
        _same(deserialize_message(mine, cls), ref, name, strict=False)  # rclpy reads what we write
        assert cdr.encode(decode(raw)) == mine  # a decoded (light) object serialises to the same bytes


def test_big_endian_payloads_fall_back_to_rclpy(monkeypatch):
    import rclpy.serialization
    from rclpy.serialization import serialize_message

    from avrd_msgs.msg import RunStatus
    from avrd_ros import cdr

    raw = serialize_message(RunStatus(state="running", detail="x"))
    seen = []
    monkeypatch.setattr(rclpy.serialization, "deserialize_message", lambda data, cls: seen.append((data, cls)) or 7)
    assert cdr.decoder(RunStatus)(raw[:1] + b"\x00" + raw[2:]) == 7  # encapsulation CDR_BE: rclpy decodes it
    assert seen and seen[0][1] is RunStatus
    assert cdr.decoder(RunStatus)(raw).state == "running" and len(seen) == 1  # CDR_LE: ours


def test_wire_is_the_message_to_msg_builds():
    """``msg_convert.wire(to_msg, ...)`` serialises the message ``to_msg(...)`` returns (the light objects it builds
    meanwhile do not escape: the next call builds messages again)."""
    from rclpy.serialization import deserialize_message

    from avrd_bringup import pipeline, scenario
    from avrd_bringup.assembly import build_stages
    from avrd_common.types import SimInput
    from avrd_ros import cdr
    from avrd_ros import msg_convert as mc

    sc = scenario.load("short_oracle")
    r = pipeline.run_pure(sc, record=True)
    ci = build_stages(sc).sim.step(SimInput()).cycle
    calls = [(mc.cycle_to_msg, ci, 0.25)]
    for h in r.history[:: max(len(r.history) // 5, 1)]:
        calls += [(mc.measurement_to_msg, h.measurement), (mc.position_to_msg, h.position),
                  (mc.command_to_msg, h.command), (mc.centroids_to_msg, h.measurement, [h.truth.chase.t] * 2),
                  (mc.chase_to_msg, h.truth.chase, h.cycle, 1.5), (mc.target_to_msg, h.truth.target, h.cycle)]
        if h.attitude is not None:
            calls.append((mc.attitude_to_msg, h.attitude))
    for fn, *args in calls:
        raw = mc.wire(fn, *args)
        msg = fn(*args)
        assert not hasattr(type(msg), "message_type"), "a generated message, not a light stand-in"
        _same(deserialize_message(raw, type(msg)), msg, fn.__name__, strict=False)
        assert raw == cdr.encode(msg)
