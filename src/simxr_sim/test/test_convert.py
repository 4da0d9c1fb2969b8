"""The sim node's message conversions: the one boundary where quaternions flip order."""

from builtin_interfaces.msg import Time
import numpy as np
import pytest
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import quat_mul, quat_to_mat
from simxr_sim.core.physics import Physics
from simxr_sim.core.state_cdr import decode_reference, decode_state
from simxr_sim.nodes import convert
from visualization_msgs.msg import Marker

STAMP = Time(sec=12, nanosec=345)


@pytest.fixture(scope='module')
def state():
    """Return a moving, tilted humanoid: every field differs from its default."""
    rng = np.random.default_rng(3)
    physics = Physics()
    physics.reset(root_pos=np.array([0.3, -0.2, 1.0]), root_quat=np.array([0.95, 0.1, -0.2, 0.2]),
                  joint_pos=rng.uniform(-0.3, 0.3, smpl.NUM_DOF),
                  root_lin_vel=np.array([0.5, 0.1, 0.0]), root_ang_vel=np.array([0.0, 0.3, 0.1]),
                  joint_vel=rng.normal(size=smpl.NUM_DOF))
    physics.step(rng.uniform(-0.3, 0.3, smpl.NUM_DOF))
    return physics.read_state()


def test_quaternions_flip_order_at_the_boundary_and_back():
    ros = convert.wxyz_to_ros(np.array([0.1, 0.2, 0.3, 0.4]))
    assert (ros.x, ros.y, ros.z, ros.w) == (0.2, 0.3, 0.4, 0.1)
    assert convert.ros_to_wxyz(ros).tolist() == [0.1, 0.2, 0.3, 0.4]


def test_humanoid_state_round_trips_bit_for_bit(state):
    msg = convert.humanoid_state_msg(state, stamp=STAMP, frame_id='world', tick=7,
                                     sim_time=0.25, fallen=False, diverged=True,
                                     motion_name='walk', motion_frame=3)
    assert (msg.header.stamp, msg.header.frame_id, msg.tick, msg.diverged) == \
        (STAMP, 'world', 7, True)
    assert list(msg.body_names) == list(smpl.BODY_NAMES)
    assert list(msg.joint_names) == list(smpl.HINGE_NAMES)
    pos, quat = convert.body_arrays(msg.body_poses)
    assert np.array_equal(pos, state.body_pos) and np.array_equal(quat, state.body_quat)
    lin, ang = convert.twist_arrays(msg.body_velocities)
    assert np.array_equal(lin, state.body_lin_vel) and np.array_equal(ang, state.body_ang_vel)
    assert np.array_equal(msg.joint_positions, state.joint_pos)
    assert np.array_equal(msg.joint_velocities, state.joint_vel)
    assert list(msg.body_contacts) == state.floor_contact.tolist()


def _state_msg(state):
    return convert.humanoid_state_msg(state, stamp=STAMP, frame_id='world', tick=7,
                                      sim_time=0.25, fallen=False, diverged=True,
                                      motion_name='walk', motion_frame=3)


def test_state_bytes_are_the_message_rclpy_serializes(state):
    from rclpy.serialization import deserialize_message, serialize_message
    from simxr_msgs.msg import HumanoidState
    data = convert.humanoid_state_bytes(state, stamp=STAMP, frame_id='world', tick=7,
                                        sim_time=0.25, fallen=False, diverged=True,
                                        motion_name='walk', motion_frame=3)
    # Equal as messages (rclpy leaves its alignment padding unset, so not byte for byte).
    assert deserialize_message(data, HumanoidState) == _state_msg(state)
    assert len(data) == len(serialize_message(_state_msg(state)))


def test_a_state_read_from_its_bytes_is_the_state(state):
    from rclpy.serialization import serialize_message
    wire = decode_state(serialize_message(_state_msg(state)))
    assert (wire.stamp_ns, wire.frame_id, wire.tick, wire.sim_time) == \
        (12 * 10 ** 9 + 345, 'world', 7, 0.25)
    assert (wire.fallen, wire.diverged, wire.motion_name, wire.motion_frame) == \
        (False, True, 'walk', 3)
    assert wire.body_names == tuple(smpl.BODY_NAMES)
    assert wire.joint_names == tuple(smpl.HINGE_NAMES)
    pos, quat = convert.wire_body_arrays(wire)
    assert np.array_equal(pos, state.body_pos) and np.array_equal(quat, state.body_quat)
    assert np.array_equal(wire.body_twist[:, :3], state.body_lin_vel)
    assert np.array_equal(wire.body_twist[:, 3:], state.body_ang_vel)
    assert np.array_equal(wire.joint_positions, state.joint_pos)
    assert np.array_equal(wire.joint_velocities, state.joint_vel)
    assert wire.body_contacts.tolist() == state.floor_contact.tolist()


def test_cut_or_foreign_state_bytes_say_what_is_wrong(state):
    from rclpy.serialization import serialize_message
    from simxr_sim.errors import SimError
    data = serialize_message(_state_msg(state))
    with pytest.raises(SimError, match='cut short'):
        decode_state(data[:200])
    with pytest.raises(SimError, match='little-endian'):
        decode_state(b'\x00\x00\x00\x00' + data[4:])


def test_reference_pose_carries_the_frame(state):
    msg = convert.reference_pose_msg(stamp=STAMP, frame_id='world', motion_name='walk',
                                     frame=4, body_pos=state.body_pos,
                                     body_quat=state.body_quat, lin_vel=state.body_lin_vel,
                                     ang_vel=state.body_ang_vel)
    pos, quat = convert.body_arrays(msg.body_poses)
    assert np.array_equal(pos, state.body_pos) and np.array_equal(quat, state.body_quat)
    assert msg.body_velocities[5].angular.z == state.body_ang_vel[5, 2]
    assert (msg.frame, msg.motion_name) == (4, 'walk')


def test_reference_bytes_are_the_message_and_read_back(state):
    from rclpy.serialization import deserialize_message, serialize_message
    from simxr_msgs.msg import ReferencePose
    args = {'stamp': STAMP, 'frame_id': 'world', 'motion_name': 'walk', 'frame': 4,
            'body_pos': state.body_pos, 'body_quat': state.body_quat,
            'lin_vel': state.body_lin_vel, 'ang_vel': state.body_ang_vel}
    msg = convert.reference_pose_msg(**args)
    assert deserialize_message(convert.reference_pose_bytes(**args), ReferencePose) == msg
    wire = decode_reference(serialize_message(msg))
    assert (wire.stamp_ns, wire.motion_name, wire.frame) == (12 * 10 ** 9 + 345, 'walk', 4)
    pos, quat = convert.wire_body_arrays(wire)
    assert np.array_equal(pos, state.body_pos) and np.array_equal(quat, state.body_quat)
    assert np.array_equal(wire.body_twist[:, 3:], state.body_ang_vel)


def test_joint_state_is_in_hinge_order(state):
    msg = convert.joint_state_msg(state, STAMP)
    assert list(msg.name) == list(smpl.HINGE_NAMES) and msg.header.stamp == STAMP
    assert np.array_equal(msg.position, state.joint_pos)
    assert np.array_equal(msg.velocity, state.joint_vel)


def test_tf_tree_composes_back_to_the_world_poses(state):
    transforms = convert.body_transforms(state, STAMP, 'world')
    assert [t.child_frame_id for t in transforms] == list(smpl.BODY_NAMES)
    world_pos, world_quat = {}, {}
    for i, t in enumerate(transforms):
        offset = np.array([t.transform.translation.x, t.transform.translation.y,
                           t.transform.translation.z])
        rot = convert.ros_to_wxyz(t.transform.rotation)
        parent = smpl.PARENTS[i]
        assert t.header.frame_id == ('world' if parent < 0 else smpl.BODY_NAMES[parent])
        if parent < 0:
            world_pos[i], world_quat[i] = offset, rot
        else:
            world_pos[i] = world_pos[parent] + quat_to_mat(world_quat[parent]) @ offset
            world_quat[i] = quat_mul(world_quat[parent], rot)
    assert np.allclose([world_pos[i] for i in range(smpl.NUM_BODIES)], state.body_pos,
                       atol=1e-12)
    quats = np.array([world_quat[i] for i in range(smpl.NUM_BODIES)])
    assert np.allclose(np.abs(np.sum(quats * state.body_quat, axis=1)), 1.0, atol=1e-12)


@pytest.mark.parametrize('fallen', [False, True])
def test_markers_draw_every_bone_and_joint(state, fallen):
    bones, joints = convert.avatar_markers(state, STAMP, 'world', fallen).markers
    assert (bones.type, joints.type) == (Marker.LINE_LIST, Marker.SPHERE_LIST)
    assert len(joints.points) == smpl.NUM_BODIES
    assert len(bones.points) == 2 * (smpl.NUM_BODIES - 1)
    p = joints.points[7]
    assert [p.x, p.y, p.z] == state.body_pos[7].tolist()
    assert (bones.color.r > 0.5) == fallen
