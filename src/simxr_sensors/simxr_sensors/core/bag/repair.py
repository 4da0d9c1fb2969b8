"""
Rebuild a readable bag from an MCAP file cut short (SIGKILL, power loss).

The MCAP file is read front to back with the mcap library's stream reader, which needs no
summary or index; reading stops at the first incomplete record. Every message of every
complete chunk is rewritten into a new, indexed MCAP file and metadata.yaml is regenerated.
"""

from dataclasses import dataclass
from pathlib import Path
import shutil
import tempfile
from typing import BinaryIO, Dict, Iterator, Optional, Tuple

from mcap.exceptions import InvalidMagic
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import Connection
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys.store import Typestore

from simxr_sensors.core.bag.msgdefs import jazzy_typestore, register_definition
from simxr_sensors.core.bag.source import BagSource
from simxr_sensors.core.bag.writer import JAZZY_METADATA_VERSION, set_ros_distro
from simxr_sensors.errors import BagCorruptError, BagError, BagNotFoundError

#: RIHS01 placeholder when a custom type's hash can be neither read nor computed.
_UNKNOWN_HASH = 'RIHS01_' + '0' * 64


@dataclass(frozen=True)
class RepairReport:
    """What a repair recovered."""

    bag: Path
    messages: int
    topics: Dict[str, int]
    #: True when the file ended before the MCAP footer (it was cut short).
    truncated: bool
    #: Why reading stopped, when truncated.
    reason: str
    #: Where the original file was kept (None when not kept).
    backup: Optional[Path]


def stream_records(bio: BinaryIO) -> Iterator[object]:
    """
    Yield MCAP records in file order; stop silently at a truncated or damaged tail.

    Raises BagCorruptError when the file does not start like an MCAP file.
    """
    try:
        yield from StreamReader(bio, skip_magic=False).records
    except InvalidMagic as exc:
        raise BagCorruptError(f'{getattr(bio, "name", "file")} is not an MCAP file ({exc}); '
                              'repair handles MCAP bags only') from None
    except Exception:  # noqa: B902 - any decode error means the tail is damaged
        return


def count_messages(mcap_path: Path) -> int:
    """Count the messages of complete chunks of an MCAP file, even one still being written."""
    with open(mcap_path, 'rb') as bio:
        return sum(isinstance(r, Message) for r in stream_records(bio))


def find_mcap(path: Path) -> Tuple[Path, Path]:
    """Return (bag directory, its single .mcap file) for a bag directory or an .mcap path."""
    path = Path(path)
    if path.is_file():
        return path.parent, path
    if not path.is_dir():
        raise BagNotFoundError(f'{path} does not exist: give the bag directory or its .mcap')
    files = sorted(path.glob('*.mcap'))
    if len(files) != 1:
        raise BagNotFoundError(
            f'{path} holds {len(files)} .mcap files ({[f.name for f in files]}); repair '
            'needs exactly one: pass the .mcap file to repair')
    return path, files[0]


def _is_readable(bag_dir: Path) -> bool:
    if not (bag_dir / 'metadata.yaml').exists():
        return False
    try:
        with BagSource(str(bag_dir)) as source:
            for _ in source.messages(list(source.topics)):
                pass
        return True
    except BagError:
        return False


class _Rewriter:
    """Adds connections on first use of a channel and copies messages."""

    def __init__(self, writer: Writer, store: Typestore) -> None:
        self.writer = writer
        self.store = store
        self.schemas: Dict[int, Schema] = {}
        self.channels: Dict[int, Channel] = {}
        self.conns: Dict[int, Connection] = {}

    def connection(self, channel_id: int) -> Connection:
        if channel_id in self.conns:
            return self.conns[channel_id]
        channel = self.channels[channel_id]
        schema = self.schemas[channel.schema_id]
        text = schema.data.decode('utf-8')
        if schema.name not in self.store.types:
            register_definition(self.store, schema.name, schema.encoding, text)
        digest = channel.metadata.get('topic_type_hash', '')
        if not digest:
            try:
                digest = self.store.hash_rihs01(schema.name)
            except (KeyError, ValueError):
                digest = _UNKNOWN_HASH
        qos = parse_qos(channel.metadata.get('offered_qos_profiles', ''))
        self.conns[channel_id] = self.writer.add_connection(
            channel.topic, schema.name, msgdef=text, rihs01=digest,
            serialization_format=channel.message_encoding, offered_qos_profiles=qos)
        return self.conns[channel_id]


def repair_bag(path: Path, keep_backup: bool = True, force: bool = False) -> RepairReport:
    """
    Rewrite the bag at `path` into a valid, indexed MCAP bag with metadata.yaml.

    The original file is kept as `<name>.mcap.truncated` when `keep_backup`. A bag that is
    already readable is left alone unless `force`.
    """
    bag_dir, mcap_path = find_mcap(path)
    if not force and _is_readable(bag_dir):
        raise BagError(f'bag {bag_dir} is readable: nothing to repair (use --force to '
                       'rewrite it anyway)')
    tmp_root = Path(tempfile.mkdtemp(prefix='.repair-', dir=bag_dir))
    try:
        out = tmp_root / mcap_path.stem
        writer = Writer(out, version=JAZZY_METADATA_VERSION, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        rewriter = _Rewriter(writer, jazzy_typestore())
        counts: Dict[str, int] = {}
        complete = False
        with open(mcap_path, 'rb') as bio:
            for record in stream_records(bio):
                if isinstance(record, Schema):
                    rewriter.schemas[record.id] = record
                elif isinstance(record, Channel):
                    rewriter.channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in rewriter.channels:
                    conn = rewriter.connection(record.channel_id)
                    writer.write(conn, record.log_time, record.data)
                    counts[conn.topic] = counts.get(conn.topic, 0) + 1
                elif isinstance(record, Footer):
                    complete = True
        writer.close()
        set_ros_distro(out)
        backup = None
        if keep_backup:
            backup = mcap_path.with_name(mcap_path.name + '.truncated')
            mcap_path.replace(backup)
        shutil.move(str(out / f'{out.name}.mcap'), str(mcap_path))
        shutil.move(str(out / 'metadata.yaml'), str(bag_dir / 'metadata.yaml'))
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    return RepairReport(bag_dir, sum(counts.values()), counts, not complete,
                        '' if complete else 'file ends before the MCAP footer', backup)
