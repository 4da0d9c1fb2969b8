"""
One PPO rollout: ``rollout_steps`` ticks of every environment under the stochastic policy.

The observation normalizer learns from what it sees as the rollout goes; the buffer keeps
the normalized observations, actions, log-probabilities, rewards (truncated episodes
bootstrapped with the critic's value of their last observation), ends and values that GAE
and the PPO update need. The statistics returned are what the learning curve shows.
"""

from __future__ import annotations

from dataclasses import dataclass
import time

import numpy as np
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.networks import ActorCritic
from simxr_policy.core.ppo import RolloutBuffer
from simxr_policy.core.reward import TERMS
import torch


@dataclass
class RolloutStats:
    """
    What one rollout did.

    Fields:
        obs: the observations after its last tick (the next rollout starts there).
        term_means: each reward term's mean per tick.
        episode_returns, episode_lengths: of the episodes that ended in it (ticks), counted
            from their start, which may lie in an earlier rollout.
        falls: terminated (failed) episodes.
        ticks: environment ticks (num_envs x steps).
        wall_s: its wall time (physics and inference).

    """

    obs: np.ndarray
    term_means: dict[str, float]
    episode_returns: list[float]
    episode_lengths: list[float]
    falls: int
    ticks: int
    wall_s: float


def collect_rollout(model: ActorCritic, env: ImitationEnv, buffer: RolloutBuffer,
                    obs: np.ndarray, rng: np.random.Generator, gamma: float) -> RolloutStats:
    """Fill ``buffer`` with ``buffer.steps`` ticks of ``env`` from ``obs``; return the stats."""
    t_start = time.perf_counter()
    device = buffer.obs.device
    n, steps = env.num_envs, buffer.steps

    def tensor(array: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(array, dtype=torch.float32, device=device)

    term_sums = dict.fromkeys(TERMS, 0.0)
    finished_ret: list[float] = []
    finished_len: list[float] = []
    falls = 0
    for t in range(steps):
        obs_t = tensor(obs)
        model.obs_norm.update(obs_t)
        obs_n = model.obs_norm(obs_t)
        with torch.no_grad():
            dist = model.distribution(obs_n)
            action = dist.sample()
            logprob = dist.log_prob(action).sum(-1)
            value = model.value(obs_n)
        result = env.step(action.cpu().numpy(), rng)
        reward = tensor(result.reward)
        if result.truncated.any():  # bootstrap truncated episodes
            with torch.no_grad():
                final_v = model.value(model.obs_norm(tensor(result.final_obs)))
            reward += gamma * final_v * tensor(result.truncated)
        done = result.terminated | result.truncated
        buffer.add(t, obs_n, action, logprob, reward, tensor(done), value)
        obs = result.obs
        for k in TERMS:
            term_sums[k] += float(result.terms[k].mean())
        finished_ret += result.episode_return[done].tolist()
        finished_len += result.episode_ticks[done].tolist()
        falls += int(result.terminated.sum())
    return RolloutStats(obs=obs, term_means={k: v / steps for k, v in term_sums.items()},
                        episode_returns=finished_ret, episode_lengths=finished_len,
                        falls=falls, ticks=n * steps, wall_s=time.perf_counter() - t_start)
