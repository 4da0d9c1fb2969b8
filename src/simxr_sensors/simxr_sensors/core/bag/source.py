"""Read a rosbag2 bag (MCAP or sqlite3) through rosbags, with errors that say what to do."""

from dataclasses import dataclass
from pathlib import Path
import re
import struct
from typing import Dict, Iterator, List, Optional, Sequence, Tuple

from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys.store import Typestore

from simxr_sensors.core.bag.msgdefs import typestore_for_connections
from simxr_sensors.core.bag.qos import from_rosbags, QosSpec
from simxr_sensors.errors import BagCorruptError, BagNotFoundError, BagTopicError

#: One recorded message: (topic, receive time in ns, CDR bytes).
BagMessage = Tuple[str, int, bytes]
#: What every complete MCAP file starts and ends with.
MCAP_MAGIC = b'\x89MCAP0\r\n'
#: What rosbags' readers raise on damaged storage files.
_READ_ERRORS = (ReaderError, OSError, ValueError, KeyError, AssertionError, TypeError,
                IndexError, struct.error)


@dataclass(frozen=True)
class TopicMeta:
    """What a bag knows about one topic."""

    name: str
    msgtype: str
    count: int
    serialization_format: str
    qos: Tuple[QosSpec, ...]


def _hint(path: Path) -> str:
    return (f'check the path, or if the recording was killed run `simxr bag repair {path}` '
            'to rebuild metadata.yaml and the MCAP index')


def truncated_mcap(path: Path) -> Optional[Tuple[Path, int]]:
    """Return (file, size) of the first .mcap file of a bag that lacks the closing magic."""
    files = [path] if path.is_file() else sorted(path.glob('*.mcap'))
    for file in files:
        if file.suffix != '.mcap':
            continue
        with file.open('rb') as bio:
            size = bio.seek(0, 2)
            if size >= 2 * len(MCAP_MAGIC):
                bio.seek(-len(MCAP_MAGIC), 2)
                if bio.read() == MCAP_MAGIC:
                    continue
        return file, size
    return None


class BagSource:
    """An open bag: metadata, topic table and time-ordered raw messages."""

    def __init__(self, path: str) -> None:
        """Open the bag at `path` (a bag directory or a single .mcap/.db3 file)."""
        self.path = Path(path)
        if not self.path.exists():
            raise BagNotFoundError(f'bag {self.path} does not exist: give the bag directory '
                                   '(holding metadata.yaml) or a .mcap/.db3 file')
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except FileNotFoundError:
            raise BagCorruptError(f'bag {self.path} has no metadata.yaml; '
                                  + _hint(self.path)) from None
        except _READ_ERRORS as exc:
            cut = truncated_mcap(self.path)
            if cut is not None:
                raise BagCorruptError(
                    f'cannot open bag {self.path}: its MCAP file {cut[0].name} is truncated '
                    f'({cut[1]} bytes, no MCAP footer: a copy cut short, a full disk or a '
                    f'killed recording); run `simxr bag repair {self.path}` to keep every '
                    'complete chunk, or copy the bag again') from None
            raise BagCorruptError(f'cannot open bag {self.path}: {exc or type(exc).__name__}; '
                                  + _hint(self.path)) from None
        self._connections: Dict[str, List[Connection]] = {}
        for conn in self._reader.connections:
            self._connections.setdefault(conn.topic, []).append(conn)
        self._typestore: Optional[Typestore] = None

    @property
    def start_ns(self) -> int:
        """Time of the first message (ns since the epoch; 0 for an empty bag)."""
        return self._reader.start_time if self._reader.message_count else 0

    @property
    def end_ns(self) -> int:
        """Time of the last message (ns since the epoch)."""
        return self._reader.end_time - 1 if self._reader.message_count else 0

    @property
    def message_count(self) -> int:
        """Return the number of messages over all topics."""
        return self._reader.message_count

    @property
    def ros_distro(self) -> str:
        """ROS distribution written in the metadata ('' when unknown)."""
        return self._reader.ros_distro or ''

    @property
    def storage_id(self) -> str:
        """Storage plugin name, 'mcap' or 'sqlite3'."""
        files = self.files
        return 'sqlite3' if files and files[0].suffix == '.db3' else 'mcap'

    @property
    def files(self) -> List[Path]:
        """Storage files of the bag."""
        if self.path.is_file():
            return [self.path]
        return sorted(p for p in self.path.iterdir() if p.suffix in ('.mcap', '.db3'))

    @property
    def topics(self) -> Dict[str, TopicMeta]:
        """Topic table, by topic name."""
        table = {}
        for name, conns in self._connections.items():
            qos: List[QosSpec] = []
            fmt = 'cdr'
            for conn in conns:
                if isinstance(conn.ext, ConnectionExtRosbag2):
                    qos.extend(from_rosbags(q) for q in conn.ext.offered_qos_profiles)
                    fmt = conn.ext.serialization_format
            table[name] = TopicMeta(name, conns[0].msgtype, sum(c.msgcount for c in conns),
                                    fmt, tuple(qos))
        return table

    @property
    def typestore(self) -> Typestore:
        """Jazzy typestore plus the bag's own custom types (built on first use)."""
        if self._typestore is None:
            self._typestore = typestore_for_connections(self._reader.connections)
        return self._typestore

    def select(self, topics: Sequence[str] = (), regex: str = '', exclude_regex: str = '',
               exclude_topics: Sequence[str] = ()) -> Tuple[List[str], List[str]]:
        """
        Return (topics to play, requested topics the bag lacks), like ros2 bag play's filters.

        Raises BagTopicError when nothing is left to play.
        """
        names = sorted(self._connections)
        missing = [t for t in topics if t not in self._connections]
        if topics or regex:
            chosen = [n for n in names
                      if n in topics or (regex and re.search(regex, n))]
        else:
            chosen = names
        chosen = [n for n in chosen if n not in exclude_topics
                  and not (exclude_regex and re.search(exclude_regex, n))]
        if not chosen:
            raise BagTopicError(
                f'no topic of bag {self.path} is selected (asked for {list(topics) or "all"}'
                f'{", regex " + repr(regex) if regex else ""}); the bag has {names}')
        return chosen, missing

    def messages(self, topics: Sequence[str], start_ns: Optional[int] = None,
                 stop_ns: Optional[int] = None) -> Iterator[BagMessage]:
        """Yield (topic, t_ns, data) of `topics` in time order, start <= t < stop."""
        conns = [c for t in topics for c in self._connections.get(t, [])]
        if not conns:
            return
        try:
            for conn, stamp, data in self._reader.messages(conns, start_ns, stop_ns):
                yield conn.topic, stamp, bytes(data)
        except Exception as exc:  # noqa: B902 - rosbags and its codecs raise many kinds
            raise BagCorruptError(f'reading bag {self.path} failed ({type(exc).__name__}: '
                                  f'{exc}); the storage file is damaged: '
                                  + _hint(self.path)) from None

    def close(self) -> None:
        """Close the storage files."""
        if self._reader.is_open:
            self._reader.close()

    def __enter__(self) -> 'BagSource':
        """Return self; the bag is already open."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag."""
        self.close()
