"""
QoS profiles as bags record them, and the choice of QoS to offer or request.

`QosSpec` is a ROS-free copy of the parts of a QoS profile that bags store. The rules for
choosing a profile follow rosbag2: the player offers the recorded profile when all recorded
publishers agree on it and the rmw default (reliable, volatile, keep last 10) otherwise; the
recorder requests best effort if any publisher offers best effort, and transient local only
when all do (with a deeper queue than rosbag2's 10, so that bursts are not dropped).
"""

from dataclasses import dataclass
from typing import Sequence

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)

#: Durations at or above this many seconds count as infinite (ROS writes 2**31-1 or 2**63 ns).
INFINITE_SEC = 2147483647
#: History depth rosbag2 uses for what it offers and requests (the rmw default).
DEFAULT_DEPTH = 10


@dataclass(frozen=True)
class QosSpec:
    """One QoS profile; durations in nanoseconds, 0 means infinite/unset."""

    reliability: str = 'reliable'
    durability: str = 'volatile'
    history: str = 'keep_last'
    depth: int = DEFAULT_DEPTH
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = 'automatic'
    liveliness_lease_ns: int = 0


def _time_ns(value: QosTime) -> int:
    if value.sec >= INFINITE_SEC or value.sec < 0:
        return 0
    return value.sec * 1_000_000_000 + value.nsec


def _time(value_ns: int) -> QosTime:
    if value_ns <= 0:
        return QosTime(0, 0)
    return QosTime(value_ns // 1_000_000_000, value_ns % 1_000_000_000)


def policy_name(value: object, default: str) -> str:
    """Return a QoS policy enum's name in lower case; unknown or system default: ``default``."""
    name = getattr(value, 'name', '').lower()
    return default if name in ('', 'unknown', 'system_default') else name


def from_rosbags(qos: Qos) -> QosSpec:
    """Convert a profile read by rosbags; unknown or system-default fields get ROS defaults."""
    return QosSpec(
        reliability=policy_name(qos.reliability, 'reliable'),
        durability=policy_name(qos.durability, 'volatile'),
        history=policy_name(qos.history, 'keep_last'),
        depth=int(qos.depth),
        deadline_ns=_time_ns(qos.deadline),
        lifespan_ns=_time_ns(qos.lifespan),
        liveliness=policy_name(qos.liveliness, 'automatic'),
        liveliness_lease_ns=_time_ns(qos.liveliness_lease_duration),
    )


def to_rosbags(spec: QosSpec) -> Qos:
    """Convert to the profile type rosbags writes into metadata."""
    return Qos(
        QosHistory[spec.history.upper()],
        spec.depth,
        QosReliability[spec.reliability.upper()],
        QosDurability[spec.durability.upper()],
        _time(spec.deadline_ns),
        _time(spec.lifespan_ns),
        QosLiveliness[spec.liveliness.upper()],
        _time(spec.liveliness_lease_ns),
        False,
    )


def adapt_offer(recorded: Sequence[QosSpec]) -> QosSpec:
    """Return the QoS the player offers for a topic recorded with these publisher profiles."""
    if not recorded:
        return QosSpec()
    first = recorded[0]
    same = all((q.reliability, q.durability, q.deadline_ns, q.lifespan_ns, q.liveliness,
                q.liveliness_lease_ns) == (first.reliability, first.durability,
                                           first.deadline_ns, first.lifespan_ns,
                                           first.liveliness, first.liveliness_lease_ns)
               for q in recorded)
    if not same:
        return QosSpec()
    return QosSpec(first.reliability, first.durability, 'keep_last', DEFAULT_DEPTH,
                   first.deadline_ns, first.lifespan_ns, first.liveliness,
                   first.liveliness_lease_ns)


def adapt_request(offered: Sequence[QosSpec], depth: int = DEFAULT_DEPTH) -> QosSpec:
    """Return the QoS the recorder requests so that it matches every offering publisher."""
    if not offered:
        return QosSpec(depth=depth)
    reliable = all(q.reliability == 'reliable' for q in offered)
    latched = all(q.durability == 'transient_local' for q in offered)
    return QosSpec(reliability='reliable' if reliable else 'best_effort',
                   durability='transient_local' if latched else 'volatile', depth=depth)
