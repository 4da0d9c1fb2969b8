"""The sampling-based tracker: physics snapshots, committed paths that replay, determinism."""

from dataclasses import replace

import numpy as np
import pytest
from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.sampling_tracker import track, tracker_env_config, TrackerConfig
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.batch import BatchPhysics
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library
from simxr_sim.errors import ResetError

SMALL = TrackerConfig(num_samples=4, window_ticks=2, lookahead_ticks=2, max_retries=2)


@pytest.fixture(scope='module')
def library():
    return build_library(['procedural:walk:1:0'], 30.0)


def _zero_policy(obs):
    return np.zeros((len(obs), smpl.NUM_DOF))


def test_a_restored_snapshot_repeats_the_ticks_bit_for_bit():
    rng = np.random.default_rng(0)
    with BatchPhysics(2, num_workers=1) as physics:
        for _ in range(3):
            physics.step(0.2 * rng.standard_normal((2, smpl.NUM_DOF)))
        snapshot = physics.snapshot(0)
        targets = [0.2 * rng.standard_normal((2, smpl.NUM_DOF)) for _ in range(4)]
        first = []
        for t in targets:
            physics.step(t)
            first.append(physics.read_state().joint_pos[0].copy())
        physics.restore(np.arange(2), snapshot)
        for t, want in zip(targets, first):
            physics.step(np.stack([t[0], t[0]]))
            got = physics.read_state().joint_pos
            np.testing.assert_array_equal(got[0], want)
            np.testing.assert_array_equal(got[1], want)
        with pytest.raises(ResetError, match='snapshot'):
            physics.restore(np.arange(1), snapshot[:-1])


def _tracker_env(library):
    return ImitationEnv(tracker_env_config(EnvConfig(num_workers=1), SMALL), library,
                        auto_reset=False)


@pytest.mark.parametrize('selection', ['best', 'average'])
def test_the_committed_path_is_what_its_actions_do(library, selection):
    config = replace(SMALL, selection=selection)
    with _tracker_env(library) as env:
        result = track(env, _zero_policy, 0, config)
    last = library[library.names[0]].num_frames - 1
    assert result.actions.shape == (last, smpl.NUM_DOF) and len(result.distances) == last
    assert result.observations.shape == (last, env.config.obs_size)
    assert result.sim_ticks >= SMALL.num_samples * last
    # Replayed alone from the first frame, the kept actions give the same path.
    replay_config = EnvConfig(num_envs=1, num_workers=1, max_distance=1e3,
                              max_episode_ticks=None, random_start=False)
    with ImitationEnv(replay_config, library, auto_reset=False) as env:
        env.reset(np.arange(1), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64))
        env.state = env.physics.read_state()
        obs = env.observe()
        for t, action in enumerate(result.actions):
            np.testing.assert_allclose(obs[0], result.observations[t], rtol=1e-6, atol=1e-6)
            out = env.step(action[None].astype(np.float64), None)
            obs = out.obs
            assert out.distance[0] == pytest.approx(result.distances[t], abs=1e-6)


def test_the_tracker_repeats_itself_and_checks_its_environment(library):
    with _tracker_env(library) as env:
        a = track(env, _zero_policy, 0, SMALL)
        b = track(env, _zero_policy, 0, SMALL)
    np.testing.assert_array_equal(a.actions, b.actions)
    with ImitationEnv(EnvConfig(num_envs=2, num_workers=1), library, auto_reset=False) as env:
        with pytest.raises(PolicyConfigError, match='4 environments'):
            track(env, _zero_policy, 0, SMALL)
    with pytest.raises(PolicyConfigError, match='num_samples'):
        TrackerConfig(num_samples=1)
    with pytest.raises(PolicyConfigError, match='selection'):
        TrackerConfig(selection='worst')


@pytest.mark.parametrize('selection', ['best', 'average'])
def test_a_candidate_whose_physics_diverged_is_never_kept(library, selection):
    # Every candidate but the first gets non-finite targets: the batch flags it as diverged
    # and puts it back with zero velocities, which no actuator could do; only candidate 0
    # (the policy's own zero action, no noise) may be committed.
    def diverging_policy(obs):
        action = np.zeros((len(obs), smpl.NUM_DOF))
        action[1:] = np.nan
        return action

    with _tracker_env(library) as env:
        result = track(env, diverging_policy, 0, replace(SMALL, selection=selection))
    np.testing.assert_array_equal(result.actions, 0.0)
    assert np.isfinite(result.distances).all()
