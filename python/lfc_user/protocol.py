"""The wire format of the user protocol (docs/USER_PROTOCOL.md, sections 3-6), in ctypes.

The header structures mirror ``lfc_shared::protocol`` field for field and carry the same
iceoryx2 type names, so a Python server opens the services the Rust orchestrator created.
Nothing here needs iceoryx2: the section readers and writers work on any memory address, so
they can be tested (and fuzzed) without shared memory.
"""

from __future__ import annotations

import ctypes
import operator
from array import array
from dataclasses import dataclass, field
from typing import Any, List, Sequence, Tuple

PROTOCOL_VERSION = 1
"""The ``version`` field of every header."""
MAX_SECTIONS = 8
"""Section slots in every header."""
MESSAGE_CAPACITY = 252
"""Bytes of a response's message text."""

EVENT_DATA = 1
"""Event id notified after a request (client) or a response (server)."""
EVENT_DROPPED = 2
"""Event id delivered when a peer drops its notifier."""
EVENT_DEAD = 3
"""Event id delivered when a peer's notifier is found dead (its process died)."""
EVENT_ID_MAX = 15
"""Largest event id of the event services."""
MAX_NODES = 6
"""``max_nodes`` of the request-response and event services."""
INITIAL_SLICE_WORDS = 1024
"""Initial slice capacity of a server port, in words (grows by powers of two)."""


class Kind:
    """Request kinds (section 4)."""

    HELLO = 1
    PLAN = 10
    FEATURES = 11
    PLAN_BATCH = 12
    UPDATE = 20
    RESET = 21
    SAMPLE = 22
    CORRECT = 30
    SCORE = 31
    SHUTDOWN = 99


class Status:
    """Status codes of a response (section 6)."""

    OK = 0
    BAD_VERSION = 1
    UNKNOWN_KIND = 2
    MALFORMED = 3
    OUT_OF_RANGE = 4
    INVALID_VALUE = 5
    INFEASIBLE = 6
    FAILED = 7
    UNSUPPORTED = 8
    NO_ANSWER = 9

    @staticmethod
    def name(code: int) -> str:
        """The constant's name of a status code, for messages."""
        for key, value in vars(Status).items():
            if key.isupper() and value == code:
                return key
        return f"status {code}"


class Correct:
    """Slots and flags of CORRECT (section 5)."""

    TASK = 0
    PATH = 1
    W = 2
    U = 3
    CORRECTION = 0
    ACCEPT = 0
    CORRECTED = 1


class Score:
    """Slots of SCORE (section 5)."""

    TASKS = 0
    PATH_OFFSETS = 1
    VERTICES = 2
    ERRORS = 0


class Section(ctypes.Structure):
    """Where one typed section lies in a payload: ``offset`` words in, ``len`` elements."""

    _fields_ = [("offset", ctypes.c_uint32), ("len", ctypes.c_uint32)]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (the Rust type's)."""
        return "lfc::Section"


class RequestHeader(ctypes.Structure):
    """The user header of every request (112 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("scalars", ctypes.c_double * 4),
        ("sections", Section * MAX_SECTIONS),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (the Rust type's)."""
        return "lfc::RequestHeader"


class ResponseHeader(ctypes.Structure):
    """The user header of every response (376 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("sequence", ctypes.c_uint64),
        ("status", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("scalars", ctypes.c_double * 4),
        ("sections", Section * MAX_SECTIONS),
        ("message_len", ctypes.c_uint32),
        ("message", ctypes.c_uint8 * MESSAGE_CAPACITY),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name (the Rust type's)."""
        return "lfc::ResponseHeader"

    def set_message(self, text: str) -> None:
        """Store ``text`` as the message, cut at a character boundary to 252 bytes."""
        data = text.encode("utf-8")
        if len(data) > MESSAGE_CAPACITY:
            data = data[:MESSAGE_CAPACITY].decode("utf-8", "ignore").encode("utf-8")
        ctypes.memset(ctypes.addressof(self.message), 0, MESSAGE_CAPACITY)
        ctypes.memmove(ctypes.addressof(self.message), data, len(data))
        self.message_len = len(data)

    def text(self) -> str:
        """The message text."""
        n = min(self.message_len, MESSAGE_CAPACITY)
        return bytes(self.message[:n]).decode("utf-8", "replace")


class RequestError(Exception):
    """A request the user cannot answer: sent back as an error response with ``status``.

    Raise it from ``correct`` or ``score`` to answer with a protocol error, e.g.
    ``RequestError(Status.INVALID_VALUE, "slot PATH: ...")``; the server keeps serving.
    """

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = str(message)


def unsupported(message: str) -> RequestError:
    """The error a user without a hidden truth answers SCORE with."""
    return RequestError(Status.UNSUPPORTED, message)


class PayloadReader:
    """Typed, checked access to the sections of a received payload.

    ``address`` is where the payload's words start and ``words`` how many there are;
    ``sections`` are the header's. Every section is checked to lie inside the payload when
    the reader is made (``MALFORMED`` otherwise), so reading a slot never reads outside it.
    Values are copied out: nothing refers to shared memory once a request is answered.
    """

    def __init__(self, address: int, words: int, sections: Sequence[Section]) -> None:
        self._address = address
        self._words = words
        self._sections: List[Tuple[int, int]] = []
        for slot, s in enumerate(sections):
            offset, length = int(s.offset), int(s.len)
            self._sections.append((offset, length))
            # Every slot, empty ones too, must fit even as u32 (ceil(len / 2) words, the
            # smaller reading), as the Rust reader requires.
            if offset + (length + 1) // 2 > words:
                raise RequestError(
                    Status.MALFORMED,
                    f"section {slot} ({offset}, {length}) lies outside the payload of {words} words",
                )

    def _section(self, slot: int, bytes_per_element: int) -> Tuple[int, int]:
        offset, length = self._sections[slot]
        if offset * 8 + length * bytes_per_element > self._words * 8:
            raise RequestError(
                Status.MALFORMED,
                f"section {slot} ({offset}, {length}) lies outside the payload of {self._words} words",
            )
        return offset, length

    def u32(self, slot: int) -> "array[int]":
        """Section ``slot`` as unsigned 32-bit integers."""
        offset, length = self._section(slot, 4)
        out = array("I")
        if length:
            out.frombytes(ctypes.string_at(self._address + 8 * offset, 4 * length))
        return out

    def f64(self, slot: int) -> "array[float]":
        """Section ``slot`` as doubles."""
        offset, length = self._section(slot, 8)
        out = array("d")
        if length:
            out.frombytes(ctypes.string_at(self._address + 8 * offset, 8 * length))
        return out

    def u32_exact(self, slot: int, n: int, name: str) -> "array[int]":
        """Section ``slot`` as exactly ``n`` unsigned 32-bit integers (``MALFORMED`` otherwise)."""
        values = self.u32(slot)
        if len(values) != n:
            raise RequestError(
                Status.MALFORMED,
                f"slot {slot} ({name}) has {len(values)} elements, expected {n}",
            )
        return values

    def f64_exact(self, slot: int, n: int, name: str) -> "array[float]":
        """Section ``slot`` as exactly ``n`` doubles (``MALFORMED`` otherwise)."""
        values = self.f64(slot)
        if len(values) != n:
            raise RequestError(
                Status.MALFORMED,
                f"slot {slot} ({name}) has {len(values)} elements, expected {n}",
            )
        return values


@dataclass
class Layout:
    """The sections of a payload to send: slot, element type (``"u32"`` or ``"f64"``), values.

    Sections are placed one after the other in the order added, each at a word boundary, as
    the Rust writer does.
    """

    parts: "List[Tuple[int, str, array[Any]]]" = field(default_factory=list)

    def u32(self, slot: int, values: Sequence[int]) -> "Layout":
        """Add a u32 section: whole numbers (``int``, numpy integers) that fit in 32 bits."""
        try:
            data = array("I", (_whole(v) for v in values))
        except (OverflowError, TypeError) as e:
            raise RequestError(
                Status.INVALID_VALUE,
                f"slot {slot}: expected unsigned 32-bit integers ({e})",
            ) from None
        self.parts.append((slot, "u32", data))
        return self

    def f64(self, slot: int, values: Sequence[float]) -> "Layout":
        """Add an f64 section."""
        self.parts.append((slot, "f64", array("d", values)))
        return self

    def words(self) -> int:
        """Payload words the sections need."""
        return sum(_words_of(kind, len(v)) for _, kind, v in self.parts)

    def sections(self) -> List[Tuple[int, int, int]]:
        """``(slot, offset, len)`` of each section."""
        out, offset = [], 0
        for slot, kind, values in self.parts:
            out.append((slot, offset, len(values)))
            offset += _words_of(kind, len(values))
        return out

    def write(self, address: int, header: ResponseHeader) -> None:
        """Write the sections to the payload at ``address`` and record them in ``header``."""
        for (slot, offset, length), (_, kind, values) in zip(self.sections(), self.parts):
            header.sections[slot].offset = offset
            header.sections[slot].len = length
            data = values.tobytes()
            ctypes.memmove(address + 8 * offset, data, len(data))
            pad = 8 * _words_of(kind, length) - len(data)
            if pad:
                ctypes.memset(address + 8 * offset + len(data), 0, pad)


def _whole(v: Any) -> int:
    if isinstance(v, bool):
        raise TypeError(f"{v!r} is a bool, not a vertex id")
    return operator.index(v)  # ints and numpy integers; floats and strings raise TypeError


def _words_of(kind: str, n: int) -> int:
    return n if kind == "f64" else (n + 1) // 2


if array("I").itemsize != 4 or array("d").itemsize != 8:  # pragma: no cover
    raise ImportError("lfc_user needs array('I') of 4 bytes and array('d') of 8 bytes")
