"""The evaluation node's inputs on the wire: QoS that match the publishers it faces."""

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from simxr_eval.nodes.eval_node import EvalNode
from simxr_ros.qos import sensor_qos

pytestmark = pytest.mark.graph


def _poses_heard(spinner, wait_for, reliable_pose: bool, publisher_reliable: bool) -> int:
    context = spinner.executor.context
    node = spinner.add(EvalNode(context=context, parameter_overrides=[
        Parameter('reliable_pose', value=reliable_pose)]))
    driver = spinner.add(Node('headset_driver', context=context))
    pub = driver.create_publisher(PoseStamped, '/headset/pose',
                                  sensor_qos(10, reliable=publisher_reliable))
    wait_for(lambda: pub.get_subscription_count() >= 1, message='pose matched')
    for i in range(3):
        msg = PoseStamped()
        msg.header.stamp.sec = i + 1
        msg.pose.position.z = 1.6
        pub.publish(msg)
    wait_for(lambda: node.recorder.headset_waiting == 3, message='three poses queued')
    return node.recorder.headset_waiting


def test_a_best_effort_headset_driver_is_heard_with_reliable_pose_off(spinner, wait_for):
    assert _poses_heard(spinner, wait_for, reliable_pose=False, publisher_reliable=False) == 3


def test_a_replay_pose_is_heard_reliably(spinner, wait_for):
    assert _poses_heard(spinner, wait_for, reliable_pose=True, publisher_reliable=True) == 3
