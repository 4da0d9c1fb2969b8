"""
Fixtures of the simxr_sensors tests: small bags written with rosbags.

ROS fixtures (ros_domain, ros_context, spinner, processes, wait_for) come from the
repository's conftest.py.
"""

from pathlib import Path
from types import SimpleNamespace
from typing import List, Tuple

import pytest
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_types_from_msg, get_typestore, Stores

#: Bag start time (ns since the epoch) of every test bag.
T0 = 1_700_000_000_000_000_000
MS = 1_000_000
CUSTOM_TYPE = 'simxr_test_msgs/msg/Blob'
CUSTOM_MSG = 'std_msgs/Header header\nfloat32[] values\nuint8 kind\n'

Message = Tuple[str, int, bytes]


def _qos(reliability: QosReliability, durability: QosDurability) -> Qos:
    infinite = QosTime(9223372036, 854775807)
    return Qos(QosHistory.UNKNOWN, 0, reliability, durability, infinite, infinite,
               QosLiveliness.AUTOMATIC, infinite, False)


def write_test_bag(path: Path, storage: str = 'mcap', n_a: int = 10, gap_a_ms: int = 50,
                   n_b: int = 5, custom: bool = True) -> List[Message]:
    """
    Write a bag and return its messages in time order.

    /a std_msgs/String every gap_a_ms from T0 (reliable), /b geometry_msgs/PoseStamped
    every 100 ms from T0 + 25 ms (best effort), /c a custom type (3 messages).
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(CUSTOM_MSG, CUSTOM_TYPE))
    string_t = store.types['std_msgs/msg/String']
    pose_t = store.types['geometry_msgs/msg/PoseStamped']
    header_t = store.types['std_msgs/msg/Header']
    time_t = store.types['builtin_interfaces/msg/Time']
    point_t = store.types['geometry_msgs/msg/Point']
    quat_t = store.types['geometry_msgs/msg/Quaternion']
    pose = store.types['geometry_msgs/msg/Pose']
    blob_t = store.types[CUSTOM_TYPE]
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    messages: List[Message] = []
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        reliable = _qos(QosReliability.RELIABLE, QosDurability.VOLATILE)
        best_effort = _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE)
        conn_a = writer.add_connection('/a', 'std_msgs/msg/String', typestore=store,
                                       offered_qos_profiles=[reliable])
        conn_b = writer.add_connection('/b', 'geometry_msgs/msg/PoseStamped', typestore=store,
                                       offered_qos_profiles=[best_effort])
        conn_c = writer.add_connection('/c', CUSTOM_TYPE, typestore=store,
                                       offered_qos_profiles=[reliable]) if custom else None
        for i in range(n_a):
            stamp = T0 + i * gap_a_ms * MS
            messages.append(('/a', stamp, bytes(store.serialize_cdr(
                string_t(data=f'a{i}'), 'std_msgs/msg/String'))))
        for i in range(n_b):
            stamp = T0 + 25 * MS + i * 100 * MS
            header = header_t(stamp=time_t(sec=stamp // 10 ** 9, nanosec=stamp % 10 ** 9),
                              frame_id='world')
            msg = pose_t(header=header, pose=pose(position=point_t(x=float(i), y=0.0, z=0.0),
                                                  orientation=quat_t(x=0.0, y=0.0, z=0.0,
                                                                     w=1.0)))
            messages.append(('/b', stamp, bytes(store.serialize_cdr(
                msg, 'geometry_msgs/msg/PoseStamped'))))
        if conn_c is not None:
            import numpy as np
            for i in range(3):
                stamp = T0 + 10 * MS + i * 100 * MS
                header = header_t(stamp=time_t(sec=0, nanosec=i), frame_id='c')
                msg = blob_t(header=header, values=np.arange(i + 1, dtype=np.float32), kind=i)
                messages.append(('/c', stamp, bytes(store.serialize_cdr(msg, CUSTOM_TYPE))))
        messages.sort(key=lambda m: m[1])
        conns = {'/a': conn_a, '/b': conn_b, '/c': conn_c}
        for topic, stamp, data in messages:
            writer.write(conns[topic], stamp, data)
    return messages


@pytest.fixture
def bag_kit():
    """Return the bag helpers: write(path, ...), T0, MS, CUSTOM_TYPE, CUSTOM_MSG."""
    return SimpleNamespace(write=write_test_bag, T0=T0, MS=MS, CUSTOM_TYPE=CUSTOM_TYPE,
                           CUSTOM_MSG=CUSTOM_MSG)


@pytest.fixture
def test_bag(tmp_path):
    """Return (bag path, messages) of the default MCAP test bag."""
    path = tmp_path / 'bag'
    return path, write_test_bag(path)
