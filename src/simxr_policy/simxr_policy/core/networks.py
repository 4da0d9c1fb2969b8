"""
The imitator's networks: a Gaussian MLP actor and an MLP critic, with observation statistics.

Separate actor and critic trunks (PHC uses separate MLPs too), SiLU activations, a
state-independent learned log standard deviation. The actor's last layer starts near zero
(gain 0.01), so with residual actions an untrained policy *is* the PD-only baseline plus
exploration noise.
"""

from __future__ import annotations

from dataclasses import dataclass

from simxr_policy.errors import PolicyConfigError
import torch
from torch import nn


@dataclass(frozen=True)
class NetworkConfig:
    """
    Sizes of the networks.

    Fields:
        actor_hidden: hidden layer widths of the actor.
        critic_hidden: hidden layer widths of the critic.
        init_log_std: initial log standard deviation of the actions (action units).
        obs_clip: normalized observations are clipped to +- this value.

    """

    actor_hidden: tuple[int, ...] = (512, 256)
    critic_hidden: tuple[int, ...] = (512, 256)
    init_log_std: float = -2.3
    obs_clip: float = 5.0

    def __post_init__(self) -> None:
        """Check that there is at least one positive layer width."""
        for name in ('actor_hidden', 'critic_hidden'):
            sizes = getattr(self, name)
            if not sizes or any(int(s) < 1 for s in sizes):
                raise PolicyConfigError(f'NetworkConfig.{name} = {sizes!r} needs one or more '
                                        'positive widths')


def mlp(sizes: list[int], out_gain: float) -> nn.Sequential:
    """Linear layers with SiLU in between; orthogonal init, the last with ``out_gain``."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        layer = nn.Linear(a, b)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(layer.weight, gain=out_gain if last else 2 ** 0.5)
        nn.init.zeros_(layer.bias)
        layers.append(layer)
        if not last:
            layers.append(nn.SiLU())
    return nn.Sequential(*layers)


class RunningNorm(nn.Module):
    """Running mean and variance of observations (parallel Welford update), in float64."""

    def __init__(self, size: int, clip: float = 5.0, eps: float = 1e-8) -> None:
        """Start with mean 0, variance 1 and a tiny count."""
        super().__init__()
        self.clip, self.eps = clip, eps
        self.register_buffer('mean', torch.zeros(size, dtype=torch.float64))
        self.register_buffer('var', torch.ones(size, dtype=torch.float64))
        self.register_buffer('count', torch.tensor(1e-4, dtype=torch.float64))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Fold a batch (B, size) into the statistics."""
        x = x.to(torch.float64)
        b_mean, b_var, b_count = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        delta = b_mean - self.mean
        total = self.count + b_count
        self.mean += delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta ** 2 * self.count * b_count / total
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalize and clip (float32 out)."""
        y = (x.to(torch.float64) - self.mean) / torch.sqrt(self.var + self.eps)
        return y.clamp(-self.clip, self.clip).to(torch.float32)


class ActorCritic(nn.Module):
    """Gaussian policy pi(a | o) and value V(o) over normalized observations."""

    def __init__(self, obs_size: int, act_size: int,
                 config: NetworkConfig = NetworkConfig()) -> None:
        """Build both networks and the observation normalizer."""
        super().__init__()
        self.config = config
        self.obs_size, self.act_size = obs_size, act_size
        self.obs_norm = RunningNorm(obs_size, config.obs_clip)
        self.actor = mlp([obs_size, *config.actor_hidden, act_size], out_gain=0.01)
        self.critic = mlp([obs_size, *config.critic_hidden, 1], out_gain=1.0)
        self.log_std = nn.Parameter(torch.full((act_size,), float(config.init_log_std)))

    def value(self, obs_n: torch.Tensor) -> torch.Tensor:
        """Return the values V (B,) of *normalized* observations."""
        return self.critic(obs_n).squeeze(-1)

    def distribution(self, obs_n: torch.Tensor) -> torch.distributions.Normal:
        """Return the action distribution of *normalized* observations."""
        mean = self.actor(obs_n)
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))

    @torch.no_grad()
    def act_deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        """Mean action of raw observations (inference and evaluation)."""
        return self.actor(self.obs_norm(obs))
