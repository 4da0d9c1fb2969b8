"""Bag player node in a real graph: republishing, QoS, clock, loop, services, lockstep."""

from collections import defaultdict
from functools import partial
import os
from pathlib import Path
import sys
import time
from types import SimpleNamespace

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from simxr_sensors.errors import BagCorruptError, BagNotFoundError
from simxr_sensors.nodes.bag_player import BagPlayerNode
from std_msgs.msg import Empty, Header, String, UInt64
from std_srvs.srv import SetBool, Trigger

pytestmark = pytest.mark.graph

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
BEST_EFFORT = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=100)
PACKAGE_DIR = Path(__file__).resolve().parents[1]


def package_env():
    """Environment that lets a subprocess import simxr_sensors from the source tree."""
    return {'PYTHONPATH': os.pathsep.join(
        p for p in (str(PACKAGE_DIR), os.environ.get('PYTHONPATH', '')) if p)}


class Collector(Node):
    """Subscribes to topics and keeps (message, arrival) pairs."""

    def __init__(self, context, topics):
        super().__init__('collector', context=context)
        self.got = defaultdict(list)
        for name, (msg_type, qos) in topics.items():
            self.create_subscription(msg_type, name, partial(self._on, name), qos)

    def _on(self, name, msg):
        self.got[name].append((msg, time.monotonic()))

    def call(self, srv_type, name, wait_for, request=None):
        client = self.create_client(srv_type, name)
        wait_for(client.service_is_ready, message=f'service {name}')
        future = client.call_async(request or srv_type.Request())
        wait_for(future.done, message=f'response of {name}')
        return future.result()


def _ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def make_player(ros_context, spinner, **params):
    overrides = [Parameter(k, Parameter.Type.STRING_ARRAY, v) if isinstance(v, list)
                 else Parameter(k, value=v) for k, v in params.items()]
    return spinner.add(BagPlayerNode(context=ros_context, parameter_overrides=overrides))


def wait_matched(wait_for, player, collector, topics):
    for topic in topics:
        wait_for(lambda: player.count_subscribers(topic) >= 1
                 and collector.count_publishers(topic) >= 1, message=f'match on {topic}')


def test_republishes_in_order_with_recorded_qos_timing_and_clock(
        test_bag, ros_context, spinner, wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {
        '/a': (String, RELIABLE), '/b': (PoseStamped, BEST_EFFORT),
        '/clock': (Clock, BEST_EFFORT)}))
    player = make_player(ros_context, spinner, uri=str(path), rate=2.0, clock=100.0,
                         start_paused=True)
    assert player.topics == ['/a', '/b']  # /c: custom type not importable, skipped
    wait_matched(wait_for, player, collector, ['/a', '/b', '/clock'])
    infos = collector.get_publishers_info_by_topic('/b')
    assert infos[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    player.engine.resume()
    wait_for(player.done.is_set, message='end of playback')
    wait_for(lambda: len(collector.got['/a']) == 10 and len(collector.got['/b']) == 5,
             message='all messages')
    assert [m.data for m, _ in collector.got['/a']] == [f'a{i}' for i in range(10)]
    assert [m.pose.position.x for m, _ in collector.got['/b']] == [0.0, 1.0, 2.0, 3.0, 4.0]
    span = collector.got['/a'][-1][1] - collector.got['/a'][0][1]
    assert 0.45 / 2.0 * 0.8 <= span <= 0.45 / 2.0 * 5 + 1.0
    wait_for(lambda: len(collector.got['/clock']) >= 5
             and _ns(collector.got['/clock'][-1][0].clock) == T0 + 450 * MS,
             message='/clock at the last message time after the end')
    clock = [_ns(m.clock) for m, _ in collector.got['/clock']]
    assert clock == sorted(clock) and T0 <= clock[0]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_selection_remap_offset_duration(tmp_path, bag_kit, storage, ros_context, spinner,
                                         wait_for):
    path = tmp_path / 'bag'
    bag_kit.write(path, storage=storage)
    collector = spinner.add(Collector(ros_context, {'/replayed': (String, RELIABLE)}))
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'],
                         remap=['/a:=/replayed'], start_offset=0.1, playback_duration=0.2,
                         rate=4.0, start_paused=True)
    assert player.topics == ['/a'] and player.count_publishers('/b') == 0
    wait_matched(wait_for, player, collector, ['/replayed'])
    player.engine.resume()
    wait_for(player.done.is_set, message='end of playback')
    wait_for(lambda: len(collector.got['/replayed']) == 5, message='5 messages')
    assert [m.data for m, _ in collector.got['/replayed']] == ['a2', 'a3', 'a4', 'a5', 'a6']


def test_loop_signals_time_jump_and_clock_goes_back(test_bag, ros_context, spinner,
                                                    wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {
        '/bag_player/loop': (Header, RELIABLE), '/clock': (Clock, BEST_EFFORT)}))
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'], loop=True,
                         rate=5.0, clock=200.0, start_paused=True)
    wait_matched(wait_for, player, collector, ['/bag_player/loop', '/clock'])
    player.engine.resume()
    wait_for(lambda: len(collector.got['/bag_player/loop']) >= 2, message='two loops')
    for header, _ in collector.got['/bag_player/loop'][:2]:
        assert header.frame_id == 'loop' and _ns(header.stamp) == T0
    clock = [_ns(m.clock) for m, _ in collector.got['/clock']]
    assert any(later < earlier for earlier, later in zip(clock, clock[1:]))


def test_trigger_services_and_seek(test_bag, ros_context, spinner, wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {
        '/a': (String, RELIABLE), '/bag_player/loop': (Header, RELIABLE)}))
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'],
                         start_paused=True, rate=5.0)
    wait_matched(wait_for, player, collector, ['/a', '/bag_player/loop'])
    assert collector.call(Trigger, '/bag_player/is_paused', wait_for).message == 'paused'
    assert collector.call(Trigger, '/bag_player/play_next', wait_for).success
    wait_for(lambda: len(collector.got['/a']) == 1, message='one message')
    # seek and set_rate handlers (services of simxr_msgs types; see the test below)
    seek = player.handle_seek(SimpleNamespace(time=Time(sec=T0 // 10 ** 9,
                                                        nanosec=300 * MS)),
                              SimpleNamespace())
    assert seek.success
    assert not player.handle_set_rate(SimpleNamespace(rate=-1.0), SimpleNamespace()).success
    assert not player.set_parameters([Parameter('rate', value=0.0)])[0].successful
    assert player.set_parameters([Parameter('rate', value=3.0)])[0].successful
    assert player.engine.rate == 3.0
    assert player.handle_set_rate(SimpleNamespace(rate=20.0), SimpleNamespace()).success
    assert collector.call(Trigger, '/bag_player/play_next', wait_for).success
    wait_for(lambda: len(collector.got['/a']) == 2, message='message after seek')
    assert collector.got['/a'][1][0].data == 'a6'
    wait_for(lambda: collector.got['/bag_player/loop'], message='seek signal')
    assert collector.got['/bag_player/loop'][0][0].frame_id == 'seek'
    srv_type = player.set_paused_type
    request = srv_type.Request(data=False) if srv_type is SetBool else srv_type.Request(
        paused=False)
    assert collector.call(srv_type, '/bag_player/set_paused', wait_for, request).success
    wait_for(player.done.is_set, message='end of playback')
    wait_for(lambda: len(collector.got['/a']) == 5, message='rest of the bag')
    assert [m.data for m, _ in collector.got['/a']] == ['a0', 'a6', 'a7', 'a8', 'a9']
    assert not collector.call(Trigger, '/bag_player/play_next', wait_for).success


def test_simxr_msgs_services(test_bag, ros_context, spinner, wait_for):
    srv = pytest.importorskip('simxr_msgs.srv')
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'],
                         start_paused=True)
    wait_matched(wait_for, player, collector, ['/a'])
    assert collector.call(srv.SetRate, '/bag_player/set_rate', wait_for,
                          srv.SetRate.Request(rate=25.0)).success
    assert player.engine.rate == 25.0
    assert not collector.call(srv.SetRate, '/bag_player/set_rate', wait_for,
                              srv.SetRate.Request(rate=0.0)).success
    assert collector.call(srv.Seek, '/bag_player/seek', wait_for, srv.Seek.Request(
        time=Time(sec=T0 // 10 ** 9, nanosec=400 * MS))).success
    assert collector.call(srv.SetPaused, '/bag_player/set_paused', wait_for,
                          srv.SetPaused.Request(paused=False)).success
    wait_for(lambda: len(collector.got['/a']) == 2, message='messages after seek')
    assert [m.data for m, _ in collector.got['/a']] == ['a8', 'a9']


def test_lockstep_publishes_one_message_per_ack(test_bag, ros_context, spinner, wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    ack = collector.create_publisher(Empty, '/bag_player/ack', 10)
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'], lockstep=True)
    wait_matched(wait_for, player, collector, ['/a'])
    wait_for(lambda: ack.get_subscription_count() >= 1, message='ack subscriber')
    for k in (1, 2, 3):
        ack.publish(Empty())
        wait_for(lambda: player.engine.published == k, message=f'{k} published')
        wait_for(lambda: len(collector.got['/a']) == k, message=f'{k} received')
    assert [m.data for m, _ in collector.got['/a']] == ['a0', 'a1', 'a2']
    assert player.engine.clock_ns() == T0 + 100 * MS


def test_lockstep_cumulative_acks_release_each_frame_once(test_bag, ros_context, spinner,
                                                          wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    ack = collector.create_publisher(UInt64, '/bag_player/ack', 10)
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'], lockstep=True,
                         lockstep_ack_type='std_msgs/msg/UInt64')
    wait_matched(wait_for, player, collector, ['/a'])
    wait_for(lambda: ack.get_subscription_count() >= 1, message='ack subscriber')
    for total in (1, 1, 1, 2, 2):       # a consumer that repeats its count until it is served
        ack.publish(UInt64(data=total))
    wait_for(lambda: len(collector.got['/a']) == 2, message='2 received')
    wait_for(lambda: player.engine.credits == 0 and player.engine.published == 2,
             message='every ack handled')
    ack.publish(UInt64(data=3))
    wait_for(lambda: len(collector.got['/a']) >= 3, message='3 received')
    wait_for(lambda: player.engine.credits == 0, message='credits used')
    assert player.engine.published == 3
    assert [m.data for m, _ in collector.got['/a']] == ['a0', 'a1', 'a2']


def test_lockstep_holds_frames_until_their_readers_match(test_bag, ros_context, spinner,
                                                         wait_for):
    path, _ = test_bag
    acker = spinner.add(Node('acker', context=ros_context))
    ack = acker.create_publisher(UInt64, '/bag_player/ack', 10)
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'], lockstep=True,
                         lockstep_ack_type='std_msgs/msg/UInt64', lockstep_wait_regex='^/a$')
    wait_for(lambda: ack.get_subscription_count() >= 1, message='ack subscriber')
    ack.publish(UInt64(data=2))          # asked for before anyone reads /a
    wait_for(lambda: player.engine.credits == 2, message='credits kept')
    assert player.engine.published == 0
    collector = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    wait_for(lambda: len(collector.got['/a']) == 2, message='both frames, once matched')
    assert [m.data for m, _ in collector.got['/a']] == ['a0', 'a1']


def test_lockstep_holds_a_topic_until_all_its_readers_match(test_bag, ros_context, spinner,
                                                            wait_for):
    # Two nodes read /a (an ingestion and an evaluation): the first frame waits for both.
    path, _ = test_bag
    acker = spinner.add(Node('acker', context=ros_context))
    ack = acker.create_publisher(UInt64, '/bag_player/ack', 10)
    player = make_player(ros_context, spinner, uri=str(path), topics=['/a'], lockstep=True,
                         lockstep_ack_type='std_msgs/msg/UInt64',
                         lockstep_wait_subscribers=['/a=2'])
    first = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    wait_for(lambda: player._pubs['/a'].get_subscription_count() >= 1, message='one reader')
    wait_for(lambda: ack.get_subscription_count() >= 1, message='ack subscriber')
    ack.publish(UInt64(data=1))
    wait_for(lambda: player.engine.credits == 1, message='credit kept')
    assert player.engine.published == 0      # one of two readers: still held
    second = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    wait_for(lambda: len(first.got['/a']) == 1 and len(second.got['/a']) == 1,
             message='the first frame reaches both readers')
    assert first.got['/a'][0][0].data == second.got['/a'][0][0].data == 'a0'


def test_bad_bags_fail_with_clear_errors(tmp_path, ros_context):
    with pytest.raises(BagNotFoundError, match='does not exist'):
        BagPlayerNode(context=ros_context,
                      parameter_overrides=[Parameter('uri', value=str(tmp_path / 'none'))])
    (tmp_path / 'cut').mkdir()
    (tmp_path / 'cut' / 'cut.mcap').write_bytes(b'\x89MCAP0\r\n')
    with pytest.raises(BagCorruptError, match='simxr bag repair'):
        BagPlayerNode(context=ros_context,
                      parameter_overrides=[Parameter('uri', value=str(tmp_path / 'cut'))])


def test_player_process_plays_and_exits(test_bag, ros_context, spinner, processes, wait_for):
    path, _ = test_bag
    collector = spinner.add(Collector(ros_context, {'/a': (String, RELIABLE)}))
    proc = processes.start([
        sys.executable, '-m', 'simxr_sensors.nodes.bag_player', '--ros-args',
        '-p', f'uri:={path}', '-p', 'start_paused:=true', '-p', 'rate:=10.0',
        '-p', 'topics:=[/a]'], extra_env=package_env())
    wait_for(lambda: collector.count_publishers('/a') >= 1, timeout=20, message='player up')
    collector.call(Trigger, '/bag_player/resume', wait_for)
    wait_for(lambda: len(collector.got['/a']) == 10, timeout=20, message='all messages')
    wait_for(lambda: proc.process.poll() is not None, timeout=20, message='player exit')
    assert proc.process.returncode == 0, proc.stop()
