"""Little-endian CDR writers generated per message type, writing exactly what rosbags' do, in fewer calls.

Why: rosbags' generated serialiser (``rosbags.serde.cdr.generate_serialize_cdr``) writes each primitive field with its
own ``struct.pack_into`` call and each nested message through a typestore lookup and a call of that type's writer: a
``CycleTruth`` (four flashes, each a chase and a target state) is ~170 packs and ~60 calls, ~25 µs (~0.06 ms in a
run), and a cycle's ~27 messages took ~0.2 ms to serialise (~0.1 with these writers). These writers follow the same
walk — the same fields in the same order, the same alignment steps where rosbags takes them — but write nested
messages inline, and every run of fixed-size fields that no run-time alignment interrupts with one
``Struct.pack_into`` (the padding inside the run as ``x`` bytes, zero).

Where the padding falls is known while generating as long as the offset modulo 8 is: from the message's start (CDR
aligns from the start of the payload) until a string or a sequence makes the offset depend on the data. From there
an alignment rosbags takes is taken at run time, as rosbags takes it; aligning to 8 makes the offset known again.
The bytes are rosbags' bytes (tested with random contents for every message type of the graph and ~160 other
installed ones); a type with a field these writers do not handle (arrays and sequences of strings, ``float128``)
keeps rosbags' writer.
"""
from __future__ import annotations

import functools
import struct
import sys
from collections.abc import Callable
from typing import Any

Writer = Callable[[Any, int, Any], int]
"""``writer(buffer, pos, message) -> end``: the message written at ``pos`` (from the payload's start) of a zeroed
writable buffer (a memoryview), the offset after it returned."""

_FORMAT = {"bool": "?", "byte": "b", "char": "B", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
           "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "float32": "f", "float64": "d"}
"""rosbags' little-endian packers (rosbags.serde.primitives), as struct format characters."""
_SIZE = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2, "int32": 4, "uint32": 4,
         "int64": 8, "uint64": 8, "float32": 4, "float64": 8}


class Unsupported(Exception):
    """A field the generator does not write (rosbags' writer is used for the type)."""


class _Code:
    """The lines of one writer, with the run of fixed-size fields not written yet and what is known of the offset."""

    def __init__(self, store, known_start: bool) -> None:
        self.store = store
        self.lines: list[str] = []
        self.structs: list[struct.Struct] = []
        self.run_format: list[str] = []  # struct characters of the pending run
        self.run_values: list[str] = []  # their expressions
        self.mod8: int | None = 0 if known_start else None  # offset modulo 8 at the run's end, when known
        self.locals = 0
        self.helpers: dict[str, Writer] = {}

    # --- the run of fixed-size fields ---------------------------------------------------------------------
    def flush(self) -> None:
        """Write the pending run: one pack (padding alone is only skipped: the buffer is zeroed)."""
        if not self.run_format:
            return
        packer = struct.Struct("<" + "".join(self.run_format))
        if self.run_values:
            self.structs.append(packer)
            self.lines.append(f"  _s{len(self.structs) - 1}(rawdata, pos, {', '.join(self.run_values)})")
        self.lines.append(f"  pos += {packer.size}")
        self.run_format, self.run_values = [], []

    def primitive(self, base: str, expr: str) -> None:
        if base not in _FORMAT:
            raise Unsupported(base)
        self.run_format.append(_FORMAT[base])
        self.run_values.append(expr)
        if self.mod8 is not None:
            self.mod8 = (self.mod8 + _SIZE[base]) % 8

    def align(self, to: int) -> None:
        """``pos = (pos + to - 1) & -to``, where rosbags takes this step."""
        if self.mod8 is not None:
            pad = -self.mod8 % to
            self.run_format.append("x" * pad)
            self.mod8 = (self.mod8 + pad) % 8
            return
        self.flush()
        self.lines.append(f"  pos = (pos + {to - 1}) & -{to}")
        if to == 8:
            self.mod8 = 0

    def unknown(self) -> None:
        """What follows starts at an offset that depends on the data."""
        self.flush()
        self.mod8 = None

    def local(self, expr: str) -> str:
        name = f"v{self.locals}"
        self.locals += 1
        self.lines.append(f"  {name} = {expr}")
        return name


def _align(store, desc) -> int:
    from rosbags.serde.utils import align

    return align(desc, store)


def _align_after(store, desc) -> int:
    from rosbags.serde.utils import align_after

    return align_after(desc, store)


def _fields(store, typename: str):
    return store.fielddefs[typename][1]


def _message(code: _Code, typename: str, expr: str) -> None:
    """The fields of ``typename`` at ``expr``, as rosbags' ``serialize_cdr`` of that type writes them: each field,
    then the alignment step rosbags takes before the next one (``aligned``: what it knows of the offset then)."""
    from rosbags.interfaces import Nodetype

    store = code.store
    fields = _fields(store, typename)
    for i, (fieldname, desc) in enumerate(fields):
        val = f"{expr}.{fieldname}"
        kind = desc[0]
        if kind == Nodetype.NAME:
            _message(code, desc[1], code.local(val))
            aligned = _align_after(store, desc)
        elif kind == Nodetype.BASE and desc[1][0] == "string":
            code.flush()
            code.lines += [f"  bval = {val}.encode()", "  length = len(bval) + 1",
                           "  _pack_int32(rawdata, pos, length)", "  pos += 4",
                           "  rawdata[pos:pos + length - 1] = bval", "  pos += length"]
            code.unknown()
            aligned = 1
        elif kind == Nodetype.BASE:
            code.primitive(desc[1][0], val)
            aligned = _SIZE[desc[1][0]]
        elif kind == Nodetype.ARRAY:
            aligned = _array(code, desc[1], code.local(val))
        else:
            assert kind == Nodetype.SEQUENCE
            aligned = _sequence(code, desc[1][0], code.local(val))
        if i + 1 < len(fields) and aligned < (before := _align(store, fields[i + 1][1])):
            code.align(before)


def _number_size(subdesc, container: str) -> int:
    """The size of an array's or a sequence's element when it is a number; Unsupported otherwise (strings:
    rosbags' writer keeps such a type)."""
    base = subdesc[1][0]
    if base not in _SIZE:
        raise Unsupported(f"{container} of {base}")
    return _SIZE[base]


def _array(code: _Code, desc, arr: str) -> int:
    """A fixed-length array at local ``arr``: numbers copied from the numpy array's memory, messages inline one
    by one; returns what is known of the alignment after it."""
    from rosbags.interfaces import Nodetype

    subdesc, length = desc
    code.lines += [f"  if len({arr}) != {length}:", "    raise SerdeError('Unexpected array length')"]
    if subdesc[0] == Nodetype.BASE:
        size = length * _number_size(subdesc, "array")
        code.flush()
        code.lines += [f"  rawdata[pos:pos + {size}] = {arr}.view(numpy.uint8)", f"  pos += {size}"]
        if code.mod8 is not None:
            code.mod8 = (code.mod8 + size) % 8
        return _SIZE[subdesc[1][0]]
    before, after = _align(code.store, subdesc), _align_after(code.store, subdesc)
    for idx in range(length):
        if before > after:
            code.align(before)
        _message(code, subdesc[1], code.local(f"{arr}[{idx}]"))
    return after


def _sequence(code: _Code, subdesc, seq: str) -> int:
    """A sequence at local ``seq``: its length, then numbers copied from the numpy array's memory or each message
    by its type's writer for an unknown offset; returns what is known of the alignment after it."""
    from rosbags.interfaces import Nodetype

    code.primitive("int32", f"len({seq})")
    code.flush()
    aligned = 4
    before = _align(code.store, subdesc)
    if subdesc[0] == Nodetype.BASE:
        code.lines.append(f"  size = len({seq}) * {_number_size(subdesc, 'sequence')}")
        if aligned < before:
            code.lines += ["  if size:", f"    pos = (pos + {before - 1}) & -{before}"]
        code.lines += [f"  rawdata[pos:pos + size] = {seq}.view(numpy.uint8)", "  pos += size"]
        aligned = before
    else:
        helper = f"_w_{len(code.helpers)}"
        code.helpers[helper] = writer(code.store, subdesc[1], known_start=False)
        code.lines += [f"  for item in {seq}:", f"    pos = (pos + {before - 1}) & -{before}",
                       f"    pos = {helper}(rawdata, pos, item)"]
        aligned = _align_after(code.store, subdesc)
    code.unknown()
    return min(4, aligned)


def writer(store, typename: str, known_start: bool = True) -> Writer:
    """The writer of ``typename`` (a rosbags typestore's name, ``pkg/msg/Name``); ``known_start``: it writes a
    whole message, at offset 0 of the payload (else a sequence's element, at an offset the data decide)."""
    return _writer(store, typename, known_start)


@functools.cache
def _writer(store, typename: str, known_start: bool) -> Writer:
    rosbags_writer = store.get_msgdef(typename).serialize_cdr_le
    if sys.byteorder != "little":  # rosbags swaps the arrays' bytes there; these writers do not
        return lambda rawdata, pos, message: rosbags_writer(rawdata, pos, message, store)
    code = _Code(store, known_start)
    try:
        _message(code, typename, "message")
    except Unsupported:
        return lambda rawdata, pos, message: rosbags_writer(rawdata, pos, message, store)
    code.flush()
    import numpy
    from rosbags.serde import SerdeError

    namespace: dict[str, Any] = {"numpy": numpy, "SerdeError": SerdeError,
                                 "_pack_int32": struct.Struct("<i").pack_into, **code.helpers}
    namespace.update({f"_s{i}": s.pack_into for i, s in enumerate(code.structs)})
    source = "\n".join(["def write(rawdata, pos, message):", *code.lines, "  return pos"])
    exec(compile(source, f"<cdr writer of {typename}>", "exec"), namespace)  # noqa: S102 - our own generated code
    write = namespace["write"]
    write.source = source  # for reading what was generated
    return write
