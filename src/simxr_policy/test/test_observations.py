"""Observation layout, frames and heading invariance."""

import numpy as np
from simxr_policy.core import observations as ob
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import axis_angle_to_mat, rot_z


def _random_frame(rng, n=3):
    rot = axis_angle_to_mat(rng.normal(0, 0.7, (n, smpl.NUM_BODIES, 3)))
    return ob.BodyFrame(pos=rng.normal(0, 0.5, (n, 24, 3)) + [0, 0, 1.0], rot=rot,
                        lin_vel=rng.normal(0, 1, (n, 24, 3)), ang_vel=rng.normal(0, 1, (n, 24, 3)))


def _transform(frame, yaw, shift):
    r = rot_z(np.asarray(yaw))  # (n, 3, 3)
    return ob.BodyFrame(pos=np.einsum('nij,nbj->nbi', r, frame.pos) + shift[:, None],
                        rot=r[:, None] @ frame.rot,
                        lin_vel=np.einsum('nij,nbj->nbi', r, frame.lin_vel),
                        ang_vel=np.einsum('nij,nbj->nbi', r, frame.ang_vel))


def test_sizes():
    rng = np.random.default_rng(0)
    sim, ref = _random_frame(rng), _random_frame(rng)
    assert ob.PROPRIO_SIZE == 358
    assert ob.proprioception(sim).shape == (3, 358)
    assert ob.imitation_goal(sim, ref).shape == (3, 576)
    assert ob.observation(sim, ref).shape == (3, ob.observation_size())
    assert ob.imitation_goal(sim, ref, np.array([0, 15])).shape == (3, 48)


def test_heading_invariance():
    rng = np.random.default_rng(1)
    sim, ref = _random_frame(rng), _random_frame(rng)
    yaw = rng.uniform(-np.pi, np.pi, 3)
    shift = np.concatenate([rng.normal(0, 5, (3, 2)), np.zeros((3, 1))], axis=1)
    a = ob.observation(sim, ref)
    b = ob.observation(_transform(sim, yaw, shift), _transform(ref, yaw, shift))
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_not_invariant_to_pitch_or_height():
    rng = np.random.default_rng(2)
    sim = _random_frame(rng, 1)
    up = ob.BodyFrame(sim.pos + [0, 0, 0.3], sim.rot, sim.lin_vel, sim.ang_vel)
    assert ob.proprioception(up)[0, 0] == ob.proprioception(sim)[0, 0] + 0.3


def test_heading_frame_of_a_yawed_root():
    r = rot_z(np.array([0.7]))
    h = ob.heading_inverse(r)
    np.testing.assert_allclose(h @ r, np.eye(3)[None], atol=1e-12)
    np.testing.assert_allclose(ob.heading_yaw(r), [0.7])


def test_goal_is_zero_difference_on_the_reference():
    rng = np.random.default_rng(3)
    sim = _random_frame(rng)
    goal = ob.imitation_goal(sim, sim).reshape(3, 24, 24)
    np.testing.assert_allclose(goal[..., 0:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(goal[..., 3:9], np.tile([1.0, 0, 0, 0, 1, 0], (3, 24, 1)),
                               atol=1e-12)
    np.testing.assert_allclose(goal[..., 9:15], 0.0, atol=1e-12)


def test_rot6d_of_identity():
    np.testing.assert_array_equal(ob.rot6d(np.eye(3)), [1, 0, 0, 0, 1, 0])


def test_future_goals_repeat_the_root_relative_goal_of_later_frames():
    rng = np.random.default_rng(4)
    sim, ref, later, latest = (_random_frame(rng) for _ in range(4))
    obs = ob.observation(sim, ref, None, (later, latest))
    assert obs.shape == (3, ob.observation_size(24, 2)) == (3, 934 + 2 * 216)
    np.testing.assert_array_equal(obs[:, :934], ob.observation(sim, ref))
    sources = ob.future_feature_sources(24, 2)
    for k, frame in enumerate((later, latest)):
        # the features a frame gives as a future goal are those it gives as the next one
        as_next = ob.observation(sim, frame)[:, sources[:216]]
        np.testing.assert_allclose(obs[:, 934 + 216 * k:934 + 216 * (k + 1)], as_next,
                                   atol=1e-12)
    yaw = rng.uniform(-np.pi, np.pi, 3)
    shift = np.concatenate([rng.normal(0, 5, (3, 2)), np.zeros((3, 1))], axis=1)
    moved = ob.observation(*(_transform(f, yaw, shift) for f in (sim, ref)), None,
                           tuple(_transform(f, yaw, shift) for f in (later, latest)))
    np.testing.assert_allclose(moved, obs, atol=1e-9)
    subset = np.array([0, 15])
    assert ob.observation(sim, ref, subset, (later,)).shape == (3, 358 + 48 + 18)
    assert len(ob.future_feature_sources(2, 1)) == 18
