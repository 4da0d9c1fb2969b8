"""The ingestion node's poll timer runs only while a frame set is open (no idle wake-ups)."""

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from simxr_ros.stamps import stamp_msg
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.nodes.headset_ingest import HeadsetIngestNode

pytestmark = pytest.mark.graph
T0 = 1_700_000_000_000_000_000


def _image(cam, stamp):
    msg = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width)
    msg.header.stamp = stamp_msg(stamp)
    msg.data = np.zeros(cam.width * cam.height, np.uint8).tobytes()
    return serialize_message(msg)   # the subscription takes the bytes


def _pose(stamp):
    msg = PoseStamped()
    msg.header.stamp = stamp_msg(stamp)
    msg.pose.position.z, msg.pose.orientation.w = 1.6, 1.0
    return msg


@pytest.mark.parametrize('only_open', [True, False])
def test_poll_timer_runs_while_a_set_is_open(ros_context, only_open):
    node = HeadsetIngestNode(context=ros_context, parameter_overrides=[
        Parameter('poll_only_open', value=only_open)])
    try:
        cams = find_rig('quest2').cameras
        assert node._poll_timer.is_canceled() == only_open     # idle: nothing to finalize
        node.on_pose(_pose(T0))
        node.on_image_bytes(0, _image(cams[0], T0))                   # a set opens
        assert not node._poll_timer.is_canceled() and node.sync.open_sets == 1
        for i in range(1, len(cams)):
            node.on_image_bytes(i, _image(cams[i], T0))               # and completes
        assert node.stats.published == 1 and node.sync.open_sets == 0
        assert node._poll_timer.is_canceled() == only_open
        node.start_calibration(5.0)                             # its timeout needs the poll
        assert not node._poll_timer.is_canceled()
    finally:
        node.destroy_node()
