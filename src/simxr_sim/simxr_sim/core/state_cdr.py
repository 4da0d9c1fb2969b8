"""
``simxr_msgs/HumanoidState`` and ``ReferencePose`` on the wire, written and read with numpy.

rclpy turns the 24 nested ``geometry_msgs/Pose`` and ``Twist`` of a state into Python objects
one field at a time, both ways: ~3 ms of the sim node's CPU a tick to publish and ~0.9 ms a
subscriber to take (issue 13's live budget). The bytes are simple: the poses and twists are
runs of float64 back to back, so they are written and read here as arrays, and the nodes
publish and subscribe the bytes (rclpy's ``publish(bytes)`` and ``raw=True``). The message
type and its bytes do not change: any ROS 2 node, bag or tool reads them as before.

The layout is plain CDR, written and read by ``simxr_ros.core.cdr``. Quaternions stay in the
message's x y z w order here; ``simxr_sim.nodes.convert`` flips them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from simxr_ros.core.cdr import CdrReader, CdrWriter, HEADER_LE, READ_ERRORS
from simxr_ros.errors import CdrError

from ..errors import SimError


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


def encode_state(state: StateWire) -> bytes:
    """Return the CDR bytes (with the encapsulation header) of ``state``."""
    w = CdrWriter()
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
    return HEADER_LE + w.data()


def _reader(data: bytes) -> CdrReader:
    try:
        return CdrReader(data)
    except CdrError as exc:
        raise SimError(str(exc)) from None


def decode_state(data: bytes) -> StateWire:
    """Return the fields of a HumanoidState from its CDR bytes (``raw=True`` subscriptions)."""
    r = _reader(data)
    try:
        return StateWire(
            stamp_ns=r.stamp_ns(), frame_id=r.string(), tick=r.scalar('Q'),
            sim_time=r.scalar('d'), body_names=r.strings(), body_pose=r.float64s(7),
            body_twist=r.float64s(6), body_contacts=r.bools(), joint_names=r.strings(),
            joint_positions=r.float64s(), joint_velocities=r.float64s(),
            fallen=r.scalar('?'), diverged=r.scalar('?'), motion_name=r.string(),
            motion_frame=r.scalar('I'))
    except READ_ERRORS as exc:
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
    w = CdrWriter()
    w.header(ref.stamp_ns, ref.frame_id)
    w.string(ref.motion_name)
    w.scalar('I', int(ref.frame))
    w.strings(ref.body_names)
    w.float64s(ref.body_pose, 7)
    w.float64s(ref.body_twist, 6)
    return HEADER_LE + w.data()


def decode_reference(data: bytes) -> ReferenceWire:
    """Return the fields of a ReferencePose from its CDR bytes."""
    r = _reader(data)
    try:
        return ReferenceWire(
            stamp_ns=r.stamp_ns(), frame_id=r.string(), motion_name=r.string(),
            frame=r.scalar('I'), body_names=r.strings(), body_pose=r.float64s(7),
            body_twist=r.float64s(6))
    except READ_ERRORS as exc:
        raise SimError(f'a ReferencePose message is cut short or malformed ({exc})') from None
