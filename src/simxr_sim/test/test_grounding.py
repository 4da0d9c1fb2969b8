"""Stance grounding: the planted foot on the floor in every frame, flight phases kept."""

import dataclasses

import numpy as np
import pytest
from simxr_sim.core import motion as mo
from simxr_sim.core.motion.grounding import planted_feet, stance_shift
from simxr_sim.core.motion.motion import foot_sole_heights


def _lowest_sole(m: mo.Motion) -> np.ndarray:
    pos, rot = mo.fk(m)
    return foot_sole_heights(pos, rot, m.height_scale).min(axis=1)


def _lifted(m: mo.Motion, lift: np.ndarray) -> mo.Motion:
    trans = m.root_trans.copy()
    trans[:, 2] += lift
    return dataclasses.replace(m, root_trans=trans)


@pytest.fixture(scope='module')
def walk():
    return mo.generate(mo.ProceduralConfig(kind='walk', duration=4.0, seed=0))


def test_a_walk_that_floats_mid_clip_is_put_back_on_the_floor(walk):
    # A retargeted walk's stance foot floats by a varying height; a clip-wide shift keeps
    # that, the stance shift takes it off frame by frame.
    t = np.arange(walk.num_frames) / walk.fps
    lift = 0.04 * np.sin(np.pi * t / t[-1])
    floating = mo.ground_align(_lifted(walk, lift))
    assert np.median(_lowest_sole(floating)) > 0.02
    grounded = mo.ground_stance(floating)
    low = _lowest_sole(grounded)
    planted, _ = planted_feet(grounded)
    assert planted.any(axis=1).mean() > 0.9
    assert low.min() > -1e-9                              # no foot below the floor
    assert np.percentile(low, 95) < 0.008                 # a foot on it (the walk's own 5 mm)
    np.testing.assert_allclose(grounded.root_trans[:, :2], walk.root_trans[:, :2])
    np.testing.assert_allclose(grounded.local_quats, walk.local_quats)


def test_a_jump_keeps_its_flight(walk):
    stand = mo.generate(mo.ProceduralConfig(kind='stand', duration=3.0, seed=1))
    t = np.arange(stand.num_frames) / stand.fps
    flight = (t > 1.2) & (t < 1.7)
    lift = np.where(flight, 0.15 * (1.0 - ((t - 1.45) / 0.25) ** 2), 0.0)
    jump = _lifted(stand, lift)
    grounded = mo.ground_stance(jump)
    low = _lowest_sole(grounded)
    apex = np.argmin(np.abs(t - 1.45))
    assert low[apex] > 0.13                               # the apex is not pulled down
    assert np.abs(low[~flight]).max() < 0.002             # standing frames on the floor
    assert not planted_feet(jump)[0][apex].any()


def test_a_clip_without_a_planted_foot_falls_back_to_the_clip_shift():
    stand = mo.generate(mo.ProceduralConfig(kind='stand', duration=1.0, seed=0))
    t = np.arange(stand.num_frames) / stand.fps
    trans = stand.root_trans.copy()
    trans[:, 0] += 2.0 * t                                # gliding at 2 m/s: never planted
    trans[:, 2] += 0.03
    glide = dataclasses.replace(stand, root_trans=trans)
    assert stance_shift(glide) is None
    grounded = mo.ground_stance(glide)
    assert abs(_lowest_sole(grounded).min()) < 1e-9


def test_retargeting_grounds_each_frame_by_default_and_checks_the_mode(tmp_path, walk):
    t = np.arange(walk.num_frames) / walk.fps
    floating = _lifted(walk, 0.03 * np.sin(np.pi * t / t[-1]))
    bvh = mo.motion_to_bvh(floating, up='y', units='cm')
    stance = mo.retarget_bvh(bvh)
    clip = mo.retarget_bvh(bvh, mo.RetargetConfig(ground_mode='clip'))
    assert np.percentile(_lowest_sole(stance), 95) < 0.01
    assert np.median(_lowest_sole(clip)) > 0.015
    with pytest.raises(mo.RetargetError, match='ground_mode'):
        mo.retarget_bvh(bvh, mo.RetargetConfig(ground_mode='sometimes'))
    with pytest.raises(mo.MotionError, match='planted_speed_mps'):
        mo.StanceGroundingConfig(planted_speed_mps=0.0)
