"""
PPO pieces: configuration, rollout buffer, GAE, the learning-rate schedule and one update.

Clipped surrogate objective, clipped value loss, entropy bonus, advantage normalization per
minibatch, global gradient-norm clipping, a linear learning-rate decay (Schulman et al.
2017; the cleanrl ``ppo_continuous_action`` layout). Truncated episodes are bootstrapped by
adding ``gamma V(final_obs)`` to their last reward before GAE.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
import math

from simxr_policy.core.networks import ActorCritic
from simxr_policy.errors import PolicyConfigError
import torch
from torch import nn


@dataclass(frozen=True)
class PPOConfig:
    """
    PPO hyper-parameters.

    Fields:
        rollout_steps: ticks per environment per iteration.
        epochs: passes over a rollout per update.
        minibatches: minibatches per epoch.
        lr_schedule: 'adaptive' (rl_games / PHC: divide the rate by 1.5 when the last
            update's KL exceeded 2 ``target_kl``, multiply by 1.5 below half of it, within
            [``lr_final``, 10 ``lr``]) or 'linear' (from ``lr`` to ``lr_final`` over
            ``total_iterations``).
        lr, lr_final: Adam learning rate (initial) and its floor / final value.
        critic_lr: the critic's Adam rate, fixed; None: the actor's (adapted with it, as in
            rl_games / PHC). The adaptive schedule follows the policy's KL, which says
            nothing about how fast a value function may learn: at PHC's ~1e-5 the fresh
            critic of a warm start was still fitting its returns a million ticks later
            (value loss 7.3 -> 1.2 over 320 iterations), and its errors are the advantages'
            noise.
        target_kl: the adaptive schedule's KL target per update.
        gamma, gae_lambda: discount and GAE lambda.
        clip: policy ratio clip.
        value_clip: value change clip (None: plain MSE).
        vf_coef, ent_coef: value loss and entropy weights.
        max_grad_norm: global gradient norm clip.
        min_log_std: lower bound on the learned log standard deviation.
        smooth_coef: weight of the temporal smoothness loss of CAPS (Mysore et al., ICRA
            2021): the mean squared change of the *mean* action between successive ticks of
            an episode. A reward on the sampled actions' change would mostly charge the
            exploration noise (2 sigma^2 a hinge, which the policy cannot change); this term
            regularizes what the deterministic policy does. 0 turns it off.
        bc_coef: weight of the behaviour-cloning term on demonstrations (DAPG, Rajeswaran
            et al. 2018): the mean squared error of the mean action against a demonstration
            minibatch as large as the PPO one, at every gradient step. Used only with
            demonstrations (``TrainConfig.demos``); 0 turns it off.

    """

    rollout_steps: int = 32
    lr_schedule: str = 'adaptive'
    target_kl: float = 0.01
    epochs: int = 4
    minibatches: int = 4
    lr: float = 1e-4
    lr_final: float = 1e-6
    critic_lr: float | None = None
    gamma: float = 0.97
    gae_lambda: float = 0.95
    clip: float = 0.2
    value_clip: float | None = None
    vf_coef: float = 0.5
    ent_coef: float = 0.0
    max_grad_norm: float = 1.0
    min_log_std: float = -3.0
    smooth_coef: float = 0.0
    bc_coef: float = 0.0

    def __post_init__(self) -> None:
        """Check ranges."""
        if self.rollout_steps < 1 or self.epochs < 1 or self.minibatches < 1:
            raise PolicyConfigError('PPOConfig.rollout_steps, epochs and minibatches must be '
                                    '>= 1')
        if not (0.0 < self.gamma <= 1.0 and 0.0 <= self.gae_lambda <= 1.0):
            raise PolicyConfigError(f'PPOConfig.gamma = {self.gamma} must lie in (0, 1] and '
                                    f'gae_lambda = {self.gae_lambda} in [0, 1]')
        if not (self.lr > 0.0 and self.lr_final >= 0.0 and self.clip > 0.0 and
                self.target_kl > 0.0):
            raise PolicyConfigError('PPOConfig.lr, clip and target_kl must be > 0, lr_final '
                                    '>= 0')
        if self.critic_lr is not None and not (math.isfinite(self.critic_lr) and
                                               self.critic_lr > 0.0):
            raise PolicyConfigError(f'PPOConfig.critic_lr = {self.critic_lr} must be > 0 '
                                    "(or null: the actor's rate)")
        for name in ('smooth_coef', 'bc_coef'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise PolicyConfigError(f'PPOConfig.{name} = {value} must be >= 0')
        if self.lr_schedule not in ('adaptive', 'linear'):
            raise PolicyConfigError(f'PPOConfig.lr_schedule = {self.lr_schedule!r}; use '
                                    "'adaptive' or 'linear'")


def learning_rate(config: PPOConfig, iteration: int, total_iterations: int) -> float:
    """Linear decay from ``lr`` at iteration 0 to ``lr_final`` at ``total_iterations``."""
    frac = min(max(iteration / max(total_iterations, 1), 0.0), 1.0)
    return config.lr + frac * (config.lr_final - config.lr)


def adapt_learning_rate(config: PPOConfig, lr: float, approx_kl: float) -> float:
    """Next rate of the adaptive schedule after an update with KL ``approx_kl``."""
    if approx_kl > 2.0 * config.target_kl:
        return max(lr / 1.5, config.lr_final)
    if approx_kl < 0.5 * config.target_kl:
        return min(lr * 1.5, 10.0 * config.lr)
    return lr


def param_groups(model: ActorCritic) -> list[dict]:
    """
    Return the actor-critic's parameters as Adam groups: 'log_std', 'actor', 'critic'.

    The groups keep the order of ``model.parameters()``, so an optimizer's state saved with
    one group (checkpoints before ``critic_lr``) loads into them unchanged.
    """
    groups = [{'name': 'log_std', 'params': [model.log_std]}]
    groups += [{'name': name, 'params': list(part.parameters())}
               for name, part in (('actor', model.actor), ('critic', model.critic))]
    flat = [q for g in groups for q in g['params']]
    if [id(q) for q in flat] != [id(q) for q in model.parameters()]:
        raise PolicyConfigError('ActorCritic parameters are not log_std, actor, critic in '
                                'order; update ppo.param_groups')
    return groups


def set_learning_rates(optimizer: torch.optim.Optimizer, lr: float,
                       critic_lr: float | None) -> None:
    """Set every group's rate to ``lr``, the critic's to ``critic_lr`` when given."""
    for group in optimizer.param_groups:
        group['lr'] = critic_lr if critic_lr is not None and \
            group.get('name') == 'critic' else lr


def explained_variance(values: torch.Tensor, returns: torch.Tensor) -> float:
    """``1 - Var(returns - values) / Var(returns)``: 1 a perfect critic, 0 a constant one."""
    var = float(returns.var())
    return float('nan') if var == 0.0 else 1.0 - float((returns - values).var()) / var


def compute_gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor,
                last_value: torch.Tensor, gamma: float,
                lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """
    Advantages and returns (T, N) by generalized advantage estimation.

    ``dones[t]`` is 1 where the episode ended after step t (the next step belongs to a new
    episode); ``last_value`` (N,) is V of the observation after the last step.
    """
    steps = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(last_value)
    for t in reversed(range(steps)):
        next_value = last_value if t == steps - 1 else values[t + 1]
        alive = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * alive - values[t]
        last = delta + gamma * lam * alive * last
        adv[t] = last
    return adv, adv + values


class RolloutBuffer:
    """Fixed-size storage of one rollout (T steps x N environments)."""

    def __init__(self, steps: int, num_envs: int, obs_size: int, act_size: int,
                 device: torch.device | str = 'cpu') -> None:
        """Allocate float32 tensors on ``device``."""
        self.steps, self.num_envs = steps, num_envs
        self.obs = torch.zeros(steps, num_envs, obs_size, device=device)
        self.actions = torch.zeros(steps, num_envs, act_size, device=device)
        self.logprobs = torch.zeros(steps, num_envs, device=device)
        self.rewards = torch.zeros(steps, num_envs, device=device)
        self.dones = torch.zeros(steps, num_envs, device=device)
        self.values = torch.zeros(steps, num_envs, device=device)

    def add(self, t: int, obs: torch.Tensor, action: torch.Tensor, logprob: torch.Tensor,
            reward: torch.Tensor, done: torch.Tensor, value: torch.Tensor) -> None:
        """Store step ``t`` (normalized observations)."""
        self.obs[t], self.actions[t], self.logprobs[t] = obs, action, logprob
        self.rewards[t], self.dones[t], self.values[t] = reward, done, value

    def flat(self, advantages: torch.Tensor, returns: torch.Tensor,
             with_next: bool = False) -> dict[str, torch.Tensor]:
        """
        Return the rollout as (T * N, ...) tensors with advantages and returns.

        ``with_next`` (the smoothness loss needs it) adds ``next_obs``, each tick's successor
        in the same episode where ``has_next`` is 1 (not after an episode's end, nor after
        the rollout's last tick); without it no copy of the observations is made.
        """
        n = self.steps * self.num_envs
        batch = {'obs': self.obs.reshape(n, -1), 'actions': self.actions.reshape(n, -1),
                 'logprobs': self.logprobs.reshape(n), 'values': self.values.reshape(n),
                 'advantages': advantages.reshape(n), 'returns': returns.reshape(n)}
        if with_next:
            next_obs = torch.cat([self.obs[1:], self.obs[-1:]])
            has_next = torch.cat([1.0 - self.dones[:-1], torch.zeros_like(self.dones[-1:])])
            batch.update(next_obs=next_obs.reshape(n, -1), has_next=has_next.reshape(n))
        return batch


def smoothness_loss(model: ActorCritic, mean: torch.Tensor, next_obs: torch.Tensor,
                    has_next: torch.Tensor) -> torch.Tensor:
    """CAPS' temporal term: mean over action dims and valid pairs of (mu(s') - mu(s))^2."""
    change = (model.actor(next_obs) - mean).pow(2).mean(-1)
    return (change * has_next).sum() / has_next.sum().clamp(min=1.0)


def cloning_loss(model: ActorCritic, demos: tuple[torch.Tensor, torch.Tensor],
                 size: int) -> torch.Tensor:
    """Mean squared error of the mean action on ``size`` random demonstration pairs."""
    observations, actions = demos
    idx = torch.randint(len(actions), (size,)).to(actions.device)
    return (model.actor(model.obs_norm(observations[idx])) - actions[idx]).pow(2).mean()


def pretrain_on_demos(model: ActorCritic, demos: tuple[torch.Tensor, torch.Tensor],
                      held_out: tuple[torch.Tensor, torch.Tensor] | None, steps: int,
                      batch_size: int, lr: float, check_every: int = 50
                      ) -> tuple[list[float], int]:
    """
    Fit the mean action to demonstrations alone (behaviour cloning, DAPG's first stage).

    PPO's adaptive rate keeps each update's KL near its target, which also throttles the
    cloning term; this moves the policy onto the demonstrations first. A tracker's actions
    carry the noise it searched with: fitted for long, a few motions' noise is learnt by
    heart (measured: the tracking reward fell from 0.66 to 0.43 a tick). So with
    ``held_out`` pairs (of other motions) the actor that scores best on them, checked every
    ``check_every`` steps, is kept. A fresh Adam; the critic and the log-std are left alone.
    Returns the held-out losses (the training losses without ``held_out``) and the step kept.
    """
    optimizer = torch.optim.Adam(model.actor.parameters(), lr=lr, eps=1e-5)
    scored = held_out or demos

    def score() -> float:
        with torch.no_grad():
            obs, act = scored
            return float((model.actor(model.obs_norm(obs)) - act).pow(2).mean())

    losses = [score()]
    best = (losses[0], 0, copy.deepcopy(model.actor.state_dict()))
    for step in range(1, steps + 1):
        loss = cloning_loss(model, demos, batch_size)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % check_every == 0 or step == steps:
            losses.append(score())
            if losses[-1] < best[0] or held_out is None:
                best = (losses[-1], step, copy.deepcopy(model.actor.state_dict()))
    model.actor.load_state_dict(best[2])
    return losses, best[1]


def ppo_update(model: ActorCritic, optimizer: torch.optim.Optimizer,
               batch: dict[str, torch.Tensor], config: PPOConfig,
               train_actor: bool = True,
               demos: tuple[torch.Tensor, torch.Tensor] | None = None) -> dict[str, float]:
    """
    Run ``epochs`` x ``minibatches`` gradient steps; return mean loss statistics.

    ``demos`` (raw observations, actions) add ``bc_coef`` times :func:`cloning_loss`.

    ``train_actor=False`` fits the critic alone (the actor gets no gradient, so Adam leaves
    it where it is): a warm-started actor waits while a fresh critic learns its returns,
    instead of following the advantages of a random value function.
    """
    n = batch['obs'].shape[0]
    size = max(n // config.minibatches, 1)
    stats = {'policy_loss': 0.0, 'value_loss': 0.0, 'entropy': 0.0, 'approx_kl': 0.0,
             'clip_frac': 0.0, 'smooth_loss': 0.0, 'bc_loss': 0.0}
    count = 0
    for _ in range(config.epochs):
        # Minibatch order from the CPU generator on every device (one RNG stream to save).
        order = torch.randperm(n).to(batch['obs'].device)
        for start in range(0, n - size + 1, size):
            idx = order[start:start + size]
            obs, act = batch['obs'][idx], batch['actions'][idx]
            dist = model.distribution(obs)
            logprob = dist.log_prob(act).sum(-1)
            ratio = (logprob - batch['logprobs'][idx]).exp()
            adv = batch['advantages'][idx]
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            policy_loss = torch.max(-adv * ratio,
                                    -adv * ratio.clamp(1 - config.clip, 1 + config.clip)).mean()
            value = model.value(obs)
            ret = batch['returns'][idx]
            if config.value_clip is None:
                value_loss = 0.5 * (value - ret).pow(2).mean()
            else:
                old = batch['values'][idx]
                clipped = old + (value - old).clamp(-config.value_clip, config.value_clip)
                value_loss = 0.5 * torch.max((value - ret).pow(2), (clipped - ret).pow(2)).mean()
            entropy = dist.entropy().sum(-1).mean()
            smooth = smoothness_loss(model, dist.mean, batch['next_obs'][idx],
                                     batch['has_next'][idx]) if config.smooth_coef else \
                torch.zeros(())
            cloning = cloning_loss(model, demos, size) if demos is not None and \
                config.bc_coef else torch.zeros(())
            loss = config.vf_coef * value_loss
            if train_actor:
                loss = loss + policy_loss - config.ent_coef * entropy + \
                    config.smooth_coef * smooth + config.bc_coef * cloning
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(model.parameters(), config.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                model.log_std.clamp_(min=config.min_log_std)
                log_ratio = logprob - batch['logprobs'][idx]
                stats['approx_kl'] += float(((ratio - 1) - log_ratio).mean())
                stats['clip_frac'] += float(((ratio - 1).abs() > config.clip).float().mean())
            stats['policy_loss'] += float(policy_loss.detach())
            stats['value_loss'] += float(value_loss.detach())
            stats['entropy'] += float(entropy.detach())
            stats['smooth_loss'] += float(smooth.detach())
            stats['bc_loss'] += float(cloning.detach())
            count += 1
    return {k: v / max(count, 1) for k, v in stats.items()}
