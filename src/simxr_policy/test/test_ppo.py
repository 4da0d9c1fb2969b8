"""PPO pieces: GAE, running normalizer, rollout buffer, LR schedule, a tiny learning task."""

import numpy as np
import pytest
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.networks import ActorCritic, NetworkConfig, RunningNorm
from simxr_policy.core.ppo import (adapt_learning_rate, compute_gae, explained_variance,
                                   learning_rate, param_groups, ppo_update, PPOConfig,
                                   RolloutBuffer, set_learning_rates, smoothness_loss)
from simxr_policy.errors import PolicyConfigError
import torch


def _gae_reference(r, v, d, last, gamma, lam):
    """Per-environment textbook GAE with explicit episode boundaries."""
    steps, n = r.shape
    adv = np.zeros_like(r)
    for e in range(n):
        for t in range(steps):
            total, discount = 0.0, 1.0
            for k in range(t, steps):
                next_v = last[e] if k == steps - 1 else v[k + 1, e]
                delta = r[k, e] + gamma * next_v * (1 - d[k, e]) - v[k, e]
                total += discount * delta
                if d[k, e]:
                    break
                discount *= gamma * lam
            adv[t, e] = total
    return adv


def test_gae_matches_reference():
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    d = (rng.random((7, 3)) < 0.25).astype(float)
    last = rng.normal(size=3)
    adv, ret = compute_gae(*(torch.tensor(x) for x in (r, v, d, last)), 0.9, 0.8)
    np.testing.assert_allclose(adv.numpy(), _gae_reference(r, v, d, last, 0.9, 0.8),
                               rtol=1e-10)
    np.testing.assert_allclose(ret.numpy(), adv.numpy() + v)


def test_running_norm_matches_numpy():
    rng = np.random.default_rng(1)
    norm = RunningNorm(4, clip=100.0)
    batches = [rng.normal(3.0, 2.0, (n, 4)) for n in (5, 17, 1, 40)]
    for b in batches:
        norm.update(torch.tensor(b))
    data = np.concatenate(batches)
    np.testing.assert_allclose(norm.mean.numpy(), data.mean(0), rtol=1e-4)
    np.testing.assert_allclose(norm.var.numpy(), data.var(0), rtol=1e-4)
    y = norm(torch.tensor(data)).numpy()
    np.testing.assert_allclose(y.mean(0), 0.0, atol=1e-3)


def test_buffer_and_schedule():
    buf = RolloutBuffer(3, 2, 5, 4)
    for t in range(3):
        buf.add(t, torch.ones(2, 5) * t, torch.zeros(2, 4), torch.zeros(2), torch.ones(2),
                torch.zeros(2), torch.zeros(2))
    flat = buf.flat(torch.zeros(3, 2), torch.zeros(3, 2))
    assert flat['obs'].shape == (6, 5) and flat['obs'][4, 0] == 2
    cfg = PPOConfig(lr=1e-3, lr_final=1e-4)
    assert learning_rate(cfg, 0, 10) == 1e-3
    assert abs(learning_rate(cfg, 10, 10) - 1e-4) < 1e-12


def test_ppo_improves_a_contextual_bandit():
    """One-step episodes: reward -|a - 0.5 * sign(o_0)|^2; PPO must raise the mean reward."""
    torch.manual_seed(0)
    model = ActorCritic(3, 2, NetworkConfig(actor_hidden=(32,), critic_hidden=(32,),
                                            init_log_std=-0.5))
    cfg = PPOConfig(rollout_steps=4, epochs=4, minibatches=2, lr=3e-3, gamma=0.9)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    n = 64
    means = []
    for _ in range(30):
        buf = RolloutBuffer(cfg.rollout_steps, n, 3, 2)
        rewards = []
        for t in range(cfg.rollout_steps):
            obs = torch.randn(n, 3)
            model.obs_norm.update(obs)
            obs_n = model.obs_norm(obs)
            with torch.no_grad():
                dist = model.distribution(obs_n)
                act = dist.sample()
                value = model.value(obs_n)
            target = 0.5 * torch.sign(obs[:, :1]).expand(n, 2)
            reward = -((act - target) ** 2).sum(-1)
            rewards.append(float(reward.mean()))
            buf.add(t, obs_n, act, dist.log_prob(act).sum(-1), reward, torch.ones(n), value)
        adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, torch.zeros(n), 0.9, 0.95)
        ppo_update(model, opt, buf.flat(adv, ret), cfg)
        means.append(np.mean(rewards))
    assert np.mean(means[-5:]) > np.mean(means[:5]) + 0.3


def test_next_obs_pairs_stay_inside_episodes():
    buf = RolloutBuffer(3, 2, 1, 1)
    for t in range(3):
        done = torch.tensor([float(t == 0), 0.0])   # env 0's episode ends at tick 0
        buf.add(t, torch.tensor([[t], [10.0 + t]]), torch.zeros(2, 1), torch.zeros(2),
                torch.zeros(2), done, torch.zeros(2))
    assert 'next_obs' not in buf.flat(torch.zeros(3, 2), torch.zeros(3, 2))
    flat = buf.flat(torch.zeros(3, 2), torch.zeros(3, 2), with_next=True)
    # rows t * N + env: (0, 0) ends its episode, (2, *) is the rollout's last tick
    assert flat['has_next'].tolist() == [0.0, 1.0, 1.0, 1.0, 0.0, 0.0]
    assert flat['next_obs'][1, 0] == 11.0 and flat['next_obs'][2, 0] == 2.0


def test_smoothness_loss_makes_the_mean_action_smoother():
    """CAPS' term alone: the mean action's change between paired observations shrinks."""
    torch.manual_seed(0)
    model = ActorCritic(3, 2, NetworkConfig(actor_hidden=(32,), critic_hidden=(8,)))
    with torch.no_grad():
        model.actor[-1].weight.mul_(100.0)   # a policy that jumps between nearby states
    obs = torch.randn(256, 3)
    nxt = obs + 0.3 * torch.randn(256, 3)
    has = torch.ones(256)
    with torch.no_grad():
        before = float(smoothness_loss(model, model.actor(obs), nxt, has))
    opt = torch.optim.Adam(model.actor.parameters(), lr=1e-2)
    for _ in range(50):
        loss = smoothness_loss(model, model.actor(obs), nxt, has)
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        assert float(smoothness_loss(model, model.actor(obs), nxt, has)) < 0.2 * before
        assert float(smoothness_loss(model, model.actor(obs), nxt, torch.zeros(256))) == 0.0
    with pytest.raises(PolicyConfigError, match='smooth_coef'):
        PPOConfig(smooth_coef=-1.0)


def test_adaptive_learning_rate_follows_the_kl():
    cfg = PPOConfig(lr=1e-4, lr_final=1e-6, target_kl=0.01)
    assert adapt_learning_rate(cfg, 1e-4, 0.05) == pytest.approx(1e-4 / 1.5)
    assert adapt_learning_rate(cfg, 1e-4, 0.001) == pytest.approx(1.5e-4)
    assert adapt_learning_rate(cfg, 1e-4, 0.01) == 1e-4
    assert adapt_learning_rate(cfg, 1e-6, 1.0) == 1e-6
    assert adapt_learning_rate(cfg, 1e-3, 0.0) == 1e-3
    with pytest.raises(PolicyConfigError, match='lr_schedule'):
        PPOConfig(lr_schedule='cosine')


def _filled_rollout(model, steps, n, done):
    """Return a rollout of ``model`` on random 3-D observations, every done flag ``done``."""
    buf = RolloutBuffer(steps, n, 3, 2)
    for t in range(steps):
        obs = torch.randn(n, 3)
        with torch.no_grad():
            dist = model.distribution(obs)
            act = dist.sample()
        buf.add(t, obs, act, dist.log_prob(act).sum(-1), torch.randn(n),
                torch.full((n,), done), model.value(obs).detach())
    adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, torch.zeros(n), 0.9, 0.95)
    return buf, adv, ret


def test_critic_only_update_leaves_the_actor_as_it_was():
    torch.manual_seed(0)
    model = ActorCritic(3, 2, NetworkConfig(actor_hidden=(16,), critic_hidden=(16,)))
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    n, cfg = 32, PPOConfig(rollout_steps=2, epochs=2, minibatches=2)
    buf, adv, ret = _filled_rollout(model, 2, n, done=1.0)
    before = {k: v.clone() for k, v in model.state_dict().items()}
    stats = ppo_update(model, opt, buf.flat(adv, ret), cfg, train_actor=False)
    after = model.state_dict()
    actor = [k for k in before if k.startswith(('actor.', 'log_std'))]
    critic = [k for k in before if k.startswith('critic.')]
    assert actor and all(torch.equal(before[k], after[k]) for k in actor)
    assert any(not torch.equal(before[k], after[k]) for k in critic)
    assert stats['approx_kl'] == pytest.approx(0.0, abs=1e-7)


def test_update_with_the_smoothness_loss_reports_it():
    torch.manual_seed(0)
    model = ActorCritic(3, 2, NetworkConfig(actor_hidden=(16,), critic_hidden=(16,)))
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    n, cfg = 16, PPOConfig(rollout_steps=3, epochs=1, minibatches=1, smooth_coef=10.0)
    buf, adv, ret = _filled_rollout(model, 3, n, done=0.0)
    stats = ppo_update(model, opt, buf.flat(adv, ret, with_next=True), cfg)
    assert stats['smooth_loss'] > 0.0
    off = ppo_update(model, opt, buf.flat(adv, ret), PPOConfig(rollout_steps=3, epochs=1,
                                                               minibatches=1))
    assert off['smooth_loss'] == 0.0


def test_critic_rate_is_its_own_and_old_optimizer_states_still_load():
    torch.manual_seed(0)
    model = ActorCritic(3, 2, NetworkConfig(actor_hidden=(16,), critic_hidden=(16,)))
    n, cfg = 32, PPOConfig(rollout_steps=2, epochs=1, minibatches=1)
    buf, adv, ret = _filled_rollout(model, 2, n, done=1.0)
    # a state saved from one group (checkpoints before critic_lr) loads into the groups
    single = torch.optim.Adam(model.parameters(), lr=1e-3)
    ppo_update(model, single, buf.flat(adv, ret), cfg)
    grouped = torch.optim.Adam(param_groups(model), lr=1e-3)
    ckpt.load_optimizer_tensors(grouped, ckpt.optimizer_tensors(single))
    for q in model.parameters():
        assert torch.equal(grouped.state[q]['exp_avg'], single.state[q]['exp_avg'])
    set_learning_rates(grouped, 1e-5, None)
    assert [g['lr'] for g in grouped.param_groups] == [1e-5, 1e-5, 1e-5]
    set_learning_rates(grouped, 1e-5, 3e-4)
    assert {g['name']: g['lr'] for g in grouped.param_groups} == {
        'actor': 1e-5, 'critic': 3e-4, 'log_std': 1e-5}
    # the critic learns returns it can fit (3 x the observation's sum) faster at its own rate
    ret = 3.0 * buf.obs.sum(-1)
    value_loss = {}
    for critic_lr in (None, 3e-2):
        torch.manual_seed(1)
        m = ActorCritic(3, 2, NetworkConfig(actor_hidden=(16,), critic_hidden=(16,)))
        opt = torch.optim.Adam(param_groups(m), lr=1e-3)
        set_learning_rates(opt, 1e-3, critic_lr)
        for _ in range(20):
            value_loss[critic_lr] = ppo_update(m, opt, buf.flat(adv, ret), cfg)['value_loss']
    assert value_loss[3e-2] < 0.5 * value_loss[None]
    with pytest.raises(PolicyConfigError, match='critic_lr'):
        PPOConfig(critic_lr=0.0)


def test_explained_variance():
    ret = torch.tensor([1.0, 2.0, 3.0, 4.0])
    assert explained_variance(ret, ret) == 1.0
    assert explained_variance(torch.full((4,), 2.5), ret) == pytest.approx(0.0)
    assert np.isnan(explained_variance(ret, torch.ones(4)))
