"""The nodes' messages as serialised CDR and back, by rosbags' serde (the Jazzy typestore plus avrd_msgs).

Why: rclpy turns a received message into Python through the generated classes, whose constructors first build a
default value of every nested field before the received values replace them (a ``CycleTruth``: ~100 throw-away
objects, ~0.3 ms), and converts a published one back field by field. A node subscribes ``raw`` and decodes with
:func:`decoder`, and publishes the bytes of :func:`encode` (``avrd_ros.msg_convert.wire``): rosbags reads and writes
the same bytes as the same types (float fields as Python floats, numeric arrays as numpy arrays, the alignment
padding zeroed), into and from its generated message dataclasses (:func:`message_class`), with its own generated
per-type code (the writing by :mod:`avrd_ros.cdr_writer`'s, which write rosbags' bytes in fewer calls). Both
endiannesses are read; the bytes written are little-endian, as Fast DDS writes them.

The typestore is built once per process from the installed interface definitions (:func:`typestore`, ~25 ms): the
recorder writes the bag's schemas from the same one.
"""
from __future__ import annotations

import functools
import pathlib
import struct
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["Encoded", "array_fields", "decoder", "encode", "message_class", "typename", "typestore"]


@functools.lru_cache(maxsize=1)
def typestore():
    """The Jazzy typestore plus avrd_msgs, from the installed ``.msg`` files (built once per process; only read
    afterwards)."""
    from ament_index_python.packages import get_package_share_directory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = pathlib.Path(get_package_share_directory("avrd_msgs")) / "msg"
    types: dict[str, Any] = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"avrd_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def typename(cls: type) -> str:
    """``pkg/msg/Name`` of a generated (rclpy) message class or of a rosbags message class."""
    name = getattr(cls, "__msgtype__", None)
    if name is not None:
        return name
    return f"{cls.__module__.partition('.')[0]}/msg/{cls.__name__}"


def message_class(cls: type) -> type:
    """rosbags' message dataclass of the type of (rclpy) message class ``cls``: what :func:`decoder` returns and
    :func:`encode` serialises (every field given, keyword or positional in declaration order; numeric arrays as
    numpy arrays of their type, :func:`array_fields`)."""
    return typestore().types[typename(cls)]


@functools.cache
def array_fields(cls: type) -> tuple[tuple[str, np.dtype], ...]:
    """The fields of numeric arrays and sequences of ``cls``'s type, with the numpy dtype rosbags serialises them
    from (rosbags writes an array's memory, so a list must become such an array first)."""
    from rosbags.interfaces import Nodetype
    from rosbags.serde.utils import ndtype

    out = []
    for name, desc in typestore().fielddefs[typename(cls)][1]:
        if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            sub = desc[1][0]
            if sub[0] == Nodetype.BASE and sub[1][0] != "string":
                out.append((name, np.dtype(ndtype(sub[1][0]))))
    return tuple(out)


_LAST: dict[str, tuple[bytes, Any]] = {}  # per type: the bytes decoded last and their message object


def decoder(cls: type) -> Callable[[bytes], Any]:
    """A function from the serialised bytes of a ``cls`` message to rosbags' message object of its type.

    Bytes equal to the last ones decoded for the type give the same object again: in one process several nodes
    receive each message (the measurement: both filters, guidance and the sim), and decoding it once saves ~0.2 ms
    a cycle. So a decoded message is shared and must be read only (the nodes copy what they keep:
    ``avrd_ros.msg_convert``'s ``*_from_msg``). Bytes that carry the message they were encoded from
    (:class:`Encoded`: an in-process delivery) give that message, undecoded."""
    name, deserialize = typename(cls), typestore().deserialize_cdr

    def decode(raw: bytes) -> Any:
        if type(raw) is Encoded:
            return raw.message
        last = _LAST.get(name)
        if last is not None and last[0] == raw:
            return last[1]
        msg = deserialize(raw, name)
        _LAST[name] = (bytes(raw), msg)
        return msg

    return decode


class Encoded(bytes):
    """Serialised bytes that remember the message object they were serialised from (``.message``).

    :func:`decoder` hands that object back instead of decoding the bytes again, so an in-process subscription
    (:mod:`avrd_ros.intra_process`) skips the decoding (~0.2 ms a cycle): what rclcpp's intra-process delivery does
    with the published message itself. It is the object decoding would give (the same classes, numeric arrays as
    numpy arrays of their type, owned by the message: ``msg_convert._new`` copies them), shared and read only like
    a decoded one. Anywhere else the value is plain bytes (rclpy publishes it, the recorder writes it)."""

    message: Any


_SCRATCH = threading.local()  # .view: this thread's serialisation buffer, zero wherever nothing is being written
SCRATCH_BYTES = 1 << 16
"""Size of the buffer :func:`encode` serialises into; a larger message takes rosbags' own two-pass path."""
_ZEROS = memoryview(bytes(SCRATCH_BYTES))


def _scratch() -> memoryview:
    view = getattr(_SCRATCH, "view", None)
    if view is None:
        view = _SCRATCH.view = memoryview(bytearray(SCRATCH_BYTES))
        view[:4] = b"\x00\x01\x00\x00"  # CDR, little-endian; no options
    return view


_WRITERS: dict[str, Callable[[Any, int, Any], int]] = {}


def _writer_of(name: str) -> Callable[[Any, int, Any], int]:
    from .cdr_writer import writer

    made = _WRITERS[name] = writer(typestore(), name)
    return made


def encode(msg: Any) -> Encoded:
    """``msg`` — a rosbags message object (:func:`message_class`) — serialised, little-endian CDR: the bytes
    ``rclpy.serialization.serialize_message`` gives for the same message (tested), for ``publisher.publish``;
    they carry ``msg`` along (:class:`Encoded`).

    rosbags' ``serialize_cdr`` walks the message twice, once for its size and once to write it; here the type's
    writer (:mod:`avrd_ros.cdr_writer`: rosbags' walk in fewer calls) writes it once into a zeroed scratch buffer
    (the alignment padding it skips must be zeros), which is zeroed again after the copy out; a message that does
    not fit takes rosbags' own path (the same bytes: tested)."""
    store = typestore()
    view = _scratch()
    try:
        write = _WRITERS.get(msg.__msgtype__) or _writer_of(msg.__msgtype__)
        end = 4 + write(view[4:], 0, msg)
    except (ValueError, IndexError, struct.error):  # too large for the scratch buffer (or bad): partly written
        view[4:] = _ZEROS[4:]
        data = Encoded(store.serialize_cdr(msg, msg.__msgtype__, little_endian=True))
    else:
        data = Encoded(view[:end])
        view[4:end] = _ZEROS[4:end]
    data.message = msg
    return data
