"""Bag recorder in a real graph: live recording, --all discovery, SIGTERM, SIGKILL + repair."""

import os
from pathlib import Path
import signal
import sys

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from simxr_sensors.core.bag import BagSource, count_messages, repair_bag
from simxr_sensors.errors import BagCorruptError
from simxr_sensors.nodes.bag_recorder import BagRecorderNode
from std_msgs.msg import String
import yaml

pytestmark = pytest.mark.graph

PACKAGE_DIR = Path(__file__).resolve().parents[1]
BEST_EFFORT = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)


def package_env():
    """Environment that lets a subprocess import simxr_sensors from the source tree."""
    return {'PYTHONPATH': os.pathsep.join(
        p for p in (str(PACKAGE_DIR), os.environ.get('PYTHONPATH', '')) if p)}


def make_recorder(ros_context, spinner, **params):
    overrides = [Parameter(k, Parameter.Type.STRING_ARRAY, v) if isinstance(v, list)
                 else Parameter(k, value=v) for k, v in params.items()]
    return spinner.add(BagRecorderNode(context=ros_context, parameter_overrides=overrides))


def read_strings(path, topic):
    with BagSource(str(path)) as source:
        return [deserialize_message(d, String).data for _, _, d in source.messages([topic])]


def test_records_live_topics_with_their_qos(tmp_path, ros_context, spinner, wait_for):
    talker = spinner.add(Node('talker', context=ros_context))
    pub_a = talker.create_publisher(String, '/rec/a', 100)
    pub_pose = talker.create_publisher(PoseStamped, '/rec/pose', BEST_EFFORT)
    recorder = make_recorder(ros_context, spinner, output=str(tmp_path / 'bag'),
                             topics=['/rec/a', '/rec/pose'], polling_interval=20)
    wait_for(lambda: pub_a.get_subscription_count() >= 1
             and pub_pose.get_subscription_count() >= 1, message='recorder subscribed')
    for i in range(20):
        pub_a.publish(String(data=f'm{i}'))
    for i in range(5):
        msg = PoseStamped()
        msg.pose.position.x = float(i)
        pub_pose.publish(msg)
    wait_for(lambda: recorder.writer.counts.get('/rec/a') == 20
             and recorder.writer.counts.get('/rec/pose', 0) >= 1, message='messages written')
    recorder.close_bag()
    assert read_strings(tmp_path / 'bag', '/rec/a') == [f'm{i}' for i in range(20)]
    with BagSource(str(tmp_path / 'bag')) as source:
        topics = source.topics
        assert topics['/rec/pose'].msgtype == 'geometry_msgs/msg/PoseStamped'
        assert topics['/rec/pose'].qos[0].reliability == 'best_effort'
        assert topics['/rec/a'].qos[0].reliability == 'reliable'
        assert source.ros_distro == 'jazzy'
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['ros_distro'] == 'jazzy'
    for topic in info['topics_with_message_count']:
        assert topic['topic_metadata']['type_description_hash'].startswith('RIHS01_')
        assert isinstance(topic['topic_metadata']['offered_qos_profiles'], list)


def test_all_discovers_new_topics_and_excludes(tmp_path, ros_context, spinner, wait_for):
    recorder = make_recorder(ros_context, spinner, output=str(tmp_path / 'bag'), all=True,
                             exclude_regex='^/(rosout|parameter_events)$',
                             polling_interval=20)
    talker = spinner.add(Node('late_talker', context=ros_context))
    pub = talker.create_publisher(String, '/late/topic', 10)
    wait_for(lambda: pub.get_subscription_count() >= 1, message='recorder found the topic')
    pub.publish(String(data='hello'))
    wait_for(lambda: recorder.writer.counts.get('/late/topic') == 1, message='message')
    recorder.close_bag()
    with BagSource(str(tmp_path / 'bag')) as source:
        assert '/late/topic' in source.topics
        assert '/rosout' not in source.topics and '/parameter_events' not in source.topics


def _start_recorder_process(processes, output):
    return processes.start([
        sys.executable, '-m', 'simxr_sensors.nodes.bag_recorder', '--ros-args',
        '-p', f'output:={output}', '-p', 'topics:=[/sig/a]', '-p', 'flush_interval:=0.05',
        '-p', 'polling_interval:=20'], extra_env=package_env())


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_closes_the_bag(tmp_path, ros_context, spinner, processes, wait_for, sig):
    talker = spinner.add(Node('talker', context=ros_context))
    pub = talker.create_publisher(String, '/sig/a', 100)
    proc = _start_recorder_process(processes, tmp_path / 'bag')
    wait_for(lambda: pub.get_subscription_count() >= 1, timeout=20, message='recorder up')
    for i in range(30):
        pub.publish(String(data=f'm{i}'))
    mcap = tmp_path / 'bag' / 'bag.mcap'
    wait_for(lambda: count_messages(mcap) == 30, timeout=20, message='30 messages flushed')
    output = proc.stop(sig, timeout=20)
    assert proc.process.returncode == 0, output
    assert (tmp_path / 'bag' / 'metadata.yaml').exists(), output
    assert read_strings(tmp_path / 'bag', '/sig/a') == [f'm{i}' for i in range(30)]


def test_sigkill_then_repair_recovers_flushed_messages(tmp_path, ros_context, spinner,
                                                       processes, wait_for):
    talker = spinner.add(Node('talker', context=ros_context))
    pub = talker.create_publisher(String, '/sig/a', 100)
    proc = _start_recorder_process(processes, tmp_path / 'bag')
    wait_for(lambda: pub.get_subscription_count() >= 1, timeout=20, message='recorder up')
    for i in range(25):
        pub.publish(String(data=f'm{i}'))
    mcap = tmp_path / 'bag' / 'bag.mcap'
    wait_for(lambda: count_messages(mcap) == 25, timeout=20, message='25 messages flushed')
    proc.stop(signal.SIGKILL, timeout=20)
    assert not (tmp_path / 'bag' / 'metadata.yaml').exists()
    with pytest.raises(BagCorruptError, match='repair'):
        BagSource(str(tmp_path / 'bag'))
    report = repair_bag(tmp_path / 'bag')
    assert report.truncated and report.messages == 25
    assert read_strings(tmp_path / 'bag', '/sig/a') == [f'm{i}' for i in range(25)]
