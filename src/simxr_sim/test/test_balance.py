"""Reference plausibility: the centre of mass over the feet, standing feet on the floor."""

import numpy as np
import pytest
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion import retarget, retarget_solve
from simxr_sim.core.motion.balance import balance_stats
from simxr_sim.core.motion.motion import ground_align, Motion
from simxr_sim.core.motion.rotations import axis_angle_to_quat, quat_mul
from simxr_sim.core.reference import load_motion


def _tiptoe(motion: Motion, degrees: float) -> Motion:
    """Return the motion with both ankles pitched by ``degrees``, put back on the floor."""
    quats = np.array(motion.local_quats)
    pitch = axis_angle_to_quat(np.array([0.0, np.radians(degrees), 0.0]))
    for name in ('L_Ankle', 'R_Ankle'):
        i = smpl.body_index(name)
        quats[:, i] = quat_mul(quats[:, i], np.broadcast_to(pitch, quats[:, i].shape))
    return ground_align(Motion(motion.root_trans, quats, motion.fps, 'tiptoe'))


def test_a_standing_pose_is_balanced_and_on_tiptoe_it_is_not():
    stand = load_motion('procedural:stand:2:0')
    flat = balance_stats(stand)
    assert flat.supported_fraction == 1.0
    assert flat.com_outside_fraction == 0.0 and flat.stance_float_median_mm < 10.0
    # Which way is toes-down depends on the hinge's axis: take the sign that lifts the heel.
    tiptoe = max((_tiptoe(stand, d) for d in (25.0, -25.0)),
                 key=lambda m: balance_stats(m).com_outside_fraction)
    lifted = balance_stats(tiptoe)
    assert lifted.com_outside_fraction > 0.9 and lifted.com_outside_median_mm > 20.0


def test_flat_foot_rest_takes_the_planted_pitch_of_the_source():
    positions = retarget.smpl_rest_positions()
    frames = 20
    aim = np.repeat(positions[None], frames, axis=0).astype(float)
    la, lt = smpl.body_index('L_Ankle'), smpl.body_index('L_Toe')
    pitch = np.radians(40.0)
    bone = np.linalg.norm(positions[lt] - positions[la])
    aim[:, lt] = aim[:, la] + bone * np.array([np.cos(pitch), 0.0, -np.sin(pitch)])
    aim[10:, la, 2] += 0.1   # the foot lifted in half the frames: only the rest is planted
    aim[10:, lt, 2] += 0.1 + 0.05
    out = retarget_solve.foot_rest_directions(aim, positions)
    v = out[('L_Ankle', 'L_Toe')]
    smpl_bone = positions[lt] - positions[la]
    assert np.linalg.norm(v) == pytest.approx(np.linalg.norm(smpl_bone))
    assert np.degrees(np.arctan2(-v[2], np.linalg.norm(v[:2]))) == pytest.approx(40.0)
    heading = smpl_bone[:2] / np.linalg.norm(smpl_bone[:2])
    assert np.allclose(v[:2] / np.linalg.norm(v[:2]), heading)


def test_foot_rest_must_be_known():
    with pytest.raises(retarget.RetargetError, match='foot_rest'):
        retarget.retarget_bvh(None, retarget.RetargetConfig(foot_rest='tiptoe'))
