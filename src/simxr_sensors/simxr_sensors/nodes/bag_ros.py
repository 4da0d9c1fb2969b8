"""
The ROS side of the bag engine, shared by the player and the recorder.

Message classes by type name, and QoS profiles to and from the engine's plain ``QosSpec``
(what a bag's metadata records), so that a replay offers what the recording saw.
"""

import importlib
from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from simxr_sensors.core.bag import QosSpec
from simxr_sensors.core.bag.qos import policy_name
from simxr_sensors.errors import MessageTypeError

#: Durations at or above this many ns are infinite in ROS (2**63-1 or 2**31-1 s).
_INFINITE_NS = 2 ** 62


def import_message_class(msgtype: str) -> Any:
    """Return the rclpy message class for 'pkg/msg/Name' by importing `pkg.msg`."""
    parts = msgtype.split('/')
    if len(parts) != 3:
        raise MessageTypeError(f'{msgtype!r} is not a message type name (pkg/msg/Name)')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError) as exc:
        raise MessageTypeError(
            f'cannot import message type {msgtype} ({exc}): build the package {parts[0]} '
            'and source its install/setup.bash, or leave the topic out') from None


def _policy(enum: Any, name: str, default: Any) -> Any:
    return getattr(enum, name.upper(), default)


def qos_to_rclpy(spec: QosSpec) -> QoSProfile:
    """Build the rclpy profile of a QosSpec (0 durations stay at the rmw default)."""
    profile = QoSProfile(
        history=_policy(HistoryPolicy, spec.history, HistoryPolicy.KEEP_LAST),
        depth=max(spec.depth, 1),
        reliability=_policy(ReliabilityPolicy, spec.reliability, ReliabilityPolicy.RELIABLE),
        durability=_policy(DurabilityPolicy, spec.durability, DurabilityPolicy.VOLATILE),
        liveliness=_policy(LivelinessPolicy, spec.liveliness, LivelinessPolicy.AUTOMATIC))
    if spec.deadline_ns:
        profile.deadline = Duration(nanoseconds=spec.deadline_ns)
    if spec.lifespan_ns:
        profile.lifespan = Duration(nanoseconds=spec.lifespan_ns)
    if spec.liveliness_lease_ns:
        profile.liveliness_lease_duration = Duration(nanoseconds=spec.liveliness_lease_ns)
    return profile


def _finite_ns(duration: Any) -> int:
    value = int(getattr(duration, 'nanoseconds', 0))
    return 0 if value <= 0 or value >= _INFINITE_NS else value


def qos_from_rclpy(profile: QoSProfile) -> QosSpec:
    """Copy an rclpy profile (e.g. a publisher's, from the graph) into a QosSpec."""
    return QosSpec(
        reliability=policy_name(profile.reliability, 'reliable'),
        durability=policy_name(profile.durability, 'volatile'),
        history=policy_name(profile.history, 'keep_last'),
        depth=int(profile.depth),
        deadline_ns=_finite_ns(profile.deadline),
        lifespan_ns=_finite_ns(profile.lifespan),
        liveliness=policy_name(profile.liveliness, 'automatic'),
        liveliness_lease_ns=_finite_ns(profile.liveliness_lease_duration))
