"""Settings of the bag player and recorder (defaults are those of `ros2 bag play/record`)."""

from dataclasses import dataclass
import math
import re
from typing import Dict, Sequence, Tuple

from simxr_sensors.errors import BagConfigError

#: Default /clock frequency when `--clock` is given without a value (as `ros2 bag play`).
DEFAULT_CLOCK_HZ = 40.0
#: Lockstep ack types read as cumulative ("n credits in all"): their `data` field counts.
CUMULATIVE_ACK_TYPES = ('std_msgs/msg/UInt64', 'std_msgs/msg/UInt32', 'std_msgs/msg/Int64',
                        'std_msgs/msg/Int32')


def parse_remaps(rules: Sequence[str]) -> Tuple[Tuple[str, str], ...]:
    """Parse `old:=new` topic remapping rules (the syntax of `ros2 bag play --remap`)."""
    pairs = []
    for rule in rules:
        old, sep, new = rule.partition(':=')
        if not sep or not old.strip() or not new.strip():
            raise BagConfigError(
                f'remap rule {rule!r} is malformed: write it as old_topic:=new_topic, '
                'e.g. /camera/image:=/replay/image')
        pairs.append((old.strip(), new.strip()))
    return tuple(pairs)


def parse_wait_subscribers(entries: Sequence[str]) -> Tuple[Tuple[str, int], ...]:
    """Parse `TOPIC=N` entries (a topic and the matched subscribers it waits for)."""
    pairs = []
    for entry in entries:
        topic, sep, count = entry.rpartition('=')
        if not sep or not topic.strip() or not count.strip().isdigit():
            raise BagConfigError(
                f'lockstep_wait_subscribers entry {entry!r} is malformed: write it as '
                'TOPIC=N, e.g. /headset/pose=2')
        pairs.append((topic.strip(), int(count)))
    return tuple(pairs)


def _check_regex(name: str, pattern: str) -> None:
    try:
        re.compile(pattern)
    except re.error as exc:
        raise BagConfigError(f'{name} {pattern!r} is not a valid regular expression: {exc}; '
                             'fix the pattern (Python re syntax)') from None


@dataclass(frozen=True)
class PlayerConfig:
    """
    How a bag is played back.

    Times are seconds. Negative `playback_duration` / `playback_until_sec` mean "no limit".
    """

    #: Bag directory (with metadata.yaml) or a single .mcap / .db3 file.
    uri: str
    #: Rate factor on the recorded timing (`--rate`); 2.0 plays twice as fast.
    rate: float = 1.0
    #: Bag time skipped from the bag's start before playing (`--start-offset`).
    start_offset: float = 0.0
    #: Bag time played from the start point, then stop (`--playback-duration`).
    playback_duration: float = -1.0
    #: Stop at this bag time, seconds since the epoch (`--playback-until-sec`).
    playback_until_sec: float = -1.0
    #: Start over at the end, forever (`--loop`).
    loop: bool = False
    #: Topics to play; empty plays all (`--topics`).
    topics: Tuple[str, ...] = ()
    #: Play only topics matching this regular expression (`--regex`); empty: no filter.
    regex: str = ''
    #: Leave out topics matching this regular expression (`--exclude-regex`).
    exclude_regex: str = ''
    #: Leave out these topics (`--exclude-topics`).
    exclude_topics: Tuple[str, ...] = ()
    #: (recorded, published) topic name pairs (`--remap old:=new`).
    remap: Tuple[Tuple[str, str], ...] = ()
    #: /clock publication frequency in Hz; 0 publishes no /clock (`--clock [Hz]`).
    clock_hz: float = 0.0
    #: Start paused; resume or play_next through the services (`--start-paused`).
    start_paused: bool = False
    #: Messages read ahead of playback in a reader thread (`--read-ahead-queue-size`).
    read_ahead_queue_size: int = 1000
    #: Wall seconds to wait before playing (`--delay`).
    delay: float = 0.0
    #: Lockstep: ignore timing; each credit (ack message or play_next) releases messages.
    lockstep: bool = False
    #: Topic whose messages (of `lockstep_ack_type`) grant credits.
    lockstep_ack_topic: str = '~/ack'
    #: Message type of the ack topic. Any type grants one credit per message, its content
    #: ignored, except an integer one (`CUMULATIVE_ACK_TYPES`): its `data` is the number of
    #: credits granted in all since the start, so a repeated ack grants nothing.
    lockstep_ack_type: str = 'std_msgs/msg/Empty'
    #: If set, one credit releases every message up to and including the next one on this
    #: (recorded) topic, e.g. a pose topic for one credit per frame; empty: one per message.
    lockstep_pace_topic: str = ''
    #: Lockstep: no message leaves before every played topic matching this regular expression
    #: has a matched subscriber (frames published before a reader matched are lost to it);
    #: credits granted meanwhile are kept. Empty: no wait.
    lockstep_wait_regex: str = ''
    #: Lockstep: (recorded topic, count) pairs that hold the replay until the topic has at
    #: least ``count`` matched subscribers, for a topic that several nodes read (the headset
    #: pose: the ingestion and the evaluation); given as ``TOPIC=N`` entries on the command
    #: line and as parameters. A topic here waits whether or not the regex matches it.
    lockstep_wait_subscribers: Tuple[Tuple[str, int], ...] = ()
    #: Wall seconds to wait, at the end, for reliable subscribers to acknowledge messages.
    wait_for_acked_timeout: float = 1.0

    def __post_init__(self) -> None:
        """Check the ranges; raise BagConfigError saying which setting to fix."""
        if not self.uri:
            raise BagConfigError('no bag given: set the bag path (parameter uri / positional '
                                 'argument of `simxr bag play`)')
        if not (self.rate > 0.0 and math.isfinite(self.rate)):
            raise BagConfigError(f'rate {self.rate} must be a finite number > 0 (1.0 plays at '
                                 'recorded speed; use lockstep for "as fast as consumed")')
        if self.start_offset < 0.0:
            raise BagConfigError(f'start_offset {self.start_offset} must be >= 0 s')
        if self.clock_hz < 0.0:
            raise BagConfigError(f'clock frequency {self.clock_hz} must be >= 0 Hz (0: off)')
        if self.delay < 0.0:
            raise BagConfigError(f'delay {self.delay} must be >= 0 s')
        if self.read_ahead_queue_size < 1:
            raise BagConfigError(
                f'read_ahead_queue_size {self.read_ahead_queue_size} must be >= 1')
        if self.lockstep and not self.lockstep_ack_topic:
            raise BagConfigError('lockstep needs lockstep_ack_topic (e.g. ~/ack); credits '
                                 'can also come from the play_next service')
        _check_regex('regex', self.regex)
        _check_regex('exclude_regex', self.exclude_regex)
        _check_regex('lockstep_wait_regex', self.lockstep_wait_regex)
        bad = [(t, n) for t, n in self.lockstep_wait_subscribers if not t or n < 1]
        if bad:
            raise BagConfigError(f'lockstep_wait_subscribers {bad}: each entry needs a topic '
                                 'and a count >= 1 (TOPIC=N)')

    def subscribers_needed(self, topics: Sequence[str]) -> Dict[str, int]:
        """Return the matched subscribers each of ``topics`` waits for in lockstep (0: none)."""
        counts = dict(self.lockstep_wait_subscribers)
        pattern = self.lockstep_wait_regex
        needed = {t: counts.get(t, 1 if pattern and re.search(pattern, t) else 0)
                  for t in topics}
        return {t: n for t, n in needed.items() if n > 0}

    @property
    def start_offset_ns(self) -> int:
        """Start offset in nanoseconds."""
        return int(round(self.start_offset * 1e9))


@dataclass(frozen=True)
class RecorderConfig:
    """What is recorded, where, and how often the file is flushed."""

    #: Output bag directory (must not exist); empty: rosbag2_YYYY_MM_DD-HH_MM_SS.
    output: str = ''
    #: Topics to record (waited for until they appear).
    topics: Tuple[str, ...] = ()
    #: Record every topic of the graph (`--all`); re-scanned every polling_interval.
    all_topics: bool = False
    #: Record topics matching this regular expression (`--regex`).
    regex: str = ''
    #: Leave out topics matching this regular expression (`--exclude-regex`).
    exclude_regex: str = ''
    #: Also record hidden topics (a path element starting with `_`).
    include_hidden_topics: bool = False
    #: Graph re-scan period in milliseconds (`--polling-interval`).
    polling_interval_ms: int = 100
    #: Wall seconds between forced chunk writes (what a SIGKILL may lose at most).
    flush_interval: float = 1.0
    #: Chunk size in bytes that triggers a write (rosbags writes at 1 MiB).
    chunk_size: int = 2 ** 20
    #: Subscription queue depth (keep last); rosbag2 uses 10, which drops bursts.
    queue_depth: int = 1000

    def __post_init__(self) -> None:
        """Check the settings; raise BagConfigError saying which setting to fix."""
        if not (self.topics or self.all_topics or self.regex):
            raise BagConfigError('nothing to record: give topics, --all, or --regex')
        if self.polling_interval_ms <= 0:
            raise BagConfigError(f'polling_interval {self.polling_interval_ms} ms must be > 0')
        if self.flush_interval <= 0.0:
            raise BagConfigError(f'flush_interval {self.flush_interval} s must be > 0')
        if self.queue_depth < 1:
            raise BagConfigError(f'queue_depth {self.queue_depth} must be >= 1')
        if self.chunk_size < 1024:
            raise BagConfigError(f'chunk_size {self.chunk_size} must be >= 1024 bytes')
        _check_regex('regex', self.regex)
        _check_regex('exclude_regex', self.exclude_regex)
