"""Reward terms and termination against the sim's Task."""

import numpy as np
import pytest
from simxr_policy.core import reward as rw, termination as tm
from simxr_policy.core.observations import BodyFrame
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.motion.rotations import axis_angle_to_mat
from simxr_sim.core.task import FallConfig, Task, TerminationReason


def _frame(rng, n=4):
    return BodyFrame(pos=rng.normal(0, 0.5, (n, 24, 3)),
                     rot=axis_angle_to_mat(rng.normal(0, 0.5, (n, 24, 3))),
                     lin_vel=rng.normal(0, 1, (n, 24, 3)), ang_vel=rng.normal(0, 1, (n, 24, 3)))


def test_perfect_tracking_gets_the_weights():
    rng = np.random.default_rng(0)
    f = _frame(rng)
    terms = rw.reward_terms(f, f, np.zeros((4, 69)), np.zeros((4, 69)))
    assert tuple(terms) == rw.TERMS
    np.testing.assert_allclose(rw.total_reward(terms), 1.0)
    assert all(terms[k].shape == (4,) for k in rw.TERMS)


def test_terms_decrease_with_error_and_power_is_clipped():
    rng = np.random.default_rng(1)
    f = _frame(rng, 1)
    worse = BodyFrame(f.pos + 0.05, f.rot, f.lin_vel, f.ang_vel)
    far = BodyFrame(f.pos + 0.2, f.rot, f.lin_vel, f.ang_vel)
    pos = [rw.reward_terms(f, x, np.zeros((1, 69)), np.zeros((1, 69)))['pos'][0]
           for x in (f, worse, far)]
    assert pos[0] > pos[1] > pos[2]
    np.testing.assert_allclose(pos[1], 0.5 * np.exp(-100 * 3 * 0.05 ** 2))
    p = rw.reward_terms(f, f, np.full((1, 69), 100.0), np.full((1, 69), 10.0))['power']
    assert p[0] == -rw.RewardConfig().power_clip


def test_root_term_is_off_by_default_and_broad_when_on():
    rng = np.random.default_rng(3)
    f = _frame(rng, 1)
    zeros = np.zeros((1, 69))
    assert rw.reward_terms(f, f, zeros, zeros)['root'][0] == 0.0
    config = rw.RewardConfig(w_root=0.2)
    # only the pelvis counts: moving a hand leaves the term at its weight
    hand = f.pos.copy()
    hand[:, 22] += 1.0
    moved_hand = BodyFrame(hand, f.rot, f.lin_vel, f.ang_vel)
    assert rw.reward_terms(f, moved_hand, zeros, zeros, config)['root'][0] == 0.2
    lag = []
    for d in (0.0, 0.3, 0.5):
        pelvis = f.pos.copy()
        pelvis[:, 0, 0] -= d
        behind = BodyFrame(pelvis, f.rot, f.lin_vel, f.ang_vel)
        terms = rw.reward_terms(f, behind, zeros, zeros, config)
        lag.append(terms['root'][0])
    assert lag[0] == 0.2
    np.testing.assert_allclose(lag[1], 0.2 * np.exp(-10 * 0.3 ** 2))
    assert lag[1] - lag[2] > 0.04  # still a slope between 0.3 and 0.5 m behind


def test_rotation_angle():
    a = axis_angle_to_mat(np.array([[0.0, 0.0, 0.3]]))
    np.testing.assert_allclose(rw.rotation_angle(a, np.eye(3)[None]), [0.3])


def test_reward_config_rejects_negative():
    with pytest.raises(PolicyConfigError, match='w_pos'):
        rw.RewardConfig(w_pos=-1.0)


def test_termination_matches_task():
    rng = np.random.default_rng(2)
    ref = rng.normal(0, 0.5, (20, 24, 3))
    sim = ref + rng.normal(0, 0.06, (20, 24, 3))
    ours = tm.terminated(sim, ref, tm.TRAIN_DISTANCE)
    assert 0 < ours.sum() < 20
    for i in range(20):
        task = Task(FallConfig(min_head_height=None, non_foot_contact=False,
                               max_reference_distance=tm.TRAIN_DISTANCE))
        state = HumanoidStateArrays(0.0, sim[i], np.tile([1.0, 0, 0, 0], (24, 1)),
                                    np.zeros((24, 3)), np.zeros((24, 3)), np.zeros(69),
                                    np.zeros(69), np.zeros(24, bool), np.zeros(69))
        reason = task.update(state, ref[i])
        assert ours[i] == (reason is TerminationReason.REFERENCE_DISTANCE)
    assert tm.terminated(ref, ref, 0.25, diverged=np.arange(20) == 3).sum() == 1


def test_truncation():
    out = tm.truncated(np.array([5, 9, 3]), np.array([10, 10, 10]), np.array([1, 1, 7]), 7)
    assert out.tolist() == [False, True, True]
