"""SuperTrack: the world model, the replay, the policy loss and the training loop."""

from dataclasses import replace
import json

import numpy as np
import pytest
from simxr_policy.core import observations as obs_lib
from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.evaluate import evaluate
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.core.ppo import PPOConfig, RolloutBuffer
from simxr_policy.core.ppo_rollout import collect_rollout
from simxr_policy.core.supertrack import (collect, policy_loss, ReferenceWindows, Replay,
                                          SuperTrackConfig)
from simxr_policy.core.train import train
from simxr_policy.core.train_config import FINAL, LAST
from simxr_policy.core.train_run import deterministic_policy
from simxr_policy.core.train_supertrack import WORLD_MODEL
from simxr_policy.core.world_model import (open_loop_error, rollout_loss, tick_changes,
                                           WorldModel, WorldModelConfig)
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.motion.rotations import axis_angle_to_mat, axis_angle_to_mat_torch, \
    quat_to_mat
from simxr_sim.core.reference import build_library
import torch

MOTIONS = ('procedural:stand:1', 'procedural:walk:2')
DT = 1.0 / 30.0


@pytest.fixture(scope='module')
def library():
    return build_library(MOTIONS, 30.0)


@pytest.fixture(scope='module')
def filled(library):
    """Fill a replay with 40 ticks of 4 environments under a small random policy."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    cfg = EnvConfig(num_envs=4, num_workers=1, max_episode_ticks=15)
    model = ActorCritic(cfg.obs_size, 69, NetworkConfig(actor_hidden=(32,),
                                                        critic_hidden=(32,)))
    replay, episode = Replay(64, 4), np.zeros(4, np.int64)
    env = ImitationEnv(cfg, library)
    stats = collect(model, env, replay, episode, rng, 40, env.reset_all(rng))
    yield env, model, replay, episode, stats
    env.close()


class _Fixed(torch.nn.Module):
    """A network that outputs what it was given, whatever its input."""

    def __init__(self, out):
        super().__init__()
        self.out = out

    def forward(self, x):
        return self.out


def _torch(frame):
    return obs_lib.BodyFrame(**{k: torch.tensor(getattr(frame, k)) for k in
                                ('pos', 'rot', 'lin_vel', 'ang_vel')})


def test_the_observation_is_one_code_for_numpy_and_torch():
    rng = np.random.default_rng(1)

    def frame():
        q = rng.normal(size=(3, 24, 4))
        return obs_lib.BodyFrame(pos=rng.normal(size=(3, 24, 3)),
                                 rot=quat_to_mat(q / np.linalg.norm(q, axis=-1, keepdims=True)),
                                 lin_vel=rng.normal(size=(3, 24, 3)),
                                 ang_vel=rng.normal(size=(3, 24, 3)))
    sim, ref = frame(), frame()
    for bodies in (None, np.array([0, 5, 9])):
        want = obs_lib.observation(sim, ref, bodies)
        got = obs_lib.observation(_torch(sim), _torch(ref), bodies)
        assert isinstance(got, torch.Tensor)
        np.testing.assert_allclose(got.numpy(), want, atol=1e-12)


def test_torch_rodrigues_matches_numpy_and_is_differentiable_at_zero():
    v = np.random.default_rng(2).normal(size=(6, 3))
    v[0], v[1] = 0.0, 1e-7
    np.testing.assert_allclose(axis_angle_to_mat_torch(torch.tensor(v)).numpy(),
                               axis_angle_to_mat(v), atol=1e-12)
    x = torch.zeros(3, requires_grad=True)
    (axis_angle_to_mat_torch(x) @ torch.tensor([1.0, 2.0, 3.0])).sum().backward()
    assert torch.isfinite(x.grad).all() and x.grad.abs().sum() > 0


def test_the_replay_keeps_windows_inside_one_episode(filled):
    _, _, replay, episode, _ = filled
    assert replay.size == 40 and episode.max() >= 2   # 15-tick episodes: resets happened
    rng = np.random.default_rng(3)
    slots, envs = replay.sample(rng, 8, 200)
    assert slots.shape == (9, len(envs)) and len(envs) > 0
    ep = replay.episode[slots, envs[None, :]]
    assert (ep == ep[:1]).all()
    # consecutive slots of a window are consecutive frames of the reference
    frames = replay.frame[slots, envs[None, :]]
    assert (np.diff(frames, axis=0) == 1).all()
    assert replay.sample(rng, 64, 10) is None   # longer than what is held
    # the transitions of the last 5 ticks: 4 envs x 5, less those that cross a reset
    (starts, ends), envs = replay.latest(5)
    assert 0 < len(envs) <= 20 and (replay.episode[starts, envs] == replay.episode[ends, envs]
                                    ).all()
    assert (replay.frame[ends, envs] - replay.frame[starts, envs] == 1).all()


def test_the_replay_wraps_around(library):
    rng = np.random.default_rng(4)
    cfg = EnvConfig(num_envs=2, num_workers=1, max_episode_ticks=None)
    model = ActorCritic(cfg.obs_size, 69, NetworkConfig(actor_hidden=(16,),
                                                        critic_hidden=(16,)))
    with ImitationEnv(cfg, library) as env:
        replay, episode = Replay(10, 2), np.zeros(2, np.int64)
        collect(model, env, replay, episode, rng, 25, env.reset_all(rng))
    assert replay.size == 10 and replay.head == 5
    slots, envs = replay.sample(rng, 4, 50)
    frames = replay.frame[slots, envs[None, :]]
    assert (np.diff(frames, axis=0) == 1).all()


def test_an_exact_prediction_integrates_to_the_real_velocities(filled):
    _, _, replay, _, _ = filled
    slots, envs = replay.sample(np.random.default_rng(5), 1, 16)
    before, after = replay.states(slots, envs)
    targets = torch.from_numpy(replay.targets[slots[0], envs])
    model = WorldModel(WorldModelConfig(hidden=(8,)), DT)
    model.observe(before, targets, after)
    change = tick_changes(before, after)
    std = torch.sqrt(model.out_norm.var + model.out_norm.eps)
    model.net = _Fixed(((change - model.out_norm.mean) / std).float())
    pred = model(before, targets)
    for name in ('pos', 'rot', 'lin_vel', 'ang_vel', 'hinge', 'hinge_vel'):
        np.testing.assert_allclose(getattr(pred, name).numpy(), getattr(after, name).numpy(),
                                   atol=1e-4)
    # integrating the mean of the two velocities instead would miss (the reason the model
    # predicts the travel too): a fast body moves 1 cm or more away from it in one tick
    mean_v = 0.5 * (before.lin_vel + after.lin_vel)
    assert (before.pos + DT * mean_v - after.pos).abs().max() > 0.01
    eye = torch.eye(3).expand_as(pred.rot)
    assert (pred.rot @ pred.rot.transpose(-1, -2) - eye).abs().max() < 1e-5


def test_the_world_model_learns_the_real_ticks(filled):
    _, _, replay, _, _ = filled
    torch.manual_seed(0)
    rng = np.random.default_rng(6)
    model = WorldModel(WorldModelConfig(hidden=(64, 64)), DT)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    slots, envs = replay.sample(rng, 4, 64)
    states = replay.states(slots, envs)
    targets = torch.from_numpy(replay.targets[slots[:-1], envs[None, :]])
    for k in range(4):
        model.observe(states[k], targets[k], states[k + 1])
    losses = []
    for _ in range(60):
        loss = rollout_loss(model, states, targets)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.5 * losses[0]
    drift = open_loop_error(model, states, targets)
    assert drift.shape == (4,) and (drift > 0).all() and drift[-1] > drift[0]


def test_the_policy_loss_reaches_the_actor_through_a_frozen_world_model(filled):
    env, model, replay, _, _ = filled
    cfg = SuperTrackConfig(policy_window_ticks=3, replay_ticks=16,
                           world_model=WorldModelConfig(hidden=(16,), window_ticks=2))
    world = WorldModel(cfg.world_model, DT)
    for p in world.parameters():
        p.requires_grad_(False)
    slots, envs = replay.sample(np.random.default_rng(7), 3, 8)
    start = replay.states(slots[:1], envs)[0]
    refs, hinges = ReferenceWindows(env).frames(replay.motion[slots[0], envs],
                                                replay.frame[slots[0], envs], 3)
    assert len(refs) == 3 and hinges.shape == (3, len(envs), 69)
    model.zero_grad()
    loss, stats = policy_loss(model, world, start, refs, hinges, 0.5, cfg)
    loss.backward()
    grads = [p.grad for p in model.actor.parameters()]
    assert all(g is not None and torch.isfinite(g).all() for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    assert all(p.grad is None for p in world.parameters())
    assert all(p.grad is None for p in model.critic.parameters())
    assert stats['policy_track'] > 0


def test_episode_lengths_count_across_rollouts(library):
    """A PPO rollout of 5 ticks reports episodes of up to 12 ticks (its start included)."""
    rng = np.random.default_rng(8)
    cfg = EnvConfig(num_envs=2, num_workers=1, max_episode_ticks=12, max_distance=5.0)
    model = ActorCritic(cfg.obs_size, 69, NetworkConfig(actor_hidden=(16,),
                                                        critic_hidden=(16,)))
    buffer = RolloutBuffer(5, 2, cfg.obs_size, 69, torch.device('cpu'))
    lengths = []
    with ImitationEnv(cfg, library) as env:
        obs = env.reset_all(rng)
        for _ in range(6):
            stats = collect_rollout(model, env, buffer, obs, rng, 0.99)
            obs, lengths = stats.obs, lengths + stats.episode_lengths
    assert max(lengths) > 5 and max(lengths) <= 12


def test_supertrack_config_refuses_windows_longer_than_the_replay():
    with pytest.raises(PolicyConfigError, match='replay_ticks'):
        SuperTrackConfig(replay_ticks=40, policy_window_ticks=32)
    with pytest.raises(PolicyConfigError, match='algo'):
        from simxr_policy.core.train_config import TrainConfig
        TrainConfig(algo='sac')


def test_a_supertrack_run_trains_checkpoints_resumes_and_evaluates(tmp_path, tiny_config):
    cfg = replace(tiny_config, algo='supertrack', total_iterations=4, checkpoint_every=2,
                  ppo=PPOConfig(),
                  supertrack=SuperTrackConfig(
                      replay_ticks=16, collect_ticks=6, warmup_iterations=1,
                      world_model_updates=2, policy_updates=1, policy_window_ticks=4,
                      policy_batch_windows=4,
                      world_model=WorldModelConfig(hidden=(16,), window_ticks=2,
                                                   batch_windows=4)))
    quiet = {'progress': lambda s: None}
    part = train(cfg, tmp_path / 'run', stop_at=2, **quiet)
    assert part.iteration == 2 and (tmp_path / 'run' / LAST).is_file()
    assert (tmp_path / 'run' / WORLD_MODEL).is_file()
    done = train(cfg, tmp_path / 'run', resume=True, **quiet)
    assert done.iteration == 4 and done.checkpoint.name == FINAL
    rows = [json.loads(x) for x in (tmp_path / 'run' / 'scalars.jsonl').read_text().splitlines()]
    assert [r['iteration'] for r in rows] == [0, 1, 2, 3]
    assert 'loss/policy_track' in rows[1] and 'loss/policy_track' not in rows[0]
    assert all(np.isfinite(r['loss/world_model']) for r in rows)
    # the policy is an imitator like PPO's: the evaluator plays it
    from simxr_policy.core import checkpoint as ckpt
    model = ActorCritic(cfg.env.obs_size, 69, cfg.network)
    model.load_state_dict(ckpt.load(done.checkpoint).model_state())
    library = build_library(cfg.motions, 30.0)
    eval_cfg = replace(cfg.env, num_envs=2, random_start=False, max_episode_ticks=None)
    with ImitationEnv(eval_cfg, library, auto_reset=False) as env:
        result = evaluate(deterministic_policy(model), env)
    assert result.summary()['num_motions'] == 2
