"""Bag core without ROS: clock, QoS rules, config checks, reading bags, definitions, info."""

import pytest
from simxr_sensors.core.bag import (adapt_offer, adapt_request, BagSource, format_info,
                                    parse_remaps, parse_wait_subscribers, PlayerConfig, QosSpec,
                                    RecorderConfig)
from simxr_sensors.core.bag.clock import PlaybackClock
from simxr_sensors.core.bag.msgdefs import definition_and_hash, jazzy_typestore
from simxr_sensors.core.bag.qos import from_rosbags, to_rosbags
from simxr_sensors.errors import (BagConfigError, BagCorruptError, BagNotFoundError,
                                  BagTopicError, MessageTypeError)

T0 = 1_700_000_000_000_000_000  # start of the conftest bags
MS = 1_000_000
CUSTOM_TYPE = 'simxr_test_msgs/msg/Blob'


class FakeWall:
    """A wall clock moved by hand."""

    def __init__(self):
        self.ns = 0

    def __call__(self):
        return self.ns


def test_clock_rate_pause_jump():
    wall = FakeWall()
    clock = PlaybackClock(bag_ns=1000, rate=2.0, wall_ns=wall)
    wall.ns = 10
    assert clock.now() == 1020
    assert clock.wall_until(1040) == pytest.approx(10e-9)
    clock.pause()
    wall.ns = 1000
    assert clock.now() == 1020 and clock.wall_until(2000) is None
    clock.resume()
    wall.ns = 1010
    assert clock.now() == 1040
    clock.set_rate(0.5)
    wall.ns = 1030
    assert clock.now() == 1050
    clock.jump(5)
    assert clock.now() == 5


def test_qos_offer_and_request_rules():
    reliable = QosSpec()
    best = QosSpec(reliability='best_effort', depth=1)
    latched = QosSpec(durability='transient_local', depth=1)
    assert adapt_offer([]) == QosSpec()
    assert adapt_offer([best, best]).reliability == 'best_effort'
    assert adapt_offer([best, best]).depth == 10
    assert adapt_offer([best, reliable]) == QosSpec()
    assert adapt_request([reliable, best]).reliability == 'best_effort'
    assert adapt_request([latched, latched]).durability == 'transient_local'
    assert adapt_request([latched, reliable]).durability == 'volatile'
    assert from_rosbags(to_rosbags(QosSpec(reliability='best_effort', deadline_ns=5 * MS))) \
        == QosSpec(reliability='best_effort', deadline_ns=5 * MS)


def test_config_checks_say_what_to_fix():
    with pytest.raises(BagConfigError, match='rate'):
        PlayerConfig(uri='x', rate=0.0)
    with pytest.raises(BagConfigError, match='start_offset'):
        PlayerConfig(uri='x', start_offset=-1.0)
    with pytest.raises(BagConfigError, match='regular expression'):
        PlayerConfig(uri='x', regex='(')
    with pytest.raises(BagConfigError, match='no bag'):
        PlayerConfig(uri='')
    with pytest.raises(BagConfigError, match='nothing to record'):
        RecorderConfig()
    assert parse_remaps(['/a:=/x', ' /b := /y ']) == (('/a', '/x'), ('/b', '/y'))
    with pytest.raises(BagConfigError, match='old_topic:=new_topic'):
        parse_remaps(['/a=/x'])


def test_lockstep_waits_for_the_readers_each_topic_has():
    counts = parse_wait_subscribers(['/headset/pose=2', ' /reference_pose = 1'])
    assert counts == (('/headset/pose', 2), ('/reference_pose', 1))
    config = PlayerConfig(uri='x', lockstep_wait_regex='^/headset/',
                          lockstep_wait_subscribers=counts)
    topics = ['/headset/cam/image_raw', '/headset/pose', '/reference_pose', '/tf']
    assert config.subscribers_needed(topics) == {'/headset/cam/image_raw': 1,
                                                 '/headset/pose': 2, '/reference_pose': 1}
    assert PlayerConfig(uri='x').subscribers_needed(topics) == {}
    for bad in (['/a'], ['/a=two'], ['=2']):
        with pytest.raises(BagConfigError, match='TOPIC=N'):
            parse_wait_subscribers(bad)
    with pytest.raises(BagConfigError, match='count >= 1'):
        PlayerConfig(uri='x', lockstep_wait_subscribers=(('/a', 0),))


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_source_reads_both_storages(tmp_path, storage, bag_kit):
    written = bag_kit.write(tmp_path / 'bag', storage=storage)
    with BagSource(str(tmp_path / 'bag')) as source:
        assert source.storage_id == storage
        assert source.start_ns == T0 and source.end_ns == T0 + 450 * MS
        topics = source.topics
        assert topics['/a'].count == 10 and topics['/b'].count == 5 and topics['/c'].count == 3
        assert topics['/c'].msgtype == CUSTOM_TYPE
        assert topics['/b'].qos[0].reliability == 'best_effort'
        assert list(source.messages(list(topics))) == written
        late = list(source.messages(['/a'], T0 + 200 * MS, T0 + 300 * MS))
        assert [m[1] for m in late] == [T0 + 200 * MS, T0 + 250 * MS]
        chosen, missing = source.select(['/a', '/zz'])
        assert chosen == ['/a'] and missing == ['/zz']
        assert source.select(regex='^/[ab]$', exclude_topics=['/b'])[0] == ['/a']
        assert source.select(exclude_regex='c')[0] == ['/a', '/b']
        with pytest.raises(BagTopicError, match='the bag has'):
            source.select(['/nope'])
        # custom type registered from the bag's own definition
        blob = source.typestore.deserialize_cdr(written[1][2], CUSTOM_TYPE)
        assert blob.kind == 0 and list(blob.values) == [0.0]


def test_source_errors(tmp_path):
    with pytest.raises(BagNotFoundError, match='does not exist'):
        BagSource(str(tmp_path / 'missing'))
    (tmp_path / 'nometa').mkdir()
    (tmp_path / 'nometa' / 'nometa.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 10)
    with pytest.raises(BagCorruptError, match='simxr bag repair'):
        BagSource(str(tmp_path / 'nometa'))
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'this is not a bag at all' * 10)
    with pytest.raises(BagCorruptError, match='cannot open bag'):
        BagSource(str(garbage))


def test_definitions_from_ament_prefix(tmp_path):
    msg_dir = tmp_path / 'prefix' / 'share' / 'simxr_fake_msgs' / 'msg'
    msg_dir.mkdir(parents=True)
    (msg_dir / 'Inner.msg').write_text('float64 x\n')
    (msg_dir / 'Outer.msg').write_text('std_msgs/Header header\nInner[] inners\nInner one\n')
    store = jazzy_typestore()
    text, digest = definition_and_hash(store, 'simxr_fake_msgs/msg/Outer', [tmp_path / 'prefix'])
    assert 'MSG: simxr_fake_msgs/Inner' in text and digest.startswith('RIHS01_')
    assert 'simxr_fake_msgs/msg/Inner' in store.types
    with pytest.raises(MessageTypeError, match='AMENT_PREFIX_PATH'):
        definition_and_hash(store, 'nowhere_msgs/msg/Gone', [tmp_path / 'prefix'])


def test_info_text(test_bag):
    path, _ = test_bag
    with BagSource(str(path)) as source:
        text = format_info(source)
    lines = text.splitlines()
    assert lines[1] == 'Files:             bag.mcap'
    assert lines[2].startswith('Bag size:          ') and lines[2].endswith('KiB')
    assert 'Storage id:        mcap' in lines
    assert 'ROS Distro:        rosbags' in lines
    assert 'Duration:          0.450000000s' in lines
    assert any(x.startswith('Start:             ') and x.endswith('(1700000000.000000000)')
               for x in lines)
    assert any(x.endswith('(1700000000.450000000)') for x in lines)
    assert 'Messages:          18' in lines
    assert ('Topic information: Topic: /a | Type: std_msgs/msg/String | Count: 10 | '
            'Serialization Format: cdr') in lines
    assert ('                   Topic: /c | Type: simxr_test_msgs/msg/Blob | Count: 3 | '
            'Serialization Format: cdr') in lines
