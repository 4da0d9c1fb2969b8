"""BVH parsing, writing and retargeting onto the SMPL humanoid."""

from pathlib import Path

import numpy as np
import pytest
from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.metrics import bone_direction_errors
from simxr_sim.core.motion.retarget_solve import PRIMARY_CHILD, TRUNK_BONES
from simxr_sim.core.motion.rotations import axis_angle_to_mat, euler_to_mat

# The shared mocap beside the repository (absent on a user's machine: those tests skip).
BANDAI = Path(__file__).resolve().parents[3].parent / 'shared' / 'motions' / 'bandai'
PAIRS = [(i, smpl.body_index(c)) for i, n in enumerate(smpl.BODY_NAMES)
         if (c := PRIMARY_CHILD[n]) is not None]
LIMB_PAIRS = [p for p in PAIRS if p[0] != 0]
TRUNK = {smpl.body_index(a) for pair in TRUNK_BONES for a in pair}
LIMB_ONLY_PAIRS = [p for p in LIMB_PAIRS if not (p[0] in TRUNK and p[1] in TRUNK)]


SIMPLE = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Leg
  {
    OFFSET 0 -10 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.04
1 2 3 0 0 0 0 0 0
1 2 3 90 0 0 90 0 0
"""


@pytest.fixture(scope='module')
def walk():
    return mo.generate(mo.ProceduralConfig(kind='walk', duration=2.0, seed=4))


def test_parse_simple(tmp_path):
    p = tmp_path / 's.bvh'
    p.write_text(SIMPLE)
    b = mo.read_bvh(p)
    assert b.names == ('Hips', 'Leg', 'Leg_End')
    assert b.num_frames == 2 and b.fps == pytest.approx(25.0)
    assert b.joints[1].channels == ('Xrotation', 'Yrotation', 'Zrotation')
    pos, rot = b.fk()
    np.testing.assert_allclose(pos[0, 2], [1, -18, 3], atol=1e-9)
    # Frame 1: root Rz(90), leg Rx(90): the end site (0,-10,0) -> Rz Rx (0,-10,0).
    rz = euler_to_mat(np.radians([90, 0, 0]), 'ZXY')
    r = rz @ euler_to_mat(np.radians([90, 0, 0]), 'XYZ')
    np.testing.assert_allclose(pos[1, 2], np.array([1, 2, 3]) + euler_to_mat(
        np.radians([90, 0, 0]), 'ZXY') @ [0, -10, 0] + r @ [0, -10, 0], atol=1e-9)


@pytest.mark.parametrize('text, match', [
    (SIMPLE.replace('MOTION', 'MOTON'), 'no MOTION'),
    (SIMPLE.replace('CHANNELS 3 Xrotation', 'CHANNELS 4 Xrotation'), 'not a channel name'),
    (SIMPLE.replace('Frames: 2', 'Frames: 3'), 'truncated'),
    (SIMPLE.replace('1 2 3 90 0 0 90 0 0', '1 2 3 90 0 0 90 0'), 'has 8 values'),
    (SIMPLE.replace('1 2 3 90 0 0 90 0 0', '1 2 3 90 0 0 90 x 0'), 'non-numeric'),
    (SIMPLE.replace('OFFSET 0 -10 0\n    CHANNELS', 'OFFSET 0 -1a 0\n    CHANNELS'),
     'expected a finite number'),
    (SIMPLE.replace('OFFSET 0 -10 0\n    CHANNELS', 'OFFSET 0 inf 0\n    CHANNELS'),
     'expected a finite number'),
    (SIMPLE.replace('Frame Time: 0.04', 'Frame Time: 0'), 'positive'),
    (SIMPLE.split('MOTION')[0][:-40], 'no MOTION'),
    ('HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n'
     'MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n', 'JOINT, End Site or }'),
    ('hello', 'starts with HIERARCHY'),
])
def test_malformed(text, match):
    with pytest.raises(mo.BvhError, match=match):
        mo.parse_bvh(text)


@pytest.mark.parametrize('order', ['XYZ', 'ZXY', 'ZYX', 'YXZ', 'YZX', 'XZY'])
@pytest.mark.parametrize('channels', [3, 6])
def test_write_parse_round_trip(walk, order, channels):
    b = mo.motion_to_bvh(walk, order=order, channels=channels)
    b2 = mo.parse_bvh(mo.format_bvh(b))
    assert b2.names == b.names
    np.testing.assert_allclose(b2.frames, b.frames, atol=1e-5)
    # Source FK of the written skeleton reproduces the humanoid's FK.
    pos, _ = b2.fk()
    ref, _ = mo.fk(walk)
    idx = [b2.index(n) for n in smpl.BODY_NAMES]
    np.testing.assert_allclose(pos[:, idx], ref, atol=1e-5)


@pytest.mark.parametrize('kw', [
    {'order': 'ZXY', 'channels': 6, 'up': 'z', 'units': 'm'},
    {'order': 'XYZ', 'channels': 3, 'up': 'y', 'units': 'cm'},
    {'order': 'YZX', 'channels': 6, 'up': 'y', 'units': 'inch'},
])
def test_retarget_identity_skeleton(walk, kw):
    b = mo.parse_bvh(mo.format_bvh(mo.motion_to_bvh(walk, **kw)))
    r = mo.retarget_bvh_detailed(b, mo.RetargetConfig(ground=False))
    assert r.scale == pytest.approx(1.0, abs=1e-4)
    np.testing.assert_allclose(r.motion.root_trans, walk.root_trans, atol=1e-4)
    assert bone_direction_errors(r.motion, mo.fk(walk)[0], PAIRS).max() < 0.1
    # Legs and arms come back with their twist too (hinge-plane twist recovery).
    _, r1 = mo.fk(walk)
    _, r2 = mo.fk(r.motion)
    for n in ('L_Hip', 'R_Knee', 'L_Shoulder', 'R_Elbow'):
        i = smpl.body_index(n)
        np.testing.assert_allclose(r2[:, i], r1[:, i], atol=1e-3)


def test_retarget_other_skeleton_unaligned_axes(walk):
    """Different proportions, rotated local axes, Mixamo names, Y up, cm, no thorax."""
    rng = np.random.default_rng(7)
    q = axis_angle_to_mat(rng.normal(size=(24, 3)))
    scale = rng.uniform(0.85, 1.15, 24)
    names = {'Pelvis': 'mixamorig:Hips', 'L_Hip': 'mixamorig:LeftUpLeg',
             'L_Knee': 'mixamorig:LeftLeg', 'L_Ankle': 'mixamorig:LeftFoot',
             'L_Toe': 'mixamorig:LeftToeBase', 'R_Hip': 'mixamorig:RightUpLeg',
             'R_Knee': 'mixamorig:RightLeg', 'R_Ankle': 'mixamorig:RightFoot',
             'R_Toe': 'mixamorig:RightToeBase', 'Torso': 'mixamorig:Spine',
             'Spine': 'mixamorig:Spine1', 'Chest': 'mixamorig:Spine2', 'Neck': 'mixamorig:Neck',
             'Head': 'mixamorig:Head', 'L_Thorax': 'Lclav_x', 'R_Thorax': 'Rclav_x',
             'L_Shoulder': 'mixamorig:LeftArm', 'L_Elbow': 'mixamorig:LeftForeArm',
             'L_Wrist': 'mixamorig:LeftHand', 'R_Shoulder': 'mixamorig:RightArm',
             'R_Elbow': 'mixamorig:RightForeArm', 'R_Wrist': 'mixamorig:RightHand',
             'L_Hand': 'lfing', 'R_Hand': 'rfing'}
    b = mo.parse_bvh(mo.format_bvh(mo.motion_to_bvh(
        walk, order='ZYX', up='y', units='cm', names=names, bone_scale=scale,
        frame_rotations=q)))
    # Aimed with SMPL's own rest offsets, every mapped bone points exactly like the source's.
    r = mo.retarget_bvh_detailed(b, mo.RetargetConfig(ground=False, trunk_rest='smpl'))
    assert r.joint_map['L_Knee'] == 'mixamorig:LeftLeg'
    assert 'L_Thorax' not in r.joint_map
    src, _ = b.fk()
    src_zup = np.einsum('ij,tkj->tki', mo.retarget.YUP_TO_ZUP, src) * 0.01 * r.scale
    aim = np.stack([src_zup[:, b.index(names[n])] for n in smpl.BODY_NAMES], axis=1)
    direct = [(a, c) for a, c in LIMB_PAIRS
              if smpl.BODY_NAMES[a] in r.joint_map and smpl.BODY_NAMES[c] in r.joint_map]
    err = bone_direction_errors(r.motion, aim, direct)
    assert err.max() < 0.5, err.max(axis=0)
    # The default ('auto': this zero pose is no posture, so an upright trunk) leaves the
    # limbs exact and changes only the trunk's aim.
    auto = mo.retarget_bvh_detailed(b, mo.RetargetConfig(ground=False))
    limbs = [p for p in direct if p in LIMB_ONLY_PAIRS]
    assert bone_direction_errors(auto.motion, aim, limbs).max() < 0.5
    # Unmapped thorax: the chest-to-shoulder line still points the right way.
    pos, _ = mo.fk(r.motion)
    c, s = smpl.body_index('Chest'), smpl.body_index('L_Shoulder')
    u, v = pos[:, s] - pos[:, c], aim[:, s] - aim[:, c]
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() < 10.0


def test_retarget_missing_joints():
    b = mo.parse_bvh(SIMPLE)
    with pytest.raises(mo.RetargetError, match='unmapped'):
        mo.retarget_bvh(b)
    with pytest.raises(mo.RetargetError, match='unknown joint map'):
        mo.retarget_bvh(b, mo.RetargetConfig(joint_map='nope'))


def test_import_bvh_grounds_and_cleans(tmp_path, walk):
    p = mo.write_bvh(mo.motion_to_bvh(walk, up='y', units='cm'), tmp_path / 'w.bvh')
    m = mo.import_bvh(p, mo.RetargetConfig(foot_skate=True))
    s = mo.foot_stats(m)
    assert s.penetration_mm_max < 1.0
    assert m.source['file'] == str(p) and m.name == 'w'


@pytest.mark.skipif(not BANDAI.is_dir(), reason='shared Bandai clips not present')
def test_bandai_clips_retarget():
    clips = sorted(BANDAI.glob('dataset-*/*.bvh'))[::200][:4]
    for clip in clips:
        b = mo.read_bvh(clip)
        r = mo.retarget_bvh_detailed(b)
        assert r.unit_scale == 0.01 and 0.85 < r.scale < 1.15
        assert set(r.joint_map) >= set(mo.retarget.REQUIRED_BODIES)
        direct = [(a, c) for a, c in LIMB_PAIRS
                  if smpl.BODY_NAMES[a] in r.joint_map and smpl.BODY_NAMES[c] in r.joint_map]
        err = bone_direction_errors(r.motion, r.source_positions, direct)
        assert np.median(err) < 2.0
        pos, _ = mo.fk(r.motion)
        assert np.all(pos[:, 15, 2] > pos[:, 0, 2] - 0.3)  # mostly upright


@pytest.mark.skipif(not BANDAI.is_dir(), reason='shared Bandai clips not present')
def test_bandai_heads_look_ahead_not_up():
    """The headset rides on the head: its mean elevation must be a person's, not the sky's."""
    clips = sorted(BANDAI.glob('*/*walk*.bvh'))[:6]
    elevations = []
    for clip in clips:
        pos, rot = mo.fk(mo.import_bvh(clip))
        forward = rot[:, smpl.body_index('Head'), :, 0]
        elevations.append(np.degrees(np.arcsin(forward[:, 2])).mean())
    assert -30.0 < np.median(elevations) < 5.0, elevations
