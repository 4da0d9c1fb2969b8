"""Image and CameraInfo bytes read by core.image_cdr equal rclpy's messages."""

import array

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CameraInfo, Image
from simxr_ros.stamps import stamp_msg
from simxr_sensors.core.image_cdr import decode_camera_info_size, decode_image
from simxr_sensors.errors import Rejected


@pytest.mark.parametrize('frame_id, encoding, width, step', [
    ('cam_left_down', 'mono8', 160, 160), ('c', 'mono16', 7, 16), ('', 'bgr8', 5, 15)])
def test_image_fields_and_pixels_equal_rclpy(frame_id, encoding, width, step):
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, 256, 3 * step, dtype=np.uint8)
    msg = Image(height=3, width=width, encoding=encoding, is_bigendian=1, step=step)
    msg.header.stamp, msg.header.frame_id = stamp_msg(1_234_567_890_123), frame_id
    msg.data = array.array('B', pixels.tobytes())
    image = decode_image(serialize_message(msg))
    assert (image.stamp_ns, image.frame_id, image.height, image.width, image.encoding,
            image.is_bigendian, image.step) == (1_234_567_890_123, frame_id, 3, width,
                                                encoding, True, step)
    np.testing.assert_array_equal(image.data, pixels)
    assert not image.data.flags.writeable   # a view of the bytes, not a copy


def test_camera_info_size_equals_rclpy():
    msg = CameraInfo(height=480, width=640, distortion_model='plumb_bob', d=[0.1] * 5)
    msg.header.stamp, msg.header.frame_id = stamp_msg(5_000_000_001), 'cam_right_up'
    info = decode_camera_info_size(serialize_message(msg))
    assert (info.stamp_ns, info.frame_id, info.height, info.width) == (
        5_000_000_001, 'cam_right_up', 480, 640)


def test_cut_or_foreign_bytes_are_rejected_with_a_reason():
    msg = Image(height=2, width=2, encoding='mono8', step=2)
    msg.data = array.array('B', bytes(4))
    data = serialize_message(msg)
    for bad in (data[:-2], data[:10], b'\x00\x00\x00\x00' + data[4:]):
        with pytest.raises(Rejected) as info:
            decode_image(bad)
        assert info.value.reason == 'data'
    with pytest.raises(Rejected, match='CameraInfo'):
        decode_camera_info_size(data[:12])
