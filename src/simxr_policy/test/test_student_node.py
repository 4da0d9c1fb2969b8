"""
The student node against a real sim node.

Lockstep answers, stale inputs, a missing camera and a NaN headset pose (each handled at the
node, none kills it).
"""

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from simxr_msgs.msg import HeadsetObservation, HumanoidState, PDTarget
from simxr_policy.core.student.checkpoint import save_student
from simxr_policy.core.student.networks import StudentNet, StudentNetConfig
from simxr_policy.nodes.student_node import StudentNode
from simxr_ros.qos import observation_qos, STATE_QOS
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.reference import build_library
from simxr_sim.nodes.sim_node import SimNode
from std_msgs.msg import UInt64
import torch

pytestmark = pytest.mark.graph
MOTION = 'procedural:walk:2:0'


@pytest.fixture(scope='module')
def checkpoint(tmp_path_factory):
    """Write an (untrained) aria light student: the node's behaviour, not its skill, is tested."""
    torch.manual_seed(0)
    net = StudentNet(StudentNetConfig(name='light', num_views=2, view_height=60,
                                      view_width=80, hidden=(32,)))
    path = tmp_path_factory.mktemp('student') / 'student.safetensors'
    return save_student(path, net, find_rig('aria').to_dict(), HumanoidConfig(), 'test', {})


def _observation(frame: int, valid=(True, True), nan=False) -> HeadsetObservation:
    track = next(iter(build_library([MOTION], 30.0).items().values()))
    f = min(frame, track.num_frames - 1)
    msg = HeadsetObservation(rig='aria', camera_names=['left', 'right'],
                             view_valid=list(valid), sequence=frame)
    msg.header.stamp.sec = frame
    p = track.body_pos[f, 15] + [0.08, 0.0, 0.0]
    msg.headset_pose.position.x, msg.headset_pose.position.y = float(p[0]), float(p[1])
    msg.headset_pose.position.z = float('nan') if nan else float(p[2])
    msg.headset_pose.orientation.w = 1.0
    for ok in valid:
        img = Image(height=120, width=160, encoding='mono8', step=160)
        img.data = (np.full(120 * 160, 90 if ok else 0, dtype=np.uint8)).tobytes()
        msg.views.append(img)
    return msg


def _graph(spinner, checkpoint, mode, **extra):
    context = spinner.executor.context
    student = spinner.add(StudentNode(context=context, parameter_overrides=[
        Parameter('policy', value=str(checkpoint)), Parameter('mode', value=mode),
        *[Parameter(k, value=v) for k, v in extra.items()]]))
    client = spinner.add(Node('student_client', context=context))
    got = {'states': [], 'targets': []}
    client.create_subscription(HumanoidState, 'humanoid_state', got['states'].append,
                               STATE_QOS)
    client.create_subscription(PDTarget, 'pd_target', got['targets'].append, 10)
    pub = client.create_publisher(HeadsetObservation, 'headset_observation',
                                  observation_qos(replay=True))
    got['sim'] = spinner.add(SimNode(context=context, parameter_overrides=[
        Parameter('motions', value=[MOTION]), Parameter('publish_markers', value=False),
        Parameter('mode', value='lockstep' if mode == 'lockstep' else 'realtime')]))
    return student, pub, got


def test_lockstep_answers_each_tick_with_the_next_frame(spinner, wait_for, checkpoint):
    student, pub, got = _graph(spinner, checkpoint, 'lockstep')
    wait_for(lambda: pub.get_subscription_count() > 0, message='student subscribed')
    for frame in range(6):
        pub.publish(_observation(frame))
        wait_for(lambda f=frame: student.runtime.observations_seen > f, message='observation')
    wait_for(lambda: len(got['targets']) >= 5, timeout=20.0, message='five answered ticks')
    assert [t.tick for t in got['targets'][:5]] == list(range(5))
    assert student.errors == 0 and len(got['targets'][0].targets) == 69
    assert student.runtime.stats()['inference_ms_p50'] > 0


@pytest.mark.parametrize('window', [1, 3])
def test_lockstep_acks_count_the_frames_asked_for_and_repeat(spinner, wait_for, checkpoint,
                                                             window):
    student, pub, got = _graph(spinner, checkpoint, 'lockstep', lockstep_window=window)
    acks = []
    spinner.add(Node('ack_listener', context=spinner.executor.context)).create_subscription(
        UInt64, '/bag_player/ack', lambda m: acks.append(m.data), 10)
    # Ready: the first frame and the window, said again and again, never more.
    wait_for(lambda: len(acks) >= 2, timeout=10.0, message='ready repeated')
    assert set(acks) == {window}
    wait_for(lambda: pub.get_subscription_count() > 0, message='student subscribed')
    for frame in range(6):
        pub.publish(_observation(frame))
        wait_for(lambda f=frame: student.runtime.observations_seen > f, message='observation')
    wait_for(lambda: len(got['targets']) >= 5, timeout=20.0, message='five answered ticks')
    # The starting frame asks for frame 1; each of the five consumed frames for one more.
    wait_for(lambda: acks[-1] == window + 6, message='the count after five answers')
    assert acks == sorted(acks) and student.frames_asked == window + 6


def test_missing_camera_and_nan_pose_at_the_node(spinner, wait_for, checkpoint):
    student, pub, got = _graph(spinner, checkpoint, 'lockstep')
    wait_for(lambda: pub.get_subscription_count() > 0, message='student subscribed')
    pub.publish(_observation(0))
    pub.publish(_observation(1, valid=(True, False)))  # a camera missing
    wait_for(lambda: len(got['targets']) >= 1, timeout=20.0, message='tick 0 answered')
    pub.publish(_observation(2, nan=True))
    wait_for(lambda: student.errors >= 1, message='NaN pose rejected')
    assert 'NaN' in student.last_error
    pub.publish(_observation(2))       # and the node goes on
    wait_for(lambda: len(got['targets']) >= 2, timeout=20.0, message='tick 1 answered')
    assert [t.tick for t in got['targets'][:2]] == [0, 1]


def test_stale_inputs_stop_the_commands_until_fresh_ones_come(spinner, wait_for, checkpoint):
    student, pub, got = _graph(spinner, checkpoint, 'realtime', stale_after_s=0.2)
    wait_for(lambda: pub.get_subscription_count() > 0, message='student subscribed')
    pub.publish(_observation(0))
    wait_for(lambda: len(got['targets']) >= 2, timeout=20.0, message='commands while fresh')
    wait_for(lambda: student.gate.stale, timeout=20.0, message='inputs go stale')
    count = len(got['targets'])
    wait_for(lambda: student.errors >= 3, timeout=20.0, message='stale states refused')
    assert len(got['targets']) <= count + 1 and 'stale' in student.last_error
    pub.publish(_observation(1))
    wait_for(lambda: len(got['targets']) > count + 1, timeout=20.0, message='resumes')
    assert student.gate.stale_count == 1


def test_realtime_commands_carry_their_frame_stamp_and_the_sim_counts_them(
        spinner, wait_for, checkpoint):
    student, pub, got = _graph(spinner, checkpoint, 'realtime', stale_after_s=5.0)
    wait_for(lambda: pub.get_subscription_count() > 0 and got['states'],
             message='student subscribed, sim ticking')
    for count, frame in enumerate((3, 4), 1):
        pub.publish(_observation(frame))
        wait_for(lambda f=frame: any(t.header.stamp.sec == f for t in got['targets']),
                 timeout=20.0, message=f'a command from frame {frame}')
        # The sim counts each frame once however many ticks it answered (a command can come
        # too late for its tick under load; the next state's, from the same frame, does not).
        wait_for(lambda c=count: got['sim'].command_inputs == c, timeout=20.0,
                 message=f'the sim applied a command from frame {frame}')
    assert got['sim'].command_latency.summary()['applied'][2] == 2


def test_a_full_lockstep_window_fits_the_gate_and_the_replay_qos():
    """Frames sent ahead wait in the gate and, before discovery, in the writer's history."""
    from simxr_policy.core.student.gate import GateConfig
    from simxr_policy.core.student.node_config import MAX_LOCKSTEP_WINDOW
    from simxr_ros.qos import OBSERVATION_DEPTH
    assert MAX_LOCKSTEP_WINDOW + 2 <= GateConfig().max_queued <= OBSERVATION_DEPTH
    assert observation_qos(replay=True).depth == OBSERVATION_DEPTH
