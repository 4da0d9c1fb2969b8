"""
Conversions between the sensor core's arrays and ROS messages (quaternions flip here).

The core keeps stamps as integer nanoseconds and quaternions ``wxyz``; geometry_msgs carry
``x y z w``.
"""

import array
from typing import Optional, Sequence

from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Twist, Vector3
import numpy as np
from sensor_msgs.msg import Image
from simxr_ros.stamps import stamp_msg, stamp_ns


def mono_image_msg(view: np.ndarray, frame_id: str, stamp: int) -> Image:
    """Return a mono8 Image of an (H, W) uint8 view stamped ``stamp`` ns."""
    msg = Image(height=int(view.shape[0]), width=int(view.shape[1]), encoding='mono8',
                is_bigendian=0, step=int(view.shape[1]))
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp_msg(stamp)
    msg.data = array.array('B', view.tobytes())
    return msg


def view_msgs(views: Sequence[Optional[np.ndarray]], stamps: Sequence[Optional[int]],
              zero_views: Sequence[Image], set_stamp: int) -> tuple[list[Image], list[bool]]:
    """
    Return an observation's view Images and their validity, in rig order.

    A missing view (``None``) is the camera's zero view of the policy's size, stamped with the
    set; ``zero_views`` (one per camera, its frame_id set) are reused. A present view keeps its
    camera's stamp and the zero view's frame_id.
    """
    msgs, valid = [], []
    for view, stamp, zero in zip(views, stamps, zero_views):
        if view is None:
            zero.header.stamp = stamp_msg(set_stamp)
            msgs.append(zero)
        else:
            msgs.append(mono_image_msg(view, zero.header.frame_id, stamp))
        valid.append(view is not None)
    return msgs, valid


def pose_stamped_arrays(msg: PoseStamped) -> tuple[int, np.ndarray, np.ndarray]:
    """Return (stamp ns, position, wxyz quaternion) of a PoseStamped."""
    p, o = msg.pose.position, msg.pose.orientation
    return stamp_ns(msg.header.stamp), np.array([p.x, p.y, p.z]), np.array([o.w, o.x, o.y, o.z])


def pose_msg(position: Sequence[float], quat_wxyz: Sequence[float]) -> Pose:
    """Return a Pose of a position and a wxyz quaternion."""
    return Pose(position=Point(x=float(position[0]), y=float(position[1]),
                               z=float(position[2])),
                orientation=Quaternion(w=float(quat_wxyz[0]), x=float(quat_wxyz[1]),
                                       y=float(quat_wxyz[2]), z=float(quat_wxyz[3])))


def twist_msg(linear: Sequence[float], angular: Sequence[float]) -> Twist:
    """Return a Twist of linear (m/s) and angular (rad/s) velocities."""
    return Twist(linear=Vector3(x=float(linear[0]), y=float(linear[1]), z=float(linear[2])),
                 angular=Vector3(x=float(angular[0]), y=float(angular[1]),
                                 z=float(angular[2])))
