"""ROS message -> core conversions of the policy nodes (quaternions flip in simxr_sim's)."""

import numpy as np
from simxr_policy.errors import PolicyInputError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.state_cdr import StateWire
from simxr_sim.nodes.convert import wire_body_arrays


def state_arrays(msg: StateWire) -> HumanoidStateArrays:
    """Return the core snapshot of a HumanoidState taken raw (SMPL order, wxyz, world frame)."""
    if tuple(msg.body_names) != tuple(smpl.BODY_NAMES):
        raise PolicyInputError('HumanoidState.body_names are not the 24 SMPL bodies in SMPL '
                               'order; publish states from simxr_sim')
    pos, quat = wire_body_arrays(msg)
    lin, ang = msg.body_twist[:, :3].copy(), msg.body_twist[:, 3:].copy()
    joint_pos = np.asarray(msg.joint_positions, dtype=np.float64)
    joint_vel = np.asarray(msg.joint_velocities, dtype=np.float64)
    if lin.shape != (smpl.NUM_BODIES, 3) or joint_pos.shape != (smpl.NUM_DOF,) or \
            joint_vel.shape != (smpl.NUM_DOF,):
        raise PolicyInputError(f'HumanoidState needs {smpl.NUM_BODIES} body velocities and '
                               f'{smpl.NUM_DOF} joint positions and velocities')
    return HumanoidStateArrays(
        time=float(msg.sim_time), body_pos=pos, body_quat=quat, body_lin_vel=lin,
        body_ang_vel=ang, joint_pos=joint_pos, joint_vel=joint_vel,
        floor_contact=np.asarray(msg.body_contacts, dtype=bool),
        joint_torque=np.zeros(smpl.NUM_DOF))
