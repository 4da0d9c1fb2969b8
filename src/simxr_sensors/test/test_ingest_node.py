"""
Headset ingestion node in a real graph: a damaged bag through the bag player, calibration.

The bag (written here) holds a 4-camera rig at 30 Hz and the headset pose, with camera 3
dropping two frames, a NaN pose, a wrong encoding, a duplicated and a reordered stamp. Every
observation is checked against the bag: pose, pixels after preprocessing, stamps, validity.
The run at rate 1.0 is also recorded by the bag recorder (a process stopped by SIGINT), and
the recorded bag must reopen with the played bag's message counts plus every observation.
"""

from collections import defaultdict
import math
import os
from pathlib import Path
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from sensor_msgs.msg import Image
from simxr_msgs.msg import HeadsetObservation
from simxr_msgs.srv import Calibrate
from simxr_sensors.core.bag import BagSource, count_messages
from simxr_sensors.core.calibration import avatar_headset_height, load_calibration
from simxr_sensors.core.preprocess import rig_preprocessors
from simxr_sensors.core.rig_file import find_rig, load_rig
from simxr_sensors.nodes.bag_player import BagPlayerNode
from simxr_sensors.nodes.headset_ingest import HeadsetIngestNode
from std_msgs.msg import Empty, Header
import yaml

pytestmark = pytest.mark.graph

T0 = 1_700_000_000_000_000_000
N_FRAMES = 20
CAMS = ['cam_left_down', 'cam_right_down', 'cam_left_up', 'cam_right_up']
DROPPED = {(3, 5), (3, 6)}          # (camera, frame) never recorded
WRONG_ENCODING = (1, 10)
DUPLICATED = (2, 12)                # recorded twice with the same stamp
REORDERED = (0, 15)                 # recorded with the stamp of frame 13
NAN_POSE = 8
RELIABLE = QoSProfile(depth=100)
PACKAGE_DIR = Path(__file__).resolve().parents[1]


def package_env():
    """Environment that lets a subprocess import simxr_sensors from the source tree."""
    return {'PYTHONPATH': os.pathsep.join(
        p for p in (str(PACKAGE_DIR), os.environ.get('PYTHONPATH', '')) if p)}


def stamp(k):
    return T0 + int(round(k * 1e9 / 30.0))


def true_pose(k):
    """Return position and quaternion (wxyz) of frame k: walking forward, turning left."""
    yaw = 0.02 * k
    quat = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    return np.array([0.5 + 0.03 * k, 0.2, 1.6]), quat


def raw_image(k, c, shape):
    rng = np.random.default_rng(1000 * k + c)
    return rng.integers(0, 256, shape, dtype=np.uint8)


def write_tiny_rig(path: Path) -> Path:
    """Write the quest2 rig at 64x48 (policy input 32x24, upright) and return its path."""
    data = find_rig('quest2').to_dict()
    data['name'] = 'tiny'
    data['training'] = {'width': 32, 'height': 24, 'upright': True}
    for cam in data['cameras']:
        cam['resolution'] = [64, 48]
        cam['intrinsics'] = {'fx': 23.8, 'fy': 23.8, 'cx': 31.7, 'cy': 24.0}
        cam['valid_radius_px'] = 33.0
    path.write_text(yaml.safe_dump(data))
    return path


def _qos():
    infinite = QosTime(9223372036, 854775807)
    return Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


def write_headset_bag(path: Path, rig) -> dict:
    """Write the damaged bag; return what it holds (messages per frame)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    header_t, time_t = t['std_msgs/msg/Header'], t['builtin_interfaces/msg/Time']

    def header(ns, frame):
        return header_t(stamp=time_t(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9), frame_id=frame)

    counts = defaultdict(int)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        image_conns = [writer.add_connection(f'/headset/{n}/image_raw', 'sensor_msgs/msg/Image',
                                             typestore=store, offered_qos_profiles=[_qos()])
                       for n in CAMS]
        pose_conn = writer.add_connection('/headset/pose', 'geometry_msgs/msg/PoseStamped',
                                          typestore=store, offered_qos_profiles=[_qos()])
        for k in range(N_FRAMES):
            log = stamp(k)
            for c, cam in enumerate(rig.cameras):
                if (c, k) in DROPPED:
                    continue
                ns = stamp(13) if (c, k) == REORDERED else log
                img = raw_image(k, c, (cam.height, cam.width))
                encoding = 'yuv422' if (c, k) == WRONG_ENCODING else 'mono8'
                msg = t['sensor_msgs/msg/Image'](
                    header=header(ns, cam.frame_id), height=cam.height, width=cam.width,
                    encoding=encoding, is_bigendian=0, step=cam.width, data=img.reshape(-1))
                data = bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/Image'))
                for _ in range(2 if (c, k) == DUPLICATED else 1):
                    writer.write(image_conns[c], log, data)
                    counts[k] += 1
            p, q = true_pose(k)
            if k == NAN_POSE:
                p = np.array([math.nan, 0.0, 1.6])
            pose = t['geometry_msgs/msg/Pose'](
                position=t['geometry_msgs/msg/Point'](x=p[0], y=p[1], z=p[2]),
                orientation=t['geometry_msgs/msg/Quaternion'](x=q[1], y=q[2], z=q[3], w=q[0]))
            msg = t['geometry_msgs/msg/PoseStamped'](header=header(log, 'world'), pose=pose)
            writer.write(pose_conn, log, bytes(store.serialize_cdr(
                msg, 'geometry_msgs/msg/PoseStamped')))
            counts[k] += 1
    return counts


class Collector(Node):
    """Keeps every observation and diagnostic array."""

    def __init__(self, context):
        super().__init__('ingest_collector', context=context)
        self.obs = []
        self.diags = []
        self.create_subscription(HeadsetObservation, 'headset_observation', self.obs.append,
                                 RELIABLE)
        self.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 10)
        self.ack = self.create_publisher(Empty, '/bag_player/ack', 10)


def ingest_node(ros_context, spinner, rig_path, **params):
    values = dict(rig=str(rig_path), reliable=True, **params)
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    return spinner.add(HeadsetIngestNode(context=ros_context, parameter_overrides=overrides))


@pytest.fixture
def headset_bag(tmp_path):
    rig_path = write_tiny_rig(tmp_path / 'tiny.yaml')
    rig = load_rig(rig_path)
    counts = write_headset_bag(tmp_path / 'bag', rig)
    return rig_path, rig, tmp_path / 'bag', counts


def expected_valid(k):
    return [not ((c, k) in DROPPED or (c, k) == WRONG_ENCODING or (c, k) == REORDERED)
            for c in range(4)]


def check_observations(obs, rig):
    pres = rig_preprocessors(rig)
    assert [o.header.stamp.sec * 10 ** 9 + o.header.stamp.nanosec for o in obs] == \
        [stamp(k) for k in range(N_FRAMES)]
    for k, o in enumerate(obs):
        assert o.sequence == k and o.rig == 'tiny' and list(o.camera_names) == CAMS
        assert list(o.view_valid) == expected_valid(k), k
        p, q = true_pose(k)
        got_p = o.headset_pose.position
        got_q = o.headset_pose.orientation
        assert np.allclose([got_p.x, got_p.y, got_p.z], p, atol=1e-9), k
        assert abs(abs(np.dot([got_q.w, got_q.x, got_q.y, got_q.z], q)) - 1.0) < 1e-9, k
        for c, view in enumerate(o.views):
            assert (view.width, view.height, view.encoding) == (32, 24, 'mono8')
            pixels = np.frombuffer(bytes(view.data), np.uint8).reshape(24, 32)
            if o.view_valid[c]:
                cam = rig.cameras[c]
                assert np.array_equal(pixels, pres[c](raw_image(k, c, (cam.height,
                                                                       cam.width)))), (k, c)
            else:
                assert not pixels.any()
        if 0 < k:
            assert o.headset_twist.linear.x == pytest.approx(0.9, abs=1e-6)
            assert o.headset_twist.angular.z == pytest.approx(0.6, abs=1e-6)


def check_counts(node):
    rejected = node.stats.rejected
    assert rejected[(CAMS[1], 'encoding')] == 1
    assert rejected[(CAMS[2], 'duplicate_stamp')] == 1
    assert rejected[(CAMS[0], 'stamp_backwards')] == 1
    assert rejected[('pose', 'non_finite')] == 1
    assert sum(rejected.values()) == 4
    assert node.sync.stats.missing_views[CAMS[3]] == 2
    assert node.sync.stats.missing_views[CAMS[0]] == 1
    assert node.stats.stale == 0 and node.guard.errors == 0


def test_damaged_bag_at_rate_1(headset_bag, tmp_path, ros_context, spinner, processes,
                               wait_for):
    rig_path, rig, bag, _ = headset_bag
    collector = spinner.add(Collector(ros_context))
    node = ingest_node(ros_context, spinner, rig_path, **{'sync.deadline_s': 0.3,
                                                          'diagnostics_period_s': 0.2})
    player = spinner.add(BagPlayerNode(context=ros_context, parameter_overrides=[
        Parameter('uri', value=str(bag)), Parameter('start_paused', value=True)]))
    played = node.image_topics + ['/headset/pose']
    recorded = tmp_path / 'recorded'
    recorder = processes.start([
        sys.executable, '-m', 'simxr_sensors.nodes.bag_recorder', '--ros-args',
        '-p', f'output:={recorded}', '-p', f'topics:=[{", ".join(played)}, '
        '/headset_observation]', '-p', 'polling_interval:=20', '-p', 'flush_interval:=0.05'],
        extra_env=package_env())
    for topic in played:  # the ingestion node and the recorder
        wait_for(lambda: player.count_subscribers(topic) >= 2, timeout=30,
                 message=f'match on {topic}')
    wait_for(lambda: collector.count_publishers('headset_observation') >= 1
             and collector.count_subscribers('headset_observation') >= 2, timeout=30,
             message='observation publisher and recorder')
    player.engine.resume()
    wait_for(player.done.is_set, message='end of playback')
    wait_for(lambda: len(collector.obs) == N_FRAMES, message=f'{N_FRAMES} observations')
    check_observations(collector.obs, rig)
    check_counts(node)
    # The recording holds every played message and every observation once flushed; SIGINT
    # then closes it into a bag that reopens with the same counts.
    with BagSource(str(bag)) as source:
        expected = {t: m.count for t, m in source.topics.items()}
    expected['/headset_observation'] = N_FRAMES
    mcap = recorded / 'recorded.mcap'
    wait_for(lambda: mcap.exists() and count_messages(mcap) == sum(expected.values()),
             timeout=20, message='every message recorded')
    output = recorder.stop()
    assert recorder.process.returncode == 0, output
    with BagSource(str(recorded)) as source:
        assert {t: m.count for t, m in source.topics.items()} == expected
        assert source.topics['/headset_observation'].msgtype == \
            'simxr_msgs/msg/HeadsetObservation'
    wait_for(lambda: any('rejected.pose.non_finite' in {v.key for v in d.status[0].values}
                         for d in collector.diags), message='diagnostics with the rejections')
    status = node.diagnostics()
    values = {v.key: v.value for v in status.values}
    assert values['observations'] == str(N_FRAMES)
    assert values[f'{CAMS[3]}.missing_views'] == '2'
    assert float(values['latency_ms.end_to_end.p50']) > 0.0


def test_damaged_bag_in_lockstep(headset_bag, ros_context, spinner, wait_for):
    rig_path, rig, bag, counts = headset_bag
    collector = spinner.add(Collector(ros_context))
    node = ingest_node(ros_context, spinner, rig_path, **{'sync.deadline_s': 0.0})
    player = spinner.add(BagPlayerNode(context=ros_context, parameter_overrides=[
        Parameter('uri', value=str(bag)), Parameter('lockstep', value=True),
        Parameter('lockstep_pace_topic', value='/headset/pose')]))
    for topic in node.image_topics + ['/headset/pose']:
        wait_for(lambda: player.count_subscribers(topic) >= 1, message=f'match on {topic}')
    wait_for(lambda: player.count_subscribers('/bag_player/ack') >= 1, message='ack match')

    def received():
        return sum(node.stats.images.values()) + node.stats.poses

    released = 0
    for k in range(N_FRAMES):
        collector.ack.publish(Empty())
        released += counts[k]
        wait_for(lambda: received() == released, message=f'frame {k} processed')
    wait_for(lambda: len(collector.obs) == N_FRAMES, message=f'{N_FRAMES} observations')
    check_observations(collector.obs, rig)
    check_counts(node)
    assert node.sync.stats.overdue == 0  # every set was decided by stamps, not wall time


def test_stale_pose_yields_nothing_and_says_so(headset_bag, ros_context, spinner, wait_for):
    rig_path, rig, _, _ = headset_bag
    collector = spinner.add(Collector(ros_context))
    node = ingest_node(ros_context, spinner, rig_path, **{'sync.deadline_s': 0.05})
    pub_pose = collector.create_publisher(PoseStamped, '/headset/pose', RELIABLE)
    pubs = [collector.create_publisher(Image, t, RELIABLE) for t in node.image_topics]
    wait_for(lambda: all(p.get_subscription_count() for p in pubs + [pub_pose]),
             message='ingest subscriptions')
    pose = PoseStamped()
    pose.header.stamp.sec = T0 // 10 ** 9
    pose.pose.orientation.w = 1.0
    pub_pose.publish(pose)
    wait_for(lambda: node.stats.poses == 1, message='the pose')
    for c, cam in enumerate(rig.cameras):
        img = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width,
                    data=bytes(cam.height * cam.width))
        img.header.stamp.sec = T0 // 10 ** 9 + 5  # 5 s after the only pose
        pubs[c].publish(img)
    wait_for(lambda: node.stats.stale == 1, message='a stale-pose drop')
    assert collector.obs == [] and node.sync.stats.drops['stale_pose'] == 1
    status = node.diagnostics()
    assert 'headset pose stale' in status.message


def test_calibrate_service_applies_and_saves(headset_bag, tmp_path, ros_context, spinner,
                                             wait_for):
    rig_path, rig, _, _ = headset_bag
    collector = spinner.add(Collector(ros_context))
    node = ingest_node(ros_context, spinner, rig_path, **{
        'calibration.directory': str(tmp_path / 'calib'), 'calibration.user': 'ana',
        'pose_convention': 'openxr'})
    pub_pose = collector.create_publisher(PoseStamped, '/headset/pose', RELIABLE)
    client = collector.create_client(Calibrate, '/headset_ingest/calibrate')
    wait_for(client.service_is_ready, message='calibrate service')
    wait_for(lambda: pub_pose.get_subscription_count() >= 1, message='pose subscription')
    future = client.call_async(Calibrate.Request(session='s1', timeout=20.0, save=True))
    wait_for(lambda: node.calibration_session.active, message='calibration started')
    rng = np.random.default_rng(0)
    for k in range(45):  # OpenXR LOCAL space: standing still at y = 0.05 (up), 1.5 s
        msg = PoseStamped()
        ns = stamp(k)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 10 ** 9, ns % 10 ** 9
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
            float(v) for v in [0.0, 0.05, 0.0] + rng.uniform(-0.002, 0.002, 3))
        msg.pose.orientation.w = 1.0
        pub_pose.publish(msg)
        wait_for(lambda: node.stats.poses == k + 1, message=f'pose {k}')
        if future.done():
            break
    wait_for(future.done, message='calibration response')
    response = future.result()
    assert response.success, response.message
    expected = avatar_headset_height(1.0, rig.head_offset.xyz[2])
    assert 0.05 + response.floor_offset == pytest.approx(expected, abs=0.005)
    assert response.height_scale == 1.0 and response.path.endswith('ana/s1.yaml')
    saved = load_calibration(tmp_path / 'calib', 'ana', 's1')
    assert saved.floor_offset_m == pytest.approx(response.floor_offset)
    assert node.floor_offset == pytest.approx(response.floor_offset)
    # A second request with nobody standing still times out and says why.
    late = client.call_async(Calibrate.Request(timeout=0.2))
    wait_for(late.done, message='timed-out calibration')
    assert not late.result().success and 'no still period' in late.result().message


def test_time_jumps_reset_once(headset_bag, ros_context):
    rig_path, rig, _, _ = headset_bag
    node = HeadsetIngestNode(context=ros_context, parameter_overrides=[
        Parameter('rig', value=str(rig_path)), Parameter('sync.deadline_s', value=0.0)])
    published = []
    node._publish = lambda obs: published.append(obs.stamp_ns)  # no graph needed

    def frame(ns):
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = ns // 10 ** 9, ns % 10 ** 9
        pose.pose.orientation.w = 1.0
        node.on_pose(pose)
        for c, cam in enumerate(rig.cameras):
            img = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width,
                        data=bytes(cam.height * cam.width))
            img.header.stamp = pose.header.stamp
            node.on_image_bytes(c, serialize_message(img))

    try:
        for k in range(3):
            frame(stamp(60 + k))  # 2 s into the bag
        frame(stamp(0))  # the bag looped: stamps 2 s back
        assert node.stats.resets == 1
        assert published == [stamp(60), stamp(61), stamp(62), stamp(0)]
        loop = Header(frame_id='loop')
        loop.stamp.sec, loop.stamp.nanosec = stamp(0) // 10 ** 9, stamp(0) % 10 ** 9
        node.on_time_jump(loop)  # the player's ~/loop, after the streams' own jump
        assert node.stats.resets == 1
        frame(stamp(1))
        node.on_time_jump(loop)  # a later loop with no stream jump yet: reset
        assert node.stats.resets == 2 and sum(node.stats.rejected.values()) == 0
    finally:
        node.destroy_node()
