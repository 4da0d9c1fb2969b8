"""Incremental MCAP writing, and repair of bags cut short."""

import shutil

import pytest
from rosbags.typesys import get_typestore, Stores
from simxr_sensors.core.bag import BagSource, BagWriter, count_messages, QosSpec, repair_bag
from simxr_sensors.errors import BagCorruptError, BagError

T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def _string(store, text):
    return bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data=text),
                                     'std_msgs/msg/String'))


def _write_chunks(path, chunks, per_chunk=5, unflushed=3, close=False, prefixes=()):
    """Write `chunks` flushed chunks of /s messages plus `unflushed` pending ones."""
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(path, prefixes=prefixes)
    writer.add_topic('/s', 'std_msgs/msg/String', [QosSpec(reliability='best_effort')])
    n = 0
    writer.sizes = []
    for _ in range(chunks):
        for _ in range(per_chunk):
            writer.write('/s', T0 + n * MS, _string(store, f'm{n}'))
            n += 1
        writer.flush()
        writer.sizes.append(writer.storage_file.stat().st_size)
    for _ in range(unflushed):
        writer.write('/s', T0 + n * MS, _string(store, f'm{n}'))
        n += 1
    if close:
        writer.close()
    return writer, store


def test_writer_closes_a_jazzy_bag(tmp_path):
    writer, store = _write_chunks(tmp_path / 'bag', chunks=2, close=True)
    meta = (tmp_path / 'bag' / 'metadata.yaml').read_text()
    assert 'version: 9' in meta and 'ros_distro: jazzy' in meta
    assert 'reliability: best_effort' in meta  # QoS as a YAML list (v9)
    with BagSource(str(tmp_path / 'bag')) as source:
        assert source.topics['/s'].count == 13
        assert source.topics['/s'].qos[0].reliability == 'best_effort'
        texts = [store.deserialize_cdr(d, 'std_msgs/msg/String').data
                 for _, _, d in source.messages(['/s'])]
    assert texts == [f'm{i}' for i in range(13)]
    writer.close()  # twice is fine


def test_sigkill_like_bag_repairs_to_flushed_messages(tmp_path):
    writer, store = _write_chunks(tmp_path / 'live', chunks=3)
    # What a SIGKILL leaves: the file as written so far, no metadata.yaml.
    shutil.copytree(tmp_path / 'live', tmp_path / 'killed')
    assert count_messages(writer.storage_file) == 15
    with pytest.raises(BagCorruptError, match='simxr bag repair'):
        BagSource(str(tmp_path / 'killed'))
    report = repair_bag(tmp_path / 'killed')
    assert report.messages == 15 and report.truncated and report.topics == {'/s': 15}
    assert report.backup is not None and report.backup.exists()
    with BagSource(str(tmp_path / 'killed')) as source:
        texts = [store.deserialize_cdr(d, 'std_msgs/msg/String').data
                 for _, _, d in source.messages(['/s'])]
        assert source.topics['/s'].qos[0].reliability == 'best_effort'
        assert source.ros_distro == 'jazzy'
    assert texts == [f'm{i}' for i in range(15)]
    writer.close()


def test_repair_keeps_every_chunk_before_a_cut_inside_one(tmp_path):
    writer, _ = _write_chunks(tmp_path / 'bag', chunks=3, unflushed=0)
    mcap = writer.storage_file
    second, third = writer.sizes[1], writer.sizes[2]
    data = mcap.read_bytes()
    writer.close()
    mcap.write_bytes(data[:(second + third) // 2])  # cut inside the third chunk
    (tmp_path / 'bag' / 'metadata.yaml').unlink()
    report = repair_bag(tmp_path / 'bag', keep_backup=False)
    assert report.messages == 10 and report.truncated and report.backup is None
    assert sorted(p.name for p in (tmp_path / 'bag').iterdir()) == ['bag.mcap', 'metadata.yaml']


def test_repair_refuses_readable_and_garbage_bags(tmp_path):
    _write_chunks(tmp_path / 'ok', chunks=1, close=True)
    with pytest.raises(BagError, match='nothing to repair'):
        repair_bag(tmp_path / 'ok')
    report = repair_bag(tmp_path / 'ok', force=True)
    assert report.messages == 8 and not report.truncated
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file, just text')
    with pytest.raises(BagCorruptError, match='not an MCAP file'):
        repair_bag(tmp_path / 'junk')
    with pytest.raises(BagError, match='exactly one'):
        repair_bag(tmp_path)


def test_writer_records_custom_types_from_ament_prefix(tmp_path):
    msg_dir = tmp_path / 'prefix' / 'share' / 'simxr_fake_msgs' / 'msg'
    msg_dir.mkdir(parents=True)
    (msg_dir / 'Tick.msg').write_text('uint64 tick\nstd_msgs/Header header\n')
    writer = BagWriter(tmp_path / 'bag', prefixes=[tmp_path / 'prefix'])
    writer.add_topic('/tick', 'simxr_fake_msgs/msg/Tick')
    store = get_typestore(Stores.ROS2_JAZZY)
    from rosbags.typesys import get_types_from_msg
    store.register(get_types_from_msg((msg_dir / 'Tick.msg').read_text(),
                                      'simxr_fake_msgs/msg/Tick'))
    tick = store.types['simxr_fake_msgs/msg/Tick']
    header = store.types['std_msgs/msg/Header'](
        stamp=store.types['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id='f')
    writer.write('/tick', T0, bytes(store.serialize_cdr(tick(tick=7, header=header),
                                                        'simxr_fake_msgs/msg/Tick')))
    writer.close()
    with BagSource(str(tmp_path / 'bag')) as source:
        (_, _, data), = list(source.messages(['/tick']))
        assert source.typestore.deserialize_cdr(data, 'simxr_fake_msgs/msg/Tick').tick == 7
