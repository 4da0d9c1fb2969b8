"""Procedural generator: determinism, planted feet, and the foot-skate cleanup."""

import dataclasses

import numpy as np
import pytest
from simxr_sim.core import motion as mo
from simxr_sim.core.motion.metrics import foot_contacts


@pytest.mark.parametrize('kind', mo.KINDS)
def test_kinds_deterministic_and_grounded(kind):
    cfg = mo.ProceduralConfig(kind=kind, duration=2.0, fps=30.0, seed=3)
    a, b = mo.generate(cfg), mo.generate(cfg)
    np.testing.assert_array_equal(a.local_quats, b.local_quats)
    np.testing.assert_array_equal(a.root_trans, b.root_trans)
    c = mo.generate(dataclasses.replace(cfg, seed=4))
    assert not np.allclose(a.root_trans, c.root_trans)
    assert a.num_frames == 61
    h, contact = foot_contacts(a)
    assert abs(h.min()) < 1e-6                      # lowest foot point on the floor
    assert np.all(np.any(contact, axis=1))          # some foot always on the ground
    s = mo.foot_stats(a)
    assert s.skate_cm_per_frame_mean < 0.5          # planted feet barely slide
    pos, _ = mo.fk(a)
    assert np.all(pos[:, 15, 2] > 1.0)              # head stays up


def test_walk_travels():
    m = mo.generate(mo.ProceduralConfig(kind='walk', duration=4.0, seed=0))
    dist = np.linalg.norm(m.root_trans[-1, :2] - m.root_trans[0, :2])
    assert 2.0 < dist < 4.5


def test_unknown_kind():
    with pytest.raises(mo.MotionError, match='unknown procedural kind'):
        mo.generate(mo.ProceduralConfig(kind='moonwalk'))


def test_foot_skate_cleanup_pins_sliding_feet():
    m = mo.generate(mo.ProceduralConfig(kind='stand', duration=2.0, seed=1))
    # Make the whole body drift sideways slowly: planted feet now skate.
    drift = np.linspace(0, 0.3, m.num_frames)[:, None] * [0.0, 1.0, 0.0]
    sliding = dataclasses.replace(m, root_trans=m.root_trans + drift)
    before = mo.foot_stats(sliding).skate_cm_per_frame_mean
    after = mo.foot_stats(mo.reduce_foot_skate(sliding)).skate_cm_per_frame_mean
    assert before > 0.4 and after < 0.25 * before
