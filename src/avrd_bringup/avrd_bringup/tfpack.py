"""Re-pack a serialized geometry_msgs/TransformStamped as a one-element tf2_msgs/TFMessage, in CDR, directly.

The recorder writes /tf for tf-aware viewers from the graph's TransformStamped topics (there is no tf2_msgs
wheel, so nothing publishes TFMessage). Going through a generic (de)serializer costs ~0.2 ms a message on the
lockstep path; the layout is fixed and small, so it is done here with ``struct`` (checked against rosbags'
serializer in the tests). CDR aligns each primitive to its size, relative to the end of the 4-byte
encapsulation header, so the same fields sit at different paddings in the two messages.
"""
from __future__ import annotations

import struct


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) // n * n


def _read_string(buf: bytes, off: int, endian: str) -> tuple[bytes, int]:
    off = _align(off, 4)
    (n,) = struct.unpack_from(endian + "I", buf, 4 + off)
    return buf[4 + off + 4 : 4 + off + 4 + n], off + 4 + n  # n includes the NUL


def _write_string(out: bytearray, s: bytes, endian: str) -> None:
    while (len(out) - 4) % 4:
        out.append(0)
    out += struct.pack(endian + "I", len(s)) + s


def transform_stamped_to_tf_message(raw: bytes) -> bytes:
    endian = "<" if raw[1] == 1 else ">"
    sec, nsec = struct.unpack_from(endian + "iI", raw, 4)
    frame, off = _read_string(raw, 8, endian)
    child, off = _read_string(raw, off, endian)
    off = _align(off, 8)
    values = struct.unpack_from(endian + "7d", raw, 4 + off)
    out = bytearray(raw[:4])
    out += struct.pack(endian + "I", 1)  # sequence length
    out += struct.pack(endian + "iI", sec, nsec)
    _write_string(out, frame, endian)
    _write_string(out, child, endian)
    while (len(out) - 4) % 8:
        out.append(0)
    out += struct.pack(endian + "7d", *values)
    return bytes(out)


def run_status_state(raw: bytes) -> str:
    """The ``state`` field of a serialized avrd_msgs/RunStatus (header, uint32 cycle, string state, ...)."""
    endian = "<" if raw[1] == 1 else ">"
    _frame, off = _read_string(raw, 8, endian)
    off = _align(off, 4) + 4  # uint32 cycle
    state, _ = _read_string(raw, off, endian)
    return state.rstrip(b"\0").decode()
