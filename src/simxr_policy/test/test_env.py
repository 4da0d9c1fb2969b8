"""The batched imitation environment, the sampler and the evaluator."""

import numpy as np
import pytest
from simxr_policy.core.env import absolute_action_scale, EnvConfig, ImitationEnv
from simxr_policy.core.evaluate import evaluate, LOCOMOTION_SPEED_MPS
from simxr_policy.core.observations import observation_size
from simxr_policy.core.sampler import HardNegativeSampler, SamplerConfig
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.reference import build_library

TINY_MOTIONS = ('procedural:stand:1', 'procedural:walk:1')


@pytest.fixture(scope='module')
def library():
    return build_library(TINY_MOTIONS, 30.0)


def test_zero_residual_is_the_pd_baseline(library):
    with ImitationEnv(EnvConfig(num_envs=2, num_workers=1), library) as env:
        env.reset(np.arange(2), np.array([0, 1]), np.array([3, 7]))
        targets = env.targets(np.zeros((2, 69)))
        np.testing.assert_array_equal(targets[0], library[TINY_MOTIONS[0]].hinge_pos[4])
        np.testing.assert_array_equal(targets[1], library[TINY_MOTIONS[1]].hinge_pos[8])


def test_step_shapes_resets_and_truncation(library):
    rng = np.random.default_rng(0)
    cfg = EnvConfig(num_envs=3, num_workers=1, max_episode_ticks=4)
    with ImitationEnv(cfg, library) as env:
        obs = env.reset_all(rng)
        assert obs.shape == (3, observation_size())
        ends = 0
        for _ in range(6):
            out = env.step(np.zeros((3, 69)), rng)
            assert out.obs.shape == obs.shape and out.reward.shape == (3,)
            assert not (out.terminated & out.truncated).any()
            assert np.isfinite(out.obs).all()
            ends += int((out.terminated | out.truncated).sum())
            assert (env.ticks <= 4).all()
        assert ends >= 3


def test_batched_references_and_resets_match_the_tracks(library):
    """The frame table's gathers equal the tracks' own arrays and ``reset_state``."""
    from simxr_sim.core.motion.rotations import quat_to_mat
    from simxr_sim.errors import ResetError
    rng = np.random.default_rng(1)
    cfg = EnvConfig(num_envs=4, num_workers=1)
    with ImitationEnv(cfg, library) as env:
        motion, frames = np.array([1, 0, 1, 0]), np.array([0, 5, 29, 2])
        env.reset(np.arange(4), motion, frames)
        state = env.physics.read_state()
        ref = env.reference(frames + 40)  # past the end: clamped to the last frame
        for i, (m, f) in enumerate(zip(motion, frames)):
            track = library[TINY_MOTIONS[m]]
            start = track.reset_state(int(f))
            np.testing.assert_array_equal(state.joint_pos[i], start.joint_pos)
            np.testing.assert_array_equal(state.root_pos[i], start.root_pos)
            last = track.num_frames - 1
            np.testing.assert_array_equal(ref.pos[i], track.body_pos[last])
            np.testing.assert_array_equal(ref.rot[i], quat_to_mat(track.body_quat[last]))
            np.testing.assert_array_equal(env.reference_hinges(frames)[i], track.hinge_pos[f])
        end = library[TINY_MOTIONS[0]].num_frames
        with pytest.raises(ResetError, match=f'frame {end} does not exist'):
            env.reset(np.array([0]), np.array([0]), np.array([end]))
        env.reset_all(rng)
        for _ in range(3):
            env.step(rng.normal(size=(4, 69)) * 0.1, rng)
        ids = np.array([3, 1])
        np.testing.assert_array_equal(env.observe(ids), env.observe()[ids])


def test_a_target_lead_adds_the_reference_velocity_in_the_env_and_the_imitator(library):
    import torch
    from simxr_policy.core.imitator import Imitator
    from simxr_policy.core.networks import ActorCritic
    cfg = EnvConfig(num_envs=1, num_workers=1, target_lead_s=0.05)
    track = library[TINY_MOTIONS[1]]
    with ImitationEnv(cfg, library) as env:
        env.reset(np.arange(1), np.array([1]), np.array([7]))
        env.state = env.physics.read_state()
        np.testing.assert_allclose(env.targets(np.zeros((1, 69)))[0],
                                   track.hinge_pos[8] + 0.05 * track.hinge_vel[8])
        state = env.physics.read_state()
        one = type(state)(**{k: getattr(state, k)[0] for k in (
            'time', 'body_pos', 'body_quat', 'body_lin_vel', 'body_ang_vel', 'joint_pos',
            'joint_vel', 'floor_contact', 'joint_torque')})
        imitator = Imitator(ActorCritic(cfg.obs_size, 69), cfg, {})
        action = imitator.model.act_deterministic(torch.as_tensor(
            env.observe(), dtype=torch.float32)).numpy().astype(np.float64)
        np.testing.assert_allclose(imitator.act(one, track, 7), env.targets(action)[0],
                                   atol=1e-6)
    with pytest.raises(PolicyConfigError, match='target_lead_s'):
        EnvConfig(target_lead_s=0.05, action_mode='absolute')
    with pytest.raises(PolicyConfigError, match='target_lead_s'):
        EnvConfig(target_lead_s=-0.01)


def test_future_frames_in_the_observation_match_the_imitator_s_own_path(library):
    """The env's future goals clamp at the last frame; ``Imitator.act`` reads the same."""
    import torch
    from simxr_policy.core.imitator import Imitator
    from simxr_policy.core.networks import ActorCritic
    from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
    cfg = EnvConfig(num_envs=2, num_workers=1, future_ticks=(5, 15))
    with ImitationEnv(cfg, library) as env:
        last = library[TINY_MOTIONS[1]].num_frames - 1
        env.reset(np.arange(2), np.array([1, 1]), np.array([0, last - 8]))
        env.state = env.physics.read_state()
        obs = env.observe()
        assert obs.shape == (2, observation_size(24, 2))
        base = observation_size()
        # 15 ticks ahead of frame last - 8 is past the end: the last frame, as 8 ahead is
        env.frame[1] = last - 15
        clamped = env.observe()
        np.testing.assert_array_equal(obs[1, base + 216:], clamped[1, base + 216:])
        model = ActorCritic(cfg.obs_size, 69)
        torch.nn.init.normal_(model.actor[-1].weight, std=0.1)
        imitator = Imitator(model, cfg, {})
        state = HumanoidStateArrays(**{k: getattr(env.state, k)[0] for k in (
            'time', 'body_pos', 'body_quat', 'body_lin_vel', 'body_ang_vel', 'joint_pos',
            'joint_vel', 'floor_contact', 'joint_torque')})
        want = env.targets(model.act_deterministic(torch.as_tensor(
            obs, dtype=torch.float32)).numpy().astype(np.float64))[0]
        got = imitator.act(state, library[TINY_MOTIONS[1]], 0)
        np.testing.assert_allclose(got, want, atol=1e-6)


def test_absolute_scale_and_config_errors():
    scale = absolute_action_scale()
    assert scale.shape == (69,) and scale.max() == pytest.approx(np.pi)
    with pytest.raises(PolicyConfigError, match='action_mode'):
        EnvConfig(action_mode='torque')
    with pytest.raises(PolicyConfigError, match='Nose'):
        EnvConfig(tracked_bodies=('Nose',))


def test_sampler_upweights_failures():
    s = HardNegativeSampler(['a', 'b', 'c'], SamplerConfig(boost=3.0))
    np.testing.assert_allclose(s.probabilities, 1 / 3)
    s.update(['b'], iteration=5)
    np.testing.assert_allclose(s.probabilities, [1 / 6, 4 / 6, 1 / 6])
    draws = s.sample(np.random.default_rng(0), 3000)
    assert abs((draws == 1).mean() - 4 / 6) < 0.05
    other = HardNegativeSampler(['a', 'b', 'c'])
    other.load_state_dict(s.state_dict())
    np.testing.assert_array_equal(other.weights, s.weights)
    assert s.history[-1] == {'iteration': 5, 'failed': ['b'], 'num_failed': 1,
                             'num_motions': 3}


def test_evaluate_reports_every_motion(library):
    cfg = EnvConfig(num_envs=1, num_workers=1, max_distance=0.5, max_episode_ticks=None,
                    random_start=False)
    with ImitationEnv(cfg, library, auto_reset=False) as env:
        result = evaluate(lambda o: np.zeros((len(o), 69)), env)
    assert [m.name for m in result.motions] == list(TINY_MOTIONS)
    summary = result.summary()
    assert 0.0 <= summary['success_rate'] <= 1.0
    assert 0.0 < summary['mean_time_up_s'] <= 1.0
    assert 0.0 < summary['g_mpjpe_mm'] < 500.0
    stand, walk = (m.reference_speed_mps for m in result.motions)
    assert stand < 0.1 < LOCOMOTION_SPEED_MPS < walk   # the split: in place, locomotion


def test_evaluate_plays_past_the_strict_rule_and_matches_the_env_termination(library):
    # A quarter radian on every hinge: a body strays at once, the head and the mean later.
    def push(obs):
        return np.full((len(obs), 69), 0.5)
    cfg = EnvConfig(num_envs=2, num_workers=1, max_distance=0.5, max_episode_ticks=None,
                    random_start=False)
    with ImitationEnv(cfg, library, auto_reset=False) as env:
        result = evaluate(push, env)
        # The env's own any-body termination at 0.5 m, played again by hand.
        env.reset(np.arange(2), np.arange(2), np.zeros(2, dtype=np.int64))
        env.state = env.physics.read_state()
        obs, first = env.observe(), [None, None]
        for tick in range(29):
            out = env.step(push(obs), rng=None)
            obs = out.obs
            first = [f if f is not None or not t else tick for f, t in zip(first, out.terminated)]
    for motion, terminated_at in zip(result.motions, first):
        ep = motion.episode
        assert ep.failure_frame_any_body == terminated_at
        assert ep.failure_frame_any_body < min(ep.failure_frame, ep.failure_frame_phc)
        # Played until both other rules broke (then any_body has too), or to the last frame.
        assert ep.frames == min(29, max(ep.failure_frame, ep.failure_frame_phc) + 1)
        assert ep.figures.scored_frames == ep.failure_frame > 0
    assert result.failed_by('any_body') == tuple(TINY_MOTIONS)
    assert result.summary()['success_rate_any_body'] == 0.0


def test_stepping_some_environments_keeps_the_others_frames_and_states(library):
    cfg = EnvConfig(num_envs=3, num_workers=1, max_episode_ticks=None, random_start=False)
    with ImitationEnv(cfg, library, auto_reset=False) as env:
        env.reset(np.arange(3), np.array([0, 1, 0]), np.zeros(3, dtype=np.int64))
        env.state = env.physics.read_state()
        before = env.state.body_pos.copy()
        env.step(np.zeros((3, 69)), rng=None, env_ids=np.array([1]))
        assert env.frame.tolist() == [0, 1, 0] and env.ticks.tolist() == [0, 1, 0]
        assert np.array_equal(env.state.body_pos[[0, 2]], before[[0, 2]])
        assert not np.array_equal(env.state.body_pos[1], before[1])


def test_evaluate_gives_each_motion_the_same_ticks_whatever_the_slots(library):
    """Slots refilled longest first: a motion's result does not follow its slot or order."""
    import torch
    from simxr_policy.core.networks import ActorCritic
    from simxr_policy.core.train_run import deterministic_policy
    motions = TINY_MOTIONS + ('procedural:wave:1', 'procedural:squat:2', 'procedural:step:1')
    lib = build_library(motions, 30.0)
    torch.manual_seed(0)
    network = deterministic_policy(ActorCritic(observation_size(), 69))

    def pd_baseline(obs):
        return np.zeros((len(obs), 69))

    def run(policy, slots, order):
        cfg = EnvConfig(num_envs=slots, num_workers=1, max_distance=0.5,
                        max_episode_ticks=None, random_start=False)
        with ImitationEnv(cfg, lib, auto_reset=False) as env:
            done = []
            result = evaluate(policy, env, names=order, record=(motions[2],),
                              progress=lambda d, t: done.append((d, t)))
        assert [m.name for m in result.motions] == list(order)
        assert done[-1] == (len(motions), len(motions)) and len(done) == len(motions)
        return {m.name: m.as_dict() for m in result.motions}, result.trajectories

    # Without a network the physics alone decides: the same bits at any slot count and order
    # (NaN figures of an unscored joint compare equal as NaN).
    (a, traj_a), (b, traj_b) = run(pd_baseline, 2, motions), run(pd_baseline, 4, motions[::-1])
    for name in motions:
        np.testing.assert_equal(a[name], b[name])
    assert list(traj_a) == [motions[2]]
    np.testing.assert_array_equal(traj_a[motions[2]].hinges, traj_b[motions[2]].hinges)
    # A network's row can take other last bits at another position in the batch (its GEMM
    # blocks), so with one the figures agree to rounding.
    (a, _), (b, _) = run(network, 3, motions), run(network, 3, motions[::-1])
    for name in motions:
        assert a[name]['success'] == b[name]['success']
        assert a[name]['g_mpjpe_mm'] == pytest.approx(b[name]['g_mpjpe_mm'], rel=1e-6)
