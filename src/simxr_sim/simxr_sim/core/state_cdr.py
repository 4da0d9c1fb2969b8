"""
``simxr_msgs/HumanoidState`` and ``ReferencePose`` on the wire, written and read with numpy.

rclpy turns the 24 nested ``geometry_msgs/Pose`` and ``Twist`` of a state into Python objects
one field at a time, both ways: ~3 ms of the sim node's CPU a tick to publish and ~0.9 ms a
subscriber to take (issue 13's live budget). The bytes are simple: the poses and twists are
runs of float64 back to back, so they are written and read here as arrays, and the nodes
publish and subscribe the bytes (rclpy's ``publish(bytes)`` and ``raw=True``). The message
type and its bytes do not change: any ROS 2 node, bag or tool reads them as before.

The layout is plain CDR (XCDR1, little endian, as rmw_fastrtps writes it): a 4-byte
encapsulation header, then the fields in ``.msg`` order, each aligned to its size (8 for
float64 and uint64) counted from the end of the header; a string is a uint32 length (with
its NUL), the bytes and the NUL; a sequence is a uint32 count and its elements.
Quaternions stay in the message's x y z w order here; ``simxr_sim.nodes.convert`` flips them.
"""

from __future__ import annotations

from dataclasses import dataclass
import struct
from typing import Sequence

import numpy as np

from ..errors import SimError

_HEADER_LE = b'\x00\x01\x00\x00'
# The body and joint names are the same every tick: their encoded blocks (count, strings,
# padding between them; independent of where the 4-aligned block starts) are kept, and a
# read block equal to a kept one is not decoded again (two entries each: bodies, joints).
_ENCODED_NAMES: dict[tuple[str, ...], bytes] = {}
_DECODED_NAMES: dict[bytes, tuple[str, ...]] = {}
_MAX_BLOCKS = 8


@dataclass(frozen=True)
class StateWire:
    """
    The fields of one HumanoidState, as arrays (units and frames as in the ``.msg``).

    ``body_pose`` is (N, 7): position x y z (m), orientation x y z w; ``body_twist`` (N, 6):
    linear x y z (m/s), angular x y z (rad/s).
    """

    stamp_ns: int
    frame_id: str
    tick: int
    sim_time: float
    body_names: tuple[str, ...]
    body_pose: np.ndarray
    body_twist: np.ndarray
    body_contacts: np.ndarray
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    fallen: bool
    diverged: bool
    motion_name: str
    motion_frame: int


class _Writer:

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0

    def _pad(self, align: int) -> None:
        pad = -self.size % align
        if pad:
            self.put(b'\x00' * pad)

    def put(self, data: bytes) -> None:
        self.parts.append(data)
        self.size += len(data)

    def scalar(self, fmt: str, value) -> None:
        self._pad(struct.calcsize(fmt))
        self.put(struct.pack('<' + fmt, value))

    def string(self, text: str) -> None:
        data = text.encode() + b'\x00'
        self.scalar('I', len(data))
        self.put(data)

    def header(self, stamp_ns: int, frame_id: str) -> None:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.scalar('i', sec)
        self.scalar('I', nanosec)
        self.string(frame_id)

    def strings(self, texts: Sequence[str]) -> None:
        self._pad(4)
        key = tuple(texts)
        block = _ENCODED_NAMES.get(key)
        if block is None:
            inner = _Writer()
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
        self.scalar('I', len(values))
        self.put(np.asarray(values, dtype=bool).astype(np.uint8).tobytes())

    def data(self) -> bytes:
        return b''.join(self.parts)


def _remember(cache: dict, key, value):
    if len(cache) >= _MAX_BLOCKS:
        cache.clear()
    cache[key] = value
    return value


def encode_state(state: StateWire) -> bytes:
    """Return the CDR bytes (with the encapsulation header) of ``state``."""
    w = _Writer()
    w.header(state.stamp_ns, state.frame_id)
    w.scalar('Q', int(state.tick))
    w.scalar('d', float(state.sim_time))
    w.strings(state.body_names)
    w.float64s(state.body_pose, 7)
    w.float64s(state.body_twist, 6)
    w.bools(state.body_contacts)
    w.strings(state.joint_names)
    w.float64s(state.joint_positions)
    w.float64s(state.joint_velocities)
    w.scalar('?', bool(state.fallen))
    w.scalar('?', bool(state.diverged))
    w.string(state.motion_name)
    w.scalar('I', int(state.motion_frame))
    return _HEADER_LE + w.data()


class _Reader:

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[:4] != _HEADER_LE:
            raise SimError('a message whose bytes are not little-endian plain CDR '
                           f'(header {bytes(data[:4]).hex()}); publish it from a ROS 2 node')
        self.buf = memoryview(data)[4:]
        self.pos = 0

    def stamp_ns(self) -> int:
        sec, nanosec = self.scalar('i'), self.scalar('I')
        return sec * 1_000_000_000 + nanosec

    def _align(self, size: int) -> None:
        self.pos += -self.pos % size

    def scalar(self, fmt: str):
        size = struct.calcsize(fmt)
        self._align(size)
        value = struct.unpack_from('<' + fmt, self.buf, self.pos)[0]
        self.pos += size
        return value

    def string(self) -> str:
        n = self.scalar('I')
        text = bytes(self.buf[self.pos:self.pos + n - 1]).decode()
        self.pos += n
        return text

    def strings(self) -> tuple[str, ...]:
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
        count = self.scalar('I')
        out = np.frombuffer(self.buf, dtype=np.uint8, count=count, offset=self.pos) != 0
        self.pos += count
        return out


def decode_state(data: bytes) -> StateWire:
    """Return the fields of a HumanoidState from its CDR bytes (``raw=True`` subscriptions)."""
    r = _Reader(data)
    try:
        return StateWire(
            stamp_ns=r.stamp_ns(), frame_id=r.string(), tick=r.scalar('Q'),
            sim_time=r.scalar('d'), body_names=r.strings(), body_pose=r.float64s(7),
            body_twist=r.float64s(6), body_contacts=r.bools(), joint_names=r.strings(),
            joint_positions=r.float64s(), joint_velocities=r.float64s(),
            fallen=r.scalar('?'), diverged=r.scalar('?'), motion_name=r.string(),
            motion_frame=r.scalar('I'))
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise SimError(f'a HumanoidState message is cut short or malformed ({exc}); '
                       'is the publisher of humanoid_state a simxr sim node?') from None


@dataclass(frozen=True)
class ReferenceWire:
    """The fields of one ReferencePose, as arrays (``body_pose``, ``body_twist`` as above)."""

    stamp_ns: int
    frame_id: str
    motion_name: str
    frame: int
    body_names: tuple[str, ...]
    body_pose: np.ndarray
    body_twist: np.ndarray


def encode_reference(ref: ReferenceWire) -> bytes:
    """Return the CDR bytes (with the encapsulation header) of ``ref``."""
    w = _Writer()
    w.header(ref.stamp_ns, ref.frame_id)
    w.string(ref.motion_name)
    w.scalar('I', int(ref.frame))
    w.strings(ref.body_names)
    w.float64s(ref.body_pose, 7)
    w.float64s(ref.body_twist, 6)
    return _HEADER_LE + w.data()


def decode_reference(data: bytes) -> ReferenceWire:
    """Return the fields of a ReferencePose from its CDR bytes."""
    r = _Reader(data)
    try:
        return ReferenceWire(
            stamp_ns=r.stamp_ns(), frame_id=r.string(), motion_name=r.string(),
            frame=r.scalar('I'), body_names=r.strings(), body_pose=r.float64s(7),
            body_twist=r.float64s(6))
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise SimError(f'a ReferencePose message is cut short or malformed ({exc})') from None
