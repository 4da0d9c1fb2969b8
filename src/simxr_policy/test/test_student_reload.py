"""The student node follows a training node's announcements without missing a tick."""

from dataclasses import replace

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from simxr_msgs.msg import HeadsetObservation, HumanoidState, PDTarget, PolicyCheckpoint
from simxr_policy.core.student.announce import announce_file
from simxr_policy.core.student.checkpoint import save_student
from simxr_policy.core.student.networks import StudentNet, StudentNetConfig
from simxr_policy.nodes.rollout_convert import announcement_msg
from simxr_policy.nodes.student_node import StudentNode
from simxr_ros.qos import CHECKPOINT_QOS, observation_qos, STATE_QOS
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.reference import build_library
from simxr_sim.nodes.sim_node import SimNode
import torch

pytestmark = pytest.mark.graph
MOTION = 'procedural:walk:2:0'


@pytest.fixture(scope='module')
def checkpoints(tmp_path_factory):
    """Two different (untrained) headset-only aria students."""
    folder = tmp_path_factory.mktemp('students')
    paths = []
    for seed in (0, 1):
        torch.manual_seed(seed)
        net = StudentNet(StudentNetConfig(name='headset_only', num_views=0, hidden=(32,)))
        paths.append(save_student(folder / f'student{seed}.safetensors', net,
                                  find_rig('aria').to_dict(), HumanoidConfig(), 'test', {}))
    return paths


def _observation(track, frame: int) -> HeadsetObservation:
    msg = HeadsetObservation(rig='aria', sequence=frame)
    msg.header.stamp.sec = frame
    p = track.body_pos[min(frame, track.num_frames - 1), 15] + [0.08, 0.0, 0.0]
    pos = msg.headset_pose.position
    pos.x, pos.y, pos.z = (float(v) for v in p)
    msg.headset_pose.orientation.w = 1.0
    return msg


def test_the_student_swaps_in_an_announced_checkpoint_between_two_ticks(
        spinner, wait_for, checkpoints, tmp_path):
    context = spinner.executor.context
    student = spinner.add(StudentNode(context=context, parameter_overrides=[
        Parameter('policy', value=str(checkpoints[0])), Parameter('mode', value='lockstep'),
        Parameter('checkpoint_topic', value='policy_checkpoint')]))
    client = spinner.add(Node('reload_client', context=context))
    states, targets = [], []
    client.create_subscription(HumanoidState, 'humanoid_state', states.append, STATE_QOS)
    client.create_subscription(PDTarget, 'pd_target', targets.append, 10)
    observations = client.create_publisher(HeadsetObservation, 'headset_observation',
                                           observation_qos(replay=True))
    announcer = client.create_publisher(PolicyCheckpoint, 'policy_checkpoint', CHECKPOINT_QOS)
    sim = spinner.add(SimNode(context=context, parameter_overrides=[
        Parameter('motions', value=[MOTION]), Parameter('publish_markers', value=False),
        Parameter('mode', value='lockstep')]))
    # Announced from "another machine": the path is not here, the bytes come with it.
    ann = replace(announce_file(checkpoints[1], 'run-7', '/trainer', 1, 10, 80, embed=True),
                  path=str(tmp_path / 'elsewhere' / 'v000001.safetensors'))
    track = next(iter(build_library([MOTION], 30.0).items().values()))
    new_label = 'student:run-7:v1'
    wait_for(lambda: observations.get_subscription_count() > 0, message='student subscribed')
    frame = 0
    while sum(t.policy == new_label for t in targets) < 3:
        assert frame < 200, 'the announced student was never swapped in'
        if frame == 3:
            announcer.publish(announcement_msg(ann, client.get_clock().now().to_msg()))
        observations.publish(_observation(track, frame))
        wait_for(lambda f=frame: student.runtime.observations_seen > f, message='observation')
        if frame:
            wait_for(lambda f=frame: len(targets) >= f, timeout=20.0, message=f'tick {frame}')
        frame += 1
    labels = [t.policy for t in targets]
    switch = labels.index(new_label)
    assert set(labels[:switch]) == {f'student:{checkpoints[0]}'} and switch >= 2
    assert set(labels[switch:]) == {new_label}
    # Every state was answered, in order, once: nothing was missed while loading.
    assert [t.tick for t in targets] == [s.tick for s in states[:len(targets)]]
    ticks = [t.tick for t in targets]
    assert all(a != b for a, b in zip(ticks, ticks[1:]))
    assert sim.loop.stats.state_resends == 0 and student.errors == 0
    assert student.follower.errors == 0 and student.follower.loaded.version == 1
    assert student.diagnostic_values()['policy'] == new_label
