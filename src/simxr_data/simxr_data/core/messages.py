"""
ROS messages of a headset recording, built and serialized with the rosbags typestore.

This is the boundary where MuJoCo's ``wxyz`` quaternions become ROS's ``xyzw``. Types come
from the ROS 2 Jazzy typestore of ``rosbags`` plus ``simxr_msgs/msg/ReferencePose``, read from
the installed ``.msg`` files (AMENT_PREFIX_PATH) or, in a source checkout, from
``src/simxr_msgs/msg``. No rclpy and no generated message packages are imported here.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from rosbags.typesys import get_types_from_msg
from rosbags.typesys.store import Typestore

from simxr_data.errors import DatasetError
from simxr_sensors.core.bag.msgdefs import ament_prefixes, ensure_type, jazzy_typestore
from simxr_sensors.core.rig import CameraInfoData
from simxr_sensors.errors import MessageTypeError

IMAGE = 'sensor_msgs/msg/Image'
CAMERA_INFO = 'sensor_msgs/msg/CameraInfo'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
REFERENCE_POSE = 'simxr_msgs/msg/ReferencePose'


def typestore() -> Typestore:
    """Return the Jazzy typestore with ReferencePose registered."""
    store = jazzy_typestore()
    try:
        ensure_type(store, REFERENCE_POSE, ament_prefixes())
    except MessageTypeError as exc:
        # A source checkout without an install space: read the package's own .msg file.
        source = Path(__file__).resolve().parents[3] / 'simxr_msgs' / 'msg' / 'ReferencePose.msg'
        if not source.is_file():
            raise DatasetError(f'{exc} (AMENT_PREFIX_PATH='
                               f'{os.environ.get("AMENT_PREFIX_PATH", "")})') from None
        store.register(get_types_from_msg(source.read_text(encoding='utf-8'), REFERENCE_POSE))
    return store


class MessageFactory:
    """Build the messages of one recording (stamps in integer nanoseconds)."""

    def __init__(self, store: Typestore) -> None:
        self.store = store
        t = store.types
        self._time, self._header = t['builtin_interfaces/msg/Time'], t['std_msgs/msg/Header']
        self._image, self._info = t[IMAGE], t[CAMERA_INFO]
        self._roi = t['sensor_msgs/msg/RegionOfInterest']
        self._point, self._quat = t['geometry_msgs/msg/Point'], t['geometry_msgs/msg/Quaternion']
        self._pose, self._pose_stamped = t['geometry_msgs/msg/Pose'], t[POSE_STAMPED]
        self._vec, self._twist = t['geometry_msgs/msg/Vector3'], t['geometry_msgs/msg/Twist']
        self._transform = t['geometry_msgs/msg/Transform']
        self._tf_stamped = t['geometry_msgs/msg/TransformStamped']
        self._tf = t[TF_MESSAGE]
        self._reference = t[REFERENCE_POSE]

    def serialize(self, msg: Any) -> bytes:
        """Return the CDR bytes of a message."""
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))

    def header(self, stamp_ns: int, frame_id: str) -> Any:
        """Return a std_msgs/Header."""
        return self._header(stamp=self._time(sec=int(stamp_ns // 1_000_000_000),
                                             nanosec=int(stamp_ns % 1_000_000_000)),
                            frame_id=frame_id)

    def _quaternion(self, wxyz: Sequence[float]) -> Any:
        w, x, y, z = (float(v) for v in wxyz)
        return self._quat(x=x, y=y, z=z, w=w)

    def pose(self, pos: Sequence[float], wxyz: Sequence[float]) -> Any:
        """Return a geometry_msgs/Pose from a position and a wxyz quaternion."""
        return self._pose(position=self._point(x=float(pos[0]), y=float(pos[1]),
                                               z=float(pos[2])),
                          orientation=self._quaternion(wxyz))

    def image(self, stamp_ns: int, frame_id: str, pixels: np.ndarray) -> Any:
        """Return a mono8 sensor_msgs/Image."""
        h, w = pixels.shape
        return self._image(header=self.header(stamp_ns, frame_id), height=h, width=w,
                           encoding='mono8', is_bigendian=0, step=w,
                           data=np.ascontiguousarray(pixels, dtype=np.uint8).reshape(-1))

    def camera_info(self, stamp_ns: int, info: CameraInfoData) -> Any:
        """Return a sensor_msgs/CameraInfo from the rig's plain-data CameraInfo."""
        return self._info(
            header=self.header(stamp_ns, info.frame_id), height=info.height, width=info.width,
            distortion_model=info.distortion_model, d=np.array(info.d, dtype=np.float64),
            k=np.array(info.k, dtype=np.float64), r=np.array(info.r, dtype=np.float64),
            p=np.array(info.p, dtype=np.float64), binning_x=info.binning_x,
            binning_y=info.binning_y,
            roi=self._roi(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))

    def pose_stamped(self, stamp_ns: int, frame_id: str, pos: Sequence[float],
                     wxyz: Sequence[float]) -> Any:
        """Return a geometry_msgs/PoseStamped."""
        return self._pose_stamped(header=self.header(stamp_ns, frame_id),
                                  pose=self.pose(pos, wxyz))

    def tf(self, stamp_ns: int, transforms: Sequence[tuple[str, str, Sequence[float],
                                                           Sequence[float]]]) -> Any:
        """Return a tf2_msgs/TFMessage of (parent, child, position, wxyz) transforms."""
        items = []
        for parent, child, pos, wxyz in transforms:
            items.append(self._tf_stamped(
                header=self.header(stamp_ns, parent), child_frame_id=child,
                transform=self._transform(
                    translation=self._vec(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                    rotation=self._quaternion(wxyz))))
        return self._tf(transforms=items)

    def reference_pose(self, stamp_ns: int, frame_id: str, motion_name: str, frame: int,
                       body_names: Sequence[str], body_pos: np.ndarray, body_quat: np.ndarray,
                       lin_vel: np.ndarray, ang_vel: np.ndarray) -> Any:
        """Return a simxr_msgs/ReferencePose of one motion frame."""
        poses = [self.pose(p, q) for p, q in zip(body_pos, body_quat)]
        twists = [self._twist(linear=self._vec(x=float(v[0]), y=float(v[1]), z=float(v[2])),
                              angular=self._vec(x=float(w[0]), y=float(w[1]), z=float(w[2])))
                  for v, w in zip(lin_vel, ang_vel)]
        return self._reference(header=self.header(stamp_ns, frame_id), motion_name=motion_name,
                               frame=int(frame), body_names=list(body_names),
                               body_poses=poses, body_velocities=twists)
