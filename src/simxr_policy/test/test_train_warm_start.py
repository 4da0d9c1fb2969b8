"""The imitator's termination curriculum and warm start (issue 10 leads)."""

from dataclasses import replace

import pytest
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.core.shipped import shipped_checkpoint
from simxr_policy.core.train_config import termination_distance, TrainConfig
from simxr_policy.core.train_run import warm_start
from simxr_policy.errors import PolicyConfigError
import torch


def test_termination_curriculum_anneals_linearly_then_holds():
    config = TrainConfig(max_distance_start=0.5, curriculum_iterations=100)
    assert termination_distance(config, 0) == pytest.approx(0.5)
    assert termination_distance(config, 50) == pytest.approx(0.375)
    assert termination_distance(config, 100) == pytest.approx(0.25)
    assert termination_distance(config, 5000) == pytest.approx(0.25)
    assert termination_distance(replace(config, max_distance_start=None), 0) == 0.25
    with pytest.raises(PolicyConfigError):
        TrainConfig(max_distance_start=-1.0)


def test_warm_start_takes_the_actor_and_leaves_the_critic():
    config = TrainConfig()
    model = ActorCritic(config.env.obs_size, 69, NetworkConfig())
    critic = {k: v.clone() for k, v in model.state_dict().items() if k.startswith('critic.')}
    warm_start(model, shipped_checkpoint())
    state = model.state_dict()
    assert all(torch.equal(state[k], v) for k, v in critic.items())
    assert float(state['obs_norm.count']) > 1.0          # the shipped statistics came in
    small = ActorCritic(config.env.obs_size, 69, NetworkConfig(actor_hidden=(32,)))
    with pytest.raises(PolicyConfigError, match='does not fit'):
        warm_start(small, shipped_checkpoint())


def test_a_field_added_since_a_checkpoint_counts_as_its_default():
    from simxr_policy.core.train_run import _with_defaults
    stored = {'seed': 3, 'env': {'num_envs': 8}}
    defaults = {'seed': 0, 'critic_warmup_iterations': 0, 'env': {'num_envs': 64, 'k': 1}}
    assert _with_defaults(stored, defaults) == {
        'seed': 3, 'critic_warmup_iterations': 0, 'env': {'num_envs': 8, 'k': 1}}


def test_a_policy_without_future_frames_warm_starts_one_with_them_unchanged():
    from simxr_policy.core.env import EnvConfig
    from simxr_policy.core.observations import future_feature_sources
    plain = TrainConfig()
    ahead = replace(plain, env=replace(plain.env, future_ticks=(5, 15)))
    old = ActorCritic(plain.env.obs_size, 69, NetworkConfig())
    warm_start(old, shipped_checkpoint())
    new = ActorCritic(ahead.env.obs_size, 69, NetworkConfig())
    warm_start(new, shipped_checkpoint(), ahead.env)
    obs = torch.randn(8, ahead.env.obs_size, dtype=torch.float64) * 0.3
    sources = torch.as_tensor(future_feature_sources(24, 2))
    base = plain.env.obs_size
    assert torch.equal(new.obs_norm.mean[base:], old.obs_norm.mean[sources])
    # the new inputs have zero weight: the same actions whatever the frames ahead hold
    torch.testing.assert_close(new.act_deterministic(obs.float()),
                               old.act_deterministic(obs[:, :base].float()))
    with pytest.raises(PolicyConfigError, match='future_ticks'):
        EnvConfig(future_ticks=(1, 5))
    with pytest.raises(PolicyConfigError, match='future_ticks'):
        EnvConfig(future_ticks=(15, 5))
    with pytest.raises(PolicyConfigError, match='supertrack'):
        replace(ahead, algo='supertrack')
