"""
Plain CDR (XCDR1, little endian, as rmw_fastrtps writes it) written and read with numpy.

The layout: a 4-byte encapsulation header, then the fields in ``.msg`` order, each aligned
to its size (8 for float64 and uint64) counted from the end of the header; a string is a
uint32 length (with its NUL), the bytes and the NUL; a sequence is a uint32 count and its
elements. The message modules built on it (``simxr_sim.core.state_cdr``,
``simxr_sensors.core.image_cdr``) publish and take the bytes of messages whose arrays rclpy
would otherwise turn into Python objects one field at a time. rclpy-free.
"""

from __future__ import annotations

import struct
from typing import Sequence

import numpy as np

from ..errors import CdrError

HEADER_LE = b'\x00\x01\x00\x00'
# Name lists (a state's 24 bodies, 69 joints) are the same every message: their encoded
# blocks (count, strings, padding between them; independent of where the 4-aligned block
# starts) are kept, and a read block equal to a kept one is not decoded again.
_ENCODED_NAMES: dict[tuple[str, ...], bytes] = {}
_DECODED_NAMES: dict[bytes, tuple[str, ...]] = {}
_MAX_BLOCKS = 8
#: the errors a reader raises on bytes that are cut short or malformed
READ_ERRORS = (struct.error, ValueError, UnicodeDecodeError)


class CdrWriter:
    """Writes the fields of one message in order; ``data()`` are the bytes after the header."""

    def __init__(self) -> None:
        """Start an empty message body."""
        self.parts: list[bytes] = []
        self.size = 0

    def _pad(self, align: int) -> None:
        pad = -self.size % align
        if pad:
            self.put(b'\x00' * pad)

    def put(self, data: bytes) -> None:
        """Append raw bytes (already aligned)."""
        self.parts.append(data)
        self.size += len(data)

    def scalar(self, fmt: str, value) -> None:
        """Append one ``struct`` value, aligned to its size."""
        self._pad(struct.calcsize(fmt))
        self.put(struct.pack('<' + fmt, value))

    def string(self, text: str) -> None:
        """Append ``text``: its length with the NUL, its bytes, the NUL."""
        data = text.encode() + b'\x00'
        self.scalar('I', len(data))
        self.put(data)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        """Append a std_msgs/Header of ``stamp_ns`` and ``frame_id``."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.scalar('i', sec)
        self.scalar('I', nanosec)
        self.string(frame_id)

    def strings(self, texts: Sequence[str]) -> None:
        """Append a sequence of ``texts`` (a kept block when written before)."""
        self._pad(4)
        key = tuple(texts)
        block = _ENCODED_NAMES.get(key)
        if block is None:
            inner = CdrWriter()
            inner.scalar('I', len(key))
            for text in key:
                inner.string(text)
            block = _remember(_ENCODED_NAMES, key, inner.data())
        self.put(block)

    def float64s(self, values: np.ndarray, width: int = 1) -> None:
        """Write a sequence of ``len(values)`` elements of ``width`` float64 each."""
        values = np.ascontiguousarray(values, dtype='<f8').reshape(-1, width)
        self.scalar('I', len(values))
        if len(values):
            self._pad(8)
            self.put(values.tobytes())

    def bools(self, values: np.ndarray) -> None:
        """Append a sequence of bool."""
        self.scalar('I', len(values))
        self.put(np.asarray(values, dtype=bool).astype(np.uint8).tobytes())

    def data(self) -> bytes:
        """Return the body written so far (without the encapsulation header)."""
        return b''.join(self.parts)


def _remember(cache: dict, key, value):
    if len(cache) >= _MAX_BLOCKS:
        cache.clear()
    cache[key] = value
    return value


class CdrReader:
    """Reads the fields of one message in order from its bytes (header checked first)."""

    def __init__(self, data: bytes) -> None:
        """Check the encapsulation header of ``data``; CdrError if it is not plain LE CDR."""
        if len(data) < 4 or data[:4] != HEADER_LE:
            raise CdrError('a message whose bytes are not little-endian plain CDR '
                           f'(header {bytes(data[:4]).hex()}); publish it from a ROS 2 node')
        self.buf = memoryview(data)[4:]
        self.pos = 0

    def stamp_ns(self) -> int:
        """Read a builtin_interfaces/Time as integer nanoseconds."""
        sec, nanosec = self.scalar('i'), self.scalar('I')
        return sec * 1_000_000_000 + nanosec

    def _align(self, size: int) -> None:
        self.pos += -self.pos % size

    def scalar(self, fmt: str):
        """Read one ``struct`` value, aligned to its size."""
        size = struct.calcsize(fmt)
        self._align(size)
        value = struct.unpack_from('<' + fmt, self.buf, self.pos)[0]
        self.pos += size
        return value

    def string(self) -> str:
        """Read one text: its length, its bytes, the NUL."""
        n = self.scalar('I')
        text = bytes(self.buf[self.pos:self.pos + n - 1]).decode()
        self.pos += n
        return text

    def strings(self) -> tuple[str, ...]:
        """Read a sequence of texts (a kept block is compared, not parsed)."""
        self._align(4)
        start = self.pos
        for block, names in _DECODED_NAMES.items():   # a kept block: compared, not parsed
            if self.buf[start:start + len(block)] == block:
                self.pos = start + len(block)
                return names
        names = tuple(self.string() for _ in range(self.scalar('I')))
        return _remember(_DECODED_NAMES, bytes(self.buf[start:self.pos]), names)

    def float64s(self, width: int = 1) -> np.ndarray:
        """Read a sequence of float64 elements of ``width`` each: (count,) or (count, width)."""
        count = self.scalar('I')
        if count:
            self._align(8)
        out = np.frombuffer(self.buf, dtype='<f8', count=count * width, offset=self.pos)
        self.pos += 8 * count * width
        return (out.reshape(count, width) if width > 1 else out).copy()

    def bools(self) -> np.ndarray:
        """Read a sequence of bool."""
        count = self.scalar('I')
        out = np.frombuffer(self.buf, dtype=np.uint8, count=count, offset=self.pos) != 0
        self.pos += count
        return out

    def uint8s(self) -> np.ndarray:
        """Read a sequence of uint8 as a read-only view of the bytes (no copy)."""
        count = self.scalar('I')   # frombuffer raises ValueError past the end
        out = np.frombuffer(self.buf, dtype=np.uint8, count=count, offset=self.pos)
        self.pos += count
        return out
