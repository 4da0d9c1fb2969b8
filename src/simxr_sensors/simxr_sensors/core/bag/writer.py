"""
Incremental MCAP bag writer (rosbag2 metadata version 9, as ROS 2 Jazzy writes).

Messages go into MCAP chunks; a chunk is written to the file when it reaches `chunk_size`
or when `flush()` is called (the recorder calls it periodically), so a recorder killed with
SIGKILL loses at most the unflushed chunk: `simxr bag repair` recovers the rest.

Chunks can be compressed (`compression`): 'zstd' is rosbags' MCAP storage compression (what
rosbag2's `zstd_*` storage presets write), 'lz4' the other codec MCAP readers must support.
Either way the compression lives inside the MCAP file (metadata.yaml says no rosbag2 file or
message compression), and every MCAP reader, rosbags' and the mcap library's, reads it.
"""

from pathlib import Path
import threading
from typing import Dict, Optional, Sequence, Tuple

from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError
from rosbags.typesys.store import Typestore

from simxr_sensors.core.bag.msgdefs import definition_and_hash, jazzy_typestore
from simxr_sensors.core.bag.qos import QosSpec, to_rosbags
from simxr_sensors.errors import BagError, MessageTypeError

#: rosbag2 metadata version of ROS 2 Jazzy (offered_qos_profiles as a YAML list).
JAZZY_METADATA_VERSION = 9
#: What metadata.yaml says in ros_distro (rosbags itself writes 'rosbags').
ROS_DISTRO = 'jazzy'
#: MCAP chunk compressions the writer offers.
CHUNK_COMPRESSIONS = ('none', 'zstd', 'lz4')


def set_ros_distro(bag_dir: Path, distro: str = ROS_DISTRO) -> None:
    """Rewrite the ros_distro field of a bag's metadata.yaml."""
    meta = bag_dir / 'metadata.yaml'
    text = meta.read_text(encoding='utf-8')
    meta.write_text(text.replace('ros_distro: rosbags', f'ros_distro: {distro}'),
                    encoding='utf-8')


class BagWriter:
    """Thread-safe writer of one MCAP bag directory; `close()` writes metadata.yaml."""

    def __init__(self, path: Path, chunk_size: int = 2 ** 20,
                 typestore: Optional[Typestore] = None,
                 prefixes: Sequence[Path] = (), compression: str = 'none') -> None:
        """Create the bag directory `path` (it must not exist yet); see CHUNK_COMPRESSIONS."""
        if compression not in CHUNK_COMPRESSIONS:
            raise BagError(f'unknown MCAP chunk compression {compression!r}; choose one of '
                           f'{", ".join(CHUNK_COMPRESSIONS)}')
        self.path = Path(path)
        self.compression = compression
        self._chunk_size = chunk_size
        self._typestore = typestore or jazzy_typestore()
        self._prefixes = list(prefixes)
        self._lock = threading.Lock()
        self._connections: Dict[str, Connection] = {}
        self._writer = Writer(self.path, version=JAZZY_METADATA_VERSION,
                              storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        try:
            self._writer.open()
        except WriterError as exc:
            raise BagError(f'cannot create bag {self.path}: {exc}; choose another output '
                           'path (the recorder never overwrites a bag)') from None
        if compression == 'lz4':  # rosbags' MCAP storage compresses chunks with one callable
            import lz4.frame
            self._writer.storage.compression = 'lz4'
            self._writer.storage.compressor = lz4.frame.compress
        self._closed = False

    @property
    def storage_file(self) -> Path:
        """Return the .mcap file being written."""
        return self.path / f'{self.path.name}.mcap'

    @property
    def counts(self) -> Dict[str, int]:
        """Messages written per topic."""
        with self._lock:
            return {t: self._writer.counts[c.id] for t, c in self._connections.items()}

    @property
    def topics(self) -> Tuple[str, ...]:
        """Topics added so far."""
        with self._lock:
            return tuple(self._connections)

    def add_topic(self, topic: str, msgtype: str, offered: Sequence[QosSpec] = (),
                  type_hash: str = '') -> None:
        """Add a topic of `msgtype` with the QoS profiles its publishers offer."""
        with self._lock:
            if topic in self._connections:
                return
            try:
                msgdef, rihs01 = definition_and_hash(self._typestore, msgtype, self._prefixes)
            except (KeyError, ValueError) as exc:
                raise MessageTypeError(f'no definition for {msgtype} of topic {topic}: {exc}; '
                                       'source the install space that provides it') from None
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, msgdef=msgdef, rihs01=type_hash or rihs01,
                offered_qos_profiles=[to_rosbags(q) for q in offered])

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        """Write one serialized message received at `stamp_ns`."""
        with self._lock:
            if self._closed:
                return
            self._writer.write(self._connections[topic], stamp_ns, data)
            storage = self._writer.storage
            if storage is not None and storage.chunk.bio.tell() >= self._chunk_size:
                self._flush_locked()

    def _flush_locked(self) -> None:
        storage = self._writer.storage
        if storage is None or not storage.chunk.msgs:
            return
        storage.close_chunk()
        storage.bio.flush()

    def flush(self) -> None:
        """Write the pending chunk to the file now (what survives a SIGKILL)."""
        with self._lock:
            if not self._closed:
                self._flush_locked()

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml; safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.close()
            set_ros_distro(self.path)
