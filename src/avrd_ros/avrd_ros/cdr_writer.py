"""Little-endian CDR writers generated per message type, writing exactly what rosbags' do, in fewer calls.

Why: rosbags' generated serialiser (``rosbags.serde.cdr.generate_serialize_cdr``) writes each primitive field with its
own ``struct.pack_into`` call and each nested message through a typestore lookup and a call of that type's writer: a
``CycleTruth`` (four flashes, each a chase and a target state) is ~170 packs and ~60 calls, ~25 µs, and the graph
serialises ~0.08 ms of messages a cycle. These writers follow the same walk — the same fields in the same order, the
same alignment steps where rosbags takes them — but write nested messages inline, and every run of fixed-size fields
that no run-time alignment interrupts with one ``Struct.pack_into`` (the padding inside the run as ``x`` bytes, zero).

Where the padding falls is known while generating as long as the offset modulo 8 is: from the message's start (CDR
aligns from the start of the payload) until a string or a sequence makes the offset depend on the data. From there
an alignment rosbags takes is taken at run time, as rosbags takes it; aligning to 8 makes the offset known again.
The bytes are rosbags' bytes (tested for every message type of the graph with random contents); a type with a field
these writers do not handle (``float128``) keeps rosbags' writer.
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
    def flush(self, indent: str = "  ") -> None:
        if not self.run_format:
            return
        fmt = "<" + "".join(self.run_format)
        packer = struct.Struct(fmt)
        self.structs.append(packer)
        name = f"_s{len(self.structs) - 1}"
        self.lines.append(f"{indent}{name}(rawdata, pos, {', '.join(self.run_values)})" if self.run_values
                          else f"{indent}pass")
        self.lines.append(f"{indent}pos += {packer.size}")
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
    """The fields of ``typename`` at ``expr``, as rosbags' ``serialize_cdr`` of that type writes them."""
    from rosbags.interfaces import Nodetype

    store = code.store
    fields = _fields(store, typename)
    aligned = 8
    for i, (fieldname, desc) in enumerate(fields):
        nxt = fields[i + 1] if i + 1 < len(fields) else None
        val = f"{expr}.{fieldname}"
        kind = desc[0]
        if kind == Nodetype.NAME:
            _message(code, desc[1], code.local(val))
            aligned = _align_after(store, desc)
        elif kind == Nodetype.BASE:
            base = desc[1][0]
            if base == "string":
                code.flush()
                code.lines += [f"  bval = {val}.encode()", "  length = len(bval) + 1",
                               "  _pack_int32(rawdata, pos, length)", "  pos += 4",
                               "  rawdata[pos:pos + length - 1] = bval", "  pos += length"]
                code.unknown()
                aligned = 1
            else:
                code.primitive(base, val)
                aligned = _SIZE[base]
        elif kind == Nodetype.ARRAY:
            subdesc, length = desc[1]
            arr = code.local(val)
            code.lines += [f"  if len({arr}) != {length}:", "    raise SerdeError('Unexpected array length')"]
            if subdesc[0] == Nodetype.BASE:
                base = subdesc[1][0]
                if base == "string":
                    raise Unsupported("string array")
                if base not in _SIZE:
                    raise Unsupported(base)
                size = length * _SIZE[base]
                code.flush()
                code.lines += [f"  rawdata[pos:pos + {size}] = {arr}.view(numpy.uint8)", f"  pos += {size}"]
                if code.mod8 is not None:
                    code.mod8 = (code.mod8 + size) % 8
                aligned = _SIZE[base]
            else:
                before, after = _align(store, subdesc), _align_after(store, subdesc)
                for idx in range(length):
                    if before > after:
                        code.align(before)
                    _message(code, subdesc[1], code.local(f"{arr}[{idx}]"))
                aligned = after
        else:
            assert kind == Nodetype.SEQUENCE
            seq = code.local(val)
            code.primitive("int32", f"len({seq})")
            code.flush()
            aligned = 4
            subdesc = desc[1][0]
            if subdesc[0] == Nodetype.BASE:
                base = subdesc[1][0]
                if base == "string":
                    raise Unsupported("string sequence")
                if base not in _SIZE:
                    raise Unsupported(base)
                code.lines.append(f"  size = len({seq}) * {_SIZE[base]}")
                before = _align(store, subdesc)
                if aligned < before:
                    code.lines += ["  if size:", f"    pos = (pos + {before - 1}) & -{before}"]
                code.lines += [f"  rawdata[pos:pos + size] = {seq}.view(numpy.uint8)", "  pos += size"]
                aligned = before
            else:
                before = _align(store, subdesc)
                helper = f"_w_{len(code.helpers)}"
                code.helpers[helper] = writer(store, subdesc[1], known_start=False)
                code.lines += [f"  for item in {seq}:", f"    pos = (pos + {before - 1}) & -{before}",
                               f"    pos = {helper}(rawdata, pos, item)"]
                aligned = _align_after(store, subdesc)
            code.unknown()
            aligned = min(4, aligned)
        if nxt is not None and aligned < (before := _align(store, nxt[1])):
            code.align(before)
            aligned = before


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
