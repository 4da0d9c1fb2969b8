"""AMASS / SMPL npz import: conventions, facing direction and errors."""

import numpy as np
import pytest
from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl


def _write(path, t=5, width=156, rate_key='mocap_framerate', **over):
    poses = np.zeros((t, width))
    poses[:, 0] = np.pi / 2  # AMASS's usual stand-up root rotation (+90 deg about x)
    arrays = {'poses': poses, 'trans': np.zeros((t, 3)) + [0.5, -0.2, 0.0],
              'betas': np.zeros(16), rate_key: np.array(60.0)}
    arrays.update(over)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize('width', [72, 156, 165])
def test_standing_t_pose_faces_minus_y(tmp_path, width):
    m = mo.load_amass(_write(tmp_path / 'a.npz', width=width), ground=False)
    assert m.fps == 60.0 and m.num_frames == 5
    pos, rot = mo.fk(m)
    # Pelvis at trans + J0 (J0 unrotated, in world axes).
    np.testing.assert_allclose(pos[0, 0], np.array([0.5, -0.2, 0.0]) + mo.amass.J0_YUP)
    head, pelvis = smpl.body_index('Head'), 0
    assert pos[0, head, 2] - pos[0, pelvis, 2] > 0.4       # standing: head above pelvis
    np.testing.assert_allclose(rot[0, 0][:, 0], [0, -1, 0], atol=1e-9)  # forward = -Y
    np.testing.assert_allclose(rot[0, 0][:, 1], [1, 0, 0], atol=1e-9)   # left = +X
    lw = smpl.body_index('L_Wrist')
    assert pos[0, lw, 0] > pos[0, pelvis, 0] + 0.5          # left arm towards +X
    # Rest pose everywhere else: the body is the T-pose, rotated rigidly.
    rel = pos[0] - pos[0, 0]
    rest = mo.retarget.smpl_rest_positions()
    np.testing.assert_allclose(rel, rest @ rot[0, 0].T, atol=1e-9)


def test_knee_flexion_convention(tmp_path):
    poses = np.zeros((1, 72))
    poses[0, 0] = np.pi / 2
    poses[0, 3 * 4] = 1.2  # L_Knee about SMPL x (its left axis): flexion
    m = mo.amass_to_motion(poses, np.zeros((1, 3)), 30.0, ground=False)
    pos, rot = mo.fk(m)
    k, a = smpl.body_index('L_Knee'), smpl.body_index('L_Ankle')
    fwd = rot[0, 0][:, 0]
    assert np.dot(pos[0, a] - pos[0, k], fwd) < -0.3        # shin swings backwards
    h = mo.quats_to_hinges(m.local_quats)[0]
    assert h[smpl.HINGE_NAMES.index('L_Knee_y')] == pytest.approx(1.2, abs=1e-9)


def test_frame_rate_key_variant_and_ground(tmp_path):
    m = mo.load_amass(_write(tmp_path / 'b.npz', rate_key='mocap_frame_rate'))
    pos, rot = mo.fk(m)
    assert abs(mo.motion.foot_sole_heights(pos, rot).min()) < 1e-9


@pytest.mark.parametrize('over, match', [
    ({'poses': None}, 'lacks poses'),
    ({'trans': None}, 'lacks trans'),
    ({'mocap_framerate': None}, 'mocap_framerate'),
    ({'poses': np.zeros((5, 70))}, 'poses must be'),
    ({'trans': np.zeros((4, 3))}, 'trans must be'),
    ({'mocap_framerate': np.array([30.0, 60.0])}, 'one positive number'),
    ({'poses': np.full((5, 72), np.nan)}, 'NaN'),
])
def test_errors(tmp_path, over, match):
    with pytest.raises(mo.AmassError, match=match):
        mo.load_amass(_write(tmp_path / 'e.npz', **over))


def test_not_an_npz(tmp_path):
    p = tmp_path / 'x.npz'
    p.write_text('nope')
    with pytest.raises(mo.AmassError):
        mo.load_amass(p)
    with pytest.raises(mo.AmassError, match='does not exist'):
        mo.load_amass(tmp_path / 'missing.npz')
