"""A fast decoder of ROS 2 messages from their serialised form (CDR, as Fast DDS writes it), for the nodes' inputs.

Why: rclpy turns a received message into Python through the generated classes, whose constructors first build a
default value of every nested field, and the conversion then replaces each one with the received value (a
``CycleTruth`` creates ~100 Header, Time, Vector3, Quaternion, ChaseState and FlashTruth objects, ~300 µs, for its
~45 of them). A node that subscribes ``raw`` and decodes with :func:`decoder` gets the same field values (the same
bytes read as the same types: bit-identical floats) in light objects with the message's attribute names, at a
fraction of the cost. Arrays come as tuples (numeric ones as rclpy's numpy arrays would, through ``np.array``).

How: for each message type a Python function is generated from the type's fields (``get_fields_and_field_types``):
runs of fixed-size fields are read with one precompiled ``struct`` each, alignment is resolved at generation time
wherever the position modulo 8 is known (everywhere but after a string or a sequence), and nested messages are
inlined. CDR (XCDR1): primitives aligned to their size (at most 8) from the start of the payload (after the 4-byte
encapsulation header); a string is a uint32 length (with its NUL) and the bytes; a sequence a uint32 count and the
elements; an array its elements.

What it does not handle (byte, char and wide types, big-endian payloads) is decoded by rclpy
(``rclpy.serialization.deserialize_message``), so :func:`decoder` always returns a working decoder.
"""
from __future__ import annotations

import re
import struct
from collections.abc import Callable
from typing import Any

__all__ = ["decoder", "Unsupported"]

_PRIMITIVES = {  # field type: (struct code, size)
    "boolean": ("?", 1), "uint8": ("B", 1), "int8": ("b", 1), "uint16": ("H", 2), "int16": ("h", 2),
    "uint32": ("I", 4), "int32": ("i", 4), "uint64": ("Q", 8), "int64": ("q", 8), "float": ("f", 4),
    "double": ("d", 8),
}
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(?:,\s*\d+)?>$")
_STRING = re.compile(r"^string(<=\d+)?$")
_U32 = struct.Struct("<I")
_DECODERS: dict[type, Callable[[bytes], Any]] = {}
_CLASSES: dict[type, type] = {}


class Unsupported(ValueError):
    """A field type this decoder does not read (the message is then decoded by rclpy)."""


def _message_class(name: str) -> type:
    pkg, _, cls = name.partition("/")
    module = __import__(f"{pkg}.msg", fromlist=[cls])
    return getattr(module, cls)


def _light_class(cls: type) -> type:
    """A slotted class with the message's attribute names, built positionally in field order."""
    light = _CLASSES.get(cls)
    if light is not None:
        return light
    names = tuple(cls.get_fields_and_field_types())
    args = ", ".join(names)
    body = "".join(f"    self.{n} = {n}\n" for n in names) or "    pass\n"
    ns: dict[str, Any] = {}
    exec(f"def __init__(self, {args}):\n{body}", ns)  # noqa: S102 - generated from the message's field names

    def __repr__(self) -> str:
        return f"{cls.__name__}(" + ", ".join(f"{n}={getattr(self, n)!r}" for n in names) + ")"

    def __eq__(self, other) -> bool:
        return all(getattr(self, n) == getattr(other, n, object()) for n in names)

    light = type(f"Decoded{cls.__name__}", (), {"__slots__": names, "__init__": ns["__init__"], "__repr__": __repr__,
                                                 "__eq__": __eq__, "__hash__": None, "message_type": cls})
    _CLASSES[cls] = light
    return light


class _Gen:
    """Emits the statements of one decoding function. ``p`` is the runtime position (relative to the payload);
    ``off`` a static offset not yet added to it; ``mod``/``res``: ``p % mod == res`` is known (mod in 1, 2, 4, 8)."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.consts: dict[str, Any] = {}
        self.off = 0
        self.mod, self.res = 8, 0
        self.n = 0
        self.group: list[str] = []  # struct codes (with pads) of the pending run of fixed-size fields
        self.group_start = 0
        self.group_var = ""
        self.group_len = 0  # values in the pending run

    def var(self, prefix: str = "v") -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def const(self, value: Any) -> str:
        name = f"C{len(self.consts)}"
        self.consts[name] = value
        return name

    def emit(self, line: str) -> None:
        self.lines.append("    " + line)

    def flush(self) -> None:
        """Emit the pending run of fixed-size fields as one unpack."""
        if self.group:
            s = self.const(struct.Struct("<" + "".join(self.group)))
            self.emit(f"{self.group_var} = {s}.unpack_from(b, p + {self.group_start + 4})")
            self.group = []

    def settle(self) -> None:
        """Fold the static offset into ``p`` (before a read whose position is only known at run time)."""
        self.flush()
        if self.off:
            self.emit(f"p += {self.off}")
            self.res = (self.res + self.off) % self.mod
            self.off = 0

    def align(self, a: int) -> None:
        """Move to the next multiple of ``a``: statically when ``p % a`` is known, else at run time."""
        if a <= self.mod:
            pad = (-(self.res + self.off)) % a
            if pad:
                if self.group:
                    self.group.append(f"{pad}x")
                self.off += pad
        else:
            self.settle()
            self.emit(f"p = (p + {a - 1}) & {-a}")
            self.mod, self.res = a, 0

    def fixed(self, code: str, size: int, count: int = 1) -> str:
        """Read ``count`` values of one primitive type here; returns the expression (a value, or a tuple)."""
        self.align(size)
        if not self.group:
            self.group_var, self.group_start, self.group_len = self.var("t"), self.off, 0
        self.group.append(f"{count}{code}" if count > 1 else code)
        first = self.group_len
        self.group_len += count
        self.off += size * count
        return f"{self.group_var}[{first}]" if count == 1 else f"{self.group_var}[{first}:{first + count}]"

    def dynamic_done(self) -> None:
        """After a string or sequence: nothing is known of ``p`` modulo anything."""
        self.mod, self.res = 1, 0

    def string(self) -> str:
        self.align(4)
        self.settle()
        n, s = self.var("n"), self.var("s")
        self.emit(f"{n} = U32.unpack_from(b, p + 4)[0]")
        self.emit(f"{s} = b[p + 8:p + 7 + {n}].decode() if {n} else ''")
        self.emit(f"p += 4 + {n}")
        self.dynamic_done()
        return s

    def sequence(self, elem: str) -> str:
        self.align(4)
        self.settle()
        n, out = self.var("n"), self.var("q")
        self.emit(f"{n} = U32.unpack_from(b, p + 4)[0]")
        self.emit("p += 4")
        self.mod, self.res = 4, 0
        if elem in _PRIMITIVES:
            code, size = _PRIMITIVES[elem]
            if size > 4:
                self.emit(f"if {n}: p = (p + {size - 1}) & {-size}")
            self.emit(f"{out} = struct_of('<%d{code}' % {n}).unpack_from(b, p + 4)")
            self.emit(f"p += {size} * {n}")
            self.mod, self.res = (1, 0) if size < 4 else (4, 0)  # a count of 0 skips the alignment
        else:
            sub = self.const(_element_decoder(elem))
            item = self.var("e")
            self.emit(f"{out} = []")
            self.emit(f"for _ in range({n}):")
            self.emit(f"    {item}, p = {sub}(b, p)")
            self.emit(f"    {out}.append({item})")
            self.dynamic_done()
        return out

    def field(self, ftype: str) -> str:
        """Decode one field of type ``ftype``; returns the expression of its value."""
        if ftype in _PRIMITIVES:
            return self.fixed(*_PRIMITIVES[ftype])
        if _STRING.match(ftype):
            return self.string()
        m = _SEQUENCE.match(ftype)
        if m:
            return self.sequence(m.group(1).strip())
        m = _ARRAY.match(ftype)
        if m:
            elem, count = m.group(1), int(m.group(2))
            if elem in _PRIMITIVES:
                return self.fixed(*_PRIMITIVES[elem], count=count)
            return "(" + "".join(f"{self.field(elem)}, " for _ in range(count)) + ")"
        if "/" in ftype:
            return self.message(_message_class(ftype))
        raise Unsupported(ftype)

    def message(self, cls: type) -> str:
        values = [self.field(t) for t in cls.get_fields_and_field_types().values()]
        light = self.const(_light_class(cls))
        self.flush()  # the values of a pending run are read before the object is built
        v = self.var("m")
        self.emit(f"{v} = {light}({', '.join(values)})")
        return v


def _compile(cls: type, with_position: bool) -> Callable:
    gen = _Gen()
    if with_position:  # an element of a sequence: starts anywhere
        gen.mod = 1
    out = gen.message(cls)
    gen.settle()
    head = "def decode(b, p):\n" if with_position else "def decode(b):\n    p = 0\n"
    tail = f"    return {out}, p\n" if with_position else f"    return {out}\n"
    ns: dict[str, Any] = {"U32": _U32, "struct_of": _struct_of, **gen.consts}
    exec(head + "\n".join(gen.lines) + "\n" + tail, ns)  # noqa: S102 - generated from the message definition
    return ns["decode"]


_STRUCTS: dict[str, struct.Struct] = {}


def _struct_of(fmt: str) -> struct.Struct:
    s = _STRUCTS.get(fmt)
    if s is None:
        s = _STRUCTS[fmt] = struct.Struct(fmt)
    return s


def _element_decoder(elem: str) -> Callable:
    if _STRING.match(elem):
        def decode_string(b, p):
            p = (p + 3) & -4
            n = _U32.unpack_from(b, p + 4)[0]
            return (b[p + 8:p + 7 + n].decode() if n else ""), p + 4 + n
        return decode_string
    if "/" not in elem:
        raise Unsupported(elem)
    return _compile(_message_class(elem), with_position=True)


def compile_decoder(cls: type) -> Callable[[bytes], Any]:
    """The generated decoder of ``cls`` (little-endian CDR only); ``Unsupported`` if a field type is not handled."""
    fast = _compile(cls, with_position=False)

    def decode(raw: bytes) -> Any:
        if raw[1] != 1:  # encapsulation: CDR_BE (0) or anything but CDR_LE
            from rclpy.serialization import deserialize_message

            return deserialize_message(raw, cls)
        return fast(raw)

    return decode


def decoder(cls: type) -> Callable[[bytes], Any]:
    """A function from the serialised bytes of a ``cls`` message to its fields (see the module docstring)."""
    dec = _DECODERS.get(cls)
    if dec is None:
        try:
            dec = compile_decoder(cls)
        except (Unsupported, SyntaxError):  # SyntaxError: a field named like a Python keyword
            from rclpy.serialization import deserialize_message

            def dec(raw: bytes, cls=cls) -> Any:
                return deserialize_message(raw, cls)
        _DECODERS[cls] = dec
    return dec


# --- encoding --------------------------------------------------------------------------------------------------
_ENCODERS: dict[type, Callable[[Any], bytes]] = {}
_HEADER_LE = b"\x00\x01\x00\x00"  # encapsulation CDR_LE, no options


class _EncGen:
    """Emits the statements of one encoding function, appending to the bytearray ``out`` (``len(out) - 4`` is the
    payload position); ``off`` is the static position since the last point where it was only known at run time,
    ``mod``/``res`` what is known of the position there (as in :class:`_Gen`)."""

    def __init__(self, mod: int) -> None:
        self.lines: list[str] = []
        self.consts: dict[str, Any] = {}
        self.n = 0
        self.mod, self.res, self.off = mod, 0, 0
        self.group: list[str] = []
        self.values: list[str] = []
        self.indent = "    "

    def var(self, prefix: str = "v") -> str:
        self.n += 1
        return f"{prefix}{self.n}"

    def const(self, value: Any) -> str:
        name = f"C{len(self.consts)}"
        self.consts[name] = value
        return name

    def emit(self, line: str) -> None:
        self.lines.append(self.indent + line)

    def flush(self) -> None:
        if self.group:
            s = self.const(struct.Struct("<" + "".join(self.group)))
            self.emit(f"out += {s}.pack({', '.join(self.values)})")
            self.group, self.values = [], []

    def dynamic(self) -> None:
        """Flush; the position is only known at run time from here (``len(out)``)."""
        self.flush()
        self.mod, self.res, self.off = 1, 0, 0

    def align(self, a: int) -> None:
        if a <= self.mod:
            pad = (-(self.res + self.off)) % a
            if pad:
                self.group.append(f"{pad}x")
                self.off += pad
        else:
            self.flush()
            # payload position = len(out) - 4; the pad to the next multiple of a
            self.emit(f"out += ZEROS[(4 - len(out)) % {a}]")
            self.mod, self.res, self.off = a, 0, 0

    def fixed(self, code: str, size: int, expr: str, count: int = 1) -> None:
        self.align(size)
        self.group.append(f"{count}{code}" if count > 1 else code)
        self.values.append(f"*{expr}" if count > 1 else expr)
        self.off += size * count

    def string(self, expr: str) -> None:
        self.align(4)
        self.flush()
        s = self.var("s")
        self.emit(f"{s} = {expr}.encode()")
        self.emit(f"out += U32.pack(len({s}) + 1)")
        self.emit(f"out += {s}")
        self.emit("out += NUL")
        self.dynamic()

    def sequence(self, elem: str, expr: str) -> None:
        self.align(4)
        self.flush()
        v = self.var("q")
        self.emit(f"{v} = {expr}")
        self.emit(f"out += U32.pack(len({v}))")
        if elem == "uint8":  # bytes, array('B'), a list of ints: image data, as one copy
            self.emit(f"out += bytes({v})")
        elif elem in _PRIMITIVES:
            code, size = _PRIMITIVES[elem]
            if size > 4:
                self.emit(f"if len({v}): out += ZEROS[(4 - len(out)) % {size}]")
            self.emit(f"out += struct_of('<%d{code}' % len({v})).pack(*{v})")
        elif _STRING.match(elem):
            self.emit(f"for e in {v}: encode_string(out, e)")
        else:
            sub = self.const(_element_encoder(elem))
            self.emit(f"for e in {v}: {sub}(out, e)")
        self.dynamic()

    def field(self, ftype: str, expr: str) -> None:
        if ftype in _PRIMITIVES:
            return self.fixed(*_PRIMITIVES[ftype], expr)
        if _STRING.match(ftype):
            return self.string(expr)
        m = _SEQUENCE.match(ftype)
        if m:
            return self.sequence(m.group(1).strip(), expr)
        m = _ARRAY.match(ftype)
        if m:
            elem, count = m.group(1), int(m.group(2))
            if elem in _PRIMITIVES:
                return self.fixed(*_PRIMITIVES[elem], expr, count=count)
            a = self.var("a")
            self.flush()
            self.emit(f"{a} = {expr}")
            self.emit(f"if len({a}) != {count}: raise ValueError('{ftype}: got %d elements' % len({a}))")
            for i in range(count):
                self.field(elem, f"{a}[{i}]")
            return None
        if "/" in ftype:
            return self.message(_message_class(ftype), expr)
        raise Unsupported(ftype)

    def message(self, cls: type, expr: str) -> None:
        o = self.var("o")
        self.flush()
        self.emit(f"{o} = {expr}")
        for name, ftype in cls.get_fields_and_field_types().items():
            self.field(ftype, f"{o}.{name}")


def _compile_encoder(cls: type, into: bool) -> Callable:
    gen = _EncGen(mod=1 if into else 8)
    gen.message(cls, "msg")
    gen.flush()
    head = "def encode(out, msg):\n" if into else "def encode(msg):\n    out = bytearray(HEADER)\n"
    tail = "" if into else "    return bytes(out)\n"
    ns: dict[str, Any] = {"U32": _U32, "struct_of": _struct_of, "ZEROS": [b"\x00" * i for i in range(8)],
                          "NUL": b"\x00", "HEADER": _HEADER_LE, "encode_string": _encode_string, **gen.consts}
    exec(head + "\n".join(gen.lines) + "\n" + tail, ns)  # noqa: S102 - generated from the message definition
    return ns["encode"]


def _encode_string(out: bytearray, s: str) -> None:
    out += b"\x00" * ((4 - len(out)) % 4)
    b = s.encode()
    out += _U32.pack(len(b) + 1)
    out += b
    out += b"\x00"


def _element_encoder(elem: str) -> Callable:
    if "/" not in elem:
        raise Unsupported(elem)
    return _compile_encoder(_message_class(elem), into=True)


def encoder(cls: type) -> Callable[[Any], bytes]:
    """A function from a ``cls`` message — or any object with its attributes (the ``light`` objects of
    :func:`light_class`) — to its serialised bytes, the same bytes ``rclpy.serialization.serialize_message`` gives
    (tested); to publish with ``publisher.publish(bytes)``, which skips rclpy's conversion of the Python message."""
    enc = _ENCODERS.get(cls)
    if enc is None:
        try:
            enc = _compile_encoder(cls, into=False)
        except (Unsupported, SyntaxError):
            from rclpy.serialization import serialize_message

            def enc(msg: Any) -> bytes:
                return serialize_message(msg)
        _ENCODERS[cls] = enc
    return enc


def encode(msg: Any) -> bytes:
    """``msg`` serialised (a message, or a light object: its ``message_type`` names the message)."""
    cls = getattr(type(msg), "message_type", None) or type(msg)
    return encoder(cls)(msg)


def light_class(cls: type) -> type:
    """The slotted stand-in of message class ``cls`` that :func:`decoder` returns (keyword or positional fields in
    declaration order); :func:`encode` serialises it as a ``cls``."""
    return _light_class(cls)
