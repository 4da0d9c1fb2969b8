"""
Conversions between the core's arrays and ROS messages: the only place quaternions flip.

The core (MuJoCo) stores quaternions ``wxyz``; ROS messages carry ``x y z w``. Positions are
metres and velocities m/s and rad/s in the world frame (REP-103, Z up) on both sides.
"""

from typing import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, Quaternion, TransformStamped, Twist, Vector3
import numpy as np
from sensor_msgs.msg import JointState
from simxr_msgs.msg import HumanoidState, ReferencePose
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.motion.rotations import quat_conj, quat_mul, quat_to_mat
from simxr_sim.core.state_cdr import encode_reference, encode_state, ReferenceWire, StateWire
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray


def wxyz_to_ros(q: np.ndarray) -> Quaternion:
    """Return a ROS quaternion (x y z w) from a MuJoCo one (w x y z)."""
    return Quaternion(x=float(q[1]), y=float(q[2]), z=float(q[3]), w=float(q[0]))


def ros_to_wxyz(q: Quaternion) -> np.ndarray:
    """Return a MuJoCo quaternion (w x y z) from a ROS one (x y z w)."""
    return np.array([q.w, q.x, q.y, q.z], dtype=np.float64)


def poses(positions: np.ndarray, quats_wxyz: np.ndarray) -> list[Pose]:
    """Return one Pose per row of (N, 3) positions and (N, 4) wxyz quaternions."""
    # Filling default messages from plain floats (.tolist()) costs ~2.5x less CPU than
    # keyword construction of Pose/Point/Quaternion per body: this runs every tick.
    out = []
    for p, q in zip(np.asarray(positions, float).tolist(), np.asarray(quats_wxyz, float).tolist()):
        pose = Pose()
        position, rotation = pose.position, pose.orientation
        position.x, position.y, position.z = p
        rotation.w, rotation.x, rotation.y, rotation.z = q
        out.append(pose)
    return out


def twists(linear: np.ndarray, angular: np.ndarray) -> list[Twist]:
    """Return one Twist per row of (N, 3) linear and (N, 3) angular velocities."""
    out = []
    for v, w in zip(np.asarray(linear, float).tolist(), np.asarray(angular, float).tolist()):
        twist = Twist()
        lin, ang = twist.linear, twist.angular
        lin.x, lin.y, lin.z = v
        ang.x, ang.y, ang.z = w
        out.append(twist)
    return out


def humanoid_state_msg(state: HumanoidStateArrays, *, stamp: Time, frame_id: str, tick: int,
                       sim_time: float, fallen: bool, diverged: bool, motion_name: str,
                       motion_frame: int) -> HumanoidState:
    """Return the HumanoidState message of a core state snapshot."""
    msg = HumanoidState(tick=tick, sim_time=sim_time, fallen=fallen, diverged=diverged,
                        motion_name=motion_name, motion_frame=motion_frame)
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.body_names = list(smpl.BODY_NAMES)
    msg.body_poses = poses(state.body_pos, state.body_quat)
    msg.body_velocities = twists(state.body_lin_vel, state.body_ang_vel)
    msg.body_contacts = [bool(c) for c in state.floor_contact]
    msg.joint_names = list(smpl.HINGE_NAMES)
    msg.joint_positions = state.joint_pos.astype(float).tolist()
    msg.joint_velocities = state.joint_vel.astype(float).tolist()
    return msg


def humanoid_state_bytes(state: HumanoidStateArrays, *, stamp: Time, frame_id: str, tick: int,
                         sim_time: float, fallen: bool, diverged: bool, motion_name: str,
                         motion_frame: int) -> bytes:
    """
    Return ``humanoid_state_msg``'s message as its CDR bytes, for ``publish(bytes)``.

    The same bytes without 48 nested messages built field by field (``core.state_cdr``).
    """
    return encode_state(StateWire(
        stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), frame_id=frame_id,
        tick=tick, sim_time=sim_time, body_names=smpl.BODY_NAMES,
        body_pose=np.concatenate([state.body_pos, state.body_quat[:, [1, 2, 3, 0]]], axis=1),
        body_twist=np.concatenate([state.body_lin_vel, state.body_ang_vel], axis=1),
        body_contacts=state.floor_contact, joint_names=smpl.HINGE_NAMES,
        joint_positions=state.joint_pos, joint_velocities=state.joint_vel, fallen=fallen,
        diverged=diverged, motion_name=motion_name, motion_frame=motion_frame))


def wire_body_arrays(wire: StateWire | ReferenceWire) -> tuple[np.ndarray, np.ndarray]:
    """Return (N, 3) positions and (N, 4) wxyz quaternions of a state's or reference's bodies."""
    return wire.body_pose[:, :3].copy(), wire.body_pose[:, [6, 3, 4, 5]]


def body_arrays(body_poses: Sequence[Pose]) -> tuple[np.ndarray, np.ndarray]:
    """Return (N, 3) positions and (N, 4) wxyz quaternions of a list of poses."""
    pos = np.array([(p.position.x, p.position.y, p.position.z) for p in body_poses], float)
    quat = np.array([(o.w, o.x, o.y, o.z) for o in (p.orientation for p in body_poses)], float)
    return pos.reshape(-1, 3), quat.reshape(-1, 4)


def twist_arrays(body_velocities: Sequence[Twist]) -> tuple[np.ndarray, np.ndarray]:
    """Return (N, 3) linear and (N, 3) angular velocities of a list of twists."""
    lin = np.array([(t.linear.x, t.linear.y, t.linear.z) for t in body_velocities], float)
    ang = np.array([(t.angular.x, t.angular.y, t.angular.z) for t in body_velocities], float)
    return lin.reshape(-1, 3), ang.reshape(-1, 3)


def reference_pose_msg(*, stamp: Time, frame_id: str, motion_name: str, frame: int,
                       body_pos: np.ndarray, body_quat: np.ndarray, lin_vel: np.ndarray,
                       ang_vel: np.ndarray) -> ReferencePose:
    """Return the ReferencePose message of one reference frame."""
    msg = ReferencePose(motion_name=motion_name, frame=frame)
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.body_names = list(smpl.BODY_NAMES)
    msg.body_poses = poses(body_pos, body_quat)
    msg.body_velocities = twists(lin_vel, ang_vel)
    return msg


def reference_pose_bytes(*, stamp: Time, frame_id: str, motion_name: str, frame: int,
                         body_pos: np.ndarray, body_quat: np.ndarray, lin_vel: np.ndarray,
                         ang_vel: np.ndarray) -> bytes:
    """Return ``reference_pose_msg``'s message as its CDR bytes, for ``publish(bytes)``."""
    return encode_reference(ReferenceWire(
        stamp_ns=int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec), frame_id=frame_id,
        motion_name=motion_name, frame=frame, body_names=smpl.BODY_NAMES,
        body_pose=np.concatenate([body_pos, np.asarray(body_quat)[:, [1, 2, 3, 0]]], axis=1),
        body_twist=np.concatenate([lin_vel, ang_vel], axis=1)))


def joint_state_msg(state: HumanoidStateArrays, stamp: Time) -> JointState:
    """Return the /joint_states message (hinges in HINGE_NAMES order; rad, rad/s)."""
    msg = JointState(name=list(smpl.HINGE_NAMES), position=state.joint_pos.tolist(),
                     velocity=state.joint_vel.tolist())
    msg.header.stamp = stamp
    return msg


def body_transforms(state: HumanoidStateArrays, stamp: Time,
                    world_frame: str) -> list[TransformStamped]:
    """Return the kinematic tree as transforms: world -> Pelvis, then parent -> child."""
    # Each body in its parent's frame; the root's "parent" is itself, overwritten below with
    # its world pose.
    root = np.asarray(smpl.PARENTS) < 0
    parents = np.maximum(np.asarray(smpl.PARENTS), 0)
    parent_quat = state.body_quat[parents]
    offsets = np.einsum('nji,nj->ni', quat_to_mat(parent_quat),
                        state.body_pos - state.body_pos[parents])
    rotations = quat_mul(quat_conj(parent_quat), state.body_quat)
    offsets[root], rotations[root] = state.body_pos[root], state.body_quat[root]
    transforms = []
    for name, parent, offset, rotation in zip(smpl.BODY_NAMES, smpl.PARENTS, offsets.tolist(),
                                              rotations.tolist()):
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = world_frame if parent < 0 else smpl.BODY_NAMES[parent]
        t.child_frame_id = name
        translation, quat = t.transform.translation, t.transform.rotation
        translation.x, translation.y, translation.z = offset
        quat.w, quat.x, quat.y, quat.z = rotation
        transforms.append(t)
    return transforms


_BONE_COLOR = ColorRGBA(r=0.2, g=0.6, b=1.0, a=1.0)
_FALLEN_COLOR = ColorRGBA(r=1.0, g=0.3, b=0.2, a=1.0)
_JOINT_COLOR = ColorRGBA(r=0.95, g=0.95, b=0.95, a=1.0)


def avatar_markers(state: HumanoidStateArrays, stamp: Time, frame_id: str,
                   fallen: bool) -> MarkerArray:
    """Return the avatar as a stick figure: bones (line list) and joints (sphere list)."""
    bones = Marker(ns='avatar', id=0, type=Marker.LINE_LIST, action=Marker.ADD)
    joints = Marker(ns='avatar', id=1, type=Marker.SPHERE_LIST, action=Marker.ADD)
    for marker in (bones, joints):
        marker.header.stamp = stamp
        marker.header.frame_id = frame_id
        marker.pose.orientation.w = 1.0
        marker.frame_locked = False
    bones.scale.x = 0.03  # line width (m)
    bones.color = _FALLEN_COLOR if fallen else _BONE_COLOR
    joints.scale = Vector3(x=0.05, y=0.05, z=0.05)  # sphere diameter (m)
    joints.color = _JOINT_COLOR
    points = []
    for p in np.asarray(state.body_pos, float).tolist():
        point = Point()
        point.x, point.y, point.z = p
        points.append(point)
    joints.points = points
    bones.points = [q for i, parent in enumerate(smpl.PARENTS) if parent >= 0
                    for q in (points[parent], points[i])]
    return MarkerArray(markers=[bones, joints])
