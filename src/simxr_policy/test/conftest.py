"""Shared fixtures of the simxr_policy tests: tiny motion libraries and configs."""

import pytest
from simxr_policy.core.env import EnvConfig
from simxr_policy.core.ppo import PPOConfig
from simxr_policy.core.sampler import SamplerConfig
from simxr_policy.core.train_config import TrainConfig

TINY_MOTIONS = ('procedural:stand:1', 'procedural:walk:1')


@pytest.fixture
def tiny_config() -> TrainConfig:
    """Return a training run of a few hundred ticks, in-process physics, small networks."""
    from simxr_policy.core.networks import NetworkConfig
    return TrainConfig(
        motions=TINY_MOTIONS, total_iterations=4, checkpoint_every=2, torch_threads=1,
        env=EnvConfig(num_envs=3, num_workers=1, max_episode_ticks=20),
        ppo=PPOConfig(rollout_steps=6, epochs=2, minibatches=2),
        network=NetworkConfig(actor_hidden=(32,), critic_hidden=(32,)),
        sampler=SamplerConfig(eval_every=2))
