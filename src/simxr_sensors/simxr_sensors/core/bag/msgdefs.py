"""Message definitions: the Jazzy typestore plus custom types from bags or .msg files."""

import os
from pathlib import Path
from typing import Dict, Iterable, Iterator, List, Optional, Sequence, Tuple

from rosbags.interfaces import Connection, MessageDefinitionFormat, Nodetype
from rosbags.typesys import (get_types_from_idl, get_types_from_msg, get_typestore, Stores,
                             TypesysError)
from rosbags.typesys.store import Typestore

from simxr_sensors.errors import MessageTypeError


def jazzy_typestore() -> Typestore:
    """Return a fresh typestore with every standard ROS 2 Jazzy message type."""
    return get_typestore(Stores.ROS2_JAZZY)


def register_definition(store: Typestore, msgtype: str, fmt: str, text: str) -> None:
    """
    Register `msgtype` (and the types its definition embeds) from definition text.

    `fmt` is 'ros2msg' (the concatenated .msg text bags store) or 'ros2idl'.
    """
    try:
        types = get_types_from_idl(text) if fmt == 'ros2idl' else get_types_from_msg(
            text, msgtype)
        store.register(types)
    except (TypesysError, ValueError, KeyError, SyntaxError) as exc:
        raise MessageTypeError(
            f'cannot register message type {msgtype} from its {fmt} definition: {exc}; '
            'the bag or .msg file holds a malformed definition') from None


def typestore_for_connections(connections: Iterable[Connection]) -> Typestore:
    """Return the Jazzy typestore plus every type a bag defines that Jazzy does not have."""
    store = jazzy_typestore()
    for conn in connections:
        if conn.msgtype in store.types or not conn.msgdef.data:
            continue
        fmt = 'ros2idl' if conn.msgdef.format == MessageDefinitionFormat.IDL else 'ros2msg'
        register_definition(store, conn.msgtype, fmt, conn.msgdef.data)
    return store


def _referenced(field_type: Tuple) -> Iterator[str]:
    kind, detail = field_type
    if kind == Nodetype.NAME:
        yield detail
    elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        yield from _referenced(detail[0])


def ament_prefixes(env: Optional[Dict[str, str]] = None) -> List[Path]:
    """Return the install prefixes of AMENT_PREFIX_PATH (of `env`, or of this process)."""
    value = (os.environ if env is None else env).get('AMENT_PREFIX_PATH', '')
    return [Path(p) for p in value.split(os.pathsep) if p]


def find_msg_file(msgtype: str, prefixes: Sequence[Path]) -> Path:
    """Find `<prefix>/share/<pkg>/msg/<Name>.msg` for `pkg/msg/Name`."""
    parts = msgtype.split('/')
    if len(parts) != 3 or parts[1] != 'msg':
        raise MessageTypeError(f'{msgtype!r} is not a message type name (pkg/msg/Name)')
    for prefix in prefixes:
        path = prefix / 'share' / parts[0] / 'msg' / f'{parts[2]}.msg'
        if path.is_file():
            return path
    raise MessageTypeError(
        f'message type {msgtype} is neither a standard Jazzy type nor found as '
        f'share/{parts[0]}/msg/{parts[2]}.msg under AMENT_PREFIX_PATH '
        f'({os.pathsep.join(str(p) for p in prefixes) or "empty"}): build the package '
        f'{parts[0]} and source its install/setup.bash')


def ensure_type(store: Typestore, msgtype: str, prefixes: Sequence[Path]) -> None:
    """Register `msgtype` and the custom types it uses from .msg files, if not known yet."""
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in store.types:
            continue
        path = find_msg_file(name, prefixes)
        types = get_types_from_msg(path.read_text(encoding='utf-8'), name)
        missing = [ref for _, fields in types.values() for _, ftype in fields
                   for ref in _referenced(ftype) if ref not in store.types and ref != name]
        unresolved = [ref for ref in missing if ref not in pending]
        if unresolved:
            pending.append(name)
            pending.extend(unresolved)
            continue
        try:
            store.register(types)
        except TypesysError as exc:
            raise MessageTypeError(f'cannot register {name} from {path}: {exc}') from None


def definition_and_hash(store: Typestore, msgtype: str,
                        prefixes: Sequence[Path] = ()) -> Tuple[str, str]:
    """Return the MCAP schema text (ros2msg) and the RIHS01 hash of `msgtype`."""
    ensure_type(store, msgtype, prefixes)
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return msgdef, store.hash_rihs01(msgtype)
