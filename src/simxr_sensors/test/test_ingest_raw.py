"""The ingestion takes images and camera infos as bytes: bad ones are counted by reason."""

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CameraInfo, Image
from simxr_ros.stamps import stamp_msg
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.nodes.headset_ingest import HeadsetIngestNode

pytestmark = pytest.mark.graph
T0 = 1_700_000_000_000_000_000


def test_camera_info_size_is_checked_from_its_bytes(ros_context):
    node = HeadsetIngestNode(context=ros_context)   # validate.require_native_size: true
    try:
        cam = find_rig('quest2').cameras[0]
        name = node.names[0]
        for width, height in ((cam.width, cam.height), (cam.width // 2, cam.height // 2)):
            info = CameraInfo(width=width, height=height)
            info.header.stamp = stamp_msg(T0)
            node.on_camera_info_bytes(0, serialize_message(info))
        assert node.stats.camera_infos[name] == 2
        assert dict(node.stats.rejected) == {(f'{name} camera_info', 'size'): 1}
    finally:
        node.destroy_node()


def test_malformed_image_bytes_are_rejected_and_counted(ros_context):
    node = HeadsetIngestNode(context=ros_context)
    try:
        cam = find_rig('quest2').cameras[1]
        name = node.names[1]
        image = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width)
        image.header.stamp = stamp_msg(T0)
        image.data = np.zeros(cam.width * cam.height, np.uint8).tobytes()
        data = serialize_message(image)
        node.on_image_bytes(1, data[:len(data) // 2])     # cut in the pixels
        node.on_image_bytes(1, data)                      # a good one still goes through
        assert node.stats.images[name] == 2
        assert dict(node.stats.rejected) == {(name, 'data'): 1}
        assert node.sync.open_sets == 1
    finally:
        node.destroy_node()
