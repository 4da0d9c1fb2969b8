"""Tracker demonstrations: files, cutting at the first failure, and PPO's cloning term."""

from dataclasses import replace
import json

import numpy as np
import pytest
from simxr_policy.core.demos import read_demo, read_demos, write_demo
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.core.ppo import cloning_loss, ppo_update, PPOConfig, pretrain_on_demos
from simxr_policy.core.sampling_tracker import TrackedMotion
from simxr_policy.core.train import train
from simxr_policy.errors import PolicyConfigError
import torch

OBS = 7


def _tracked(name, distances, obs_size=OBS, seed=0):
    rng = np.random.default_rng(seed)
    n = len(distances)
    return TrackedMotion(name, rng.standard_normal((n, obs_size)).astype(np.float32),
                         rng.standard_normal((n, 69)).astype(np.float32),
                         np.asarray(distances, float), sim_ticks=10 * n, retries=1)


def test_a_written_demo_reads_back_and_paths_are_cut_at_their_first_failure(tmp_path):
    a = _tracked('a', [0.1, 0.2, 0.6, 0.1])        # fails at tick 2: ticks 0-1 kept
    b = _tracked('b', [0.1, 0.1, 0.1], seed=1)     # never fails: all kept
    c = _tracked('c', [0.7, 0.1], seed=2)          # fails at once: nothing kept
    for t in (a, b, c):
        write_demo(tmp_path, t, 'ckpt.safetensors')
    back = read_demo(tmp_path / 'a.npz')
    np.testing.assert_array_equal(back.actions, a.actions)
    assert back.sim_ticks == a.sim_ticks and back.retries == 1 and back.first_failure() == 2
    assert not back.success() and read_demo(tmp_path / 'b.npz').success()
    demos = read_demos((str(tmp_path),), OBS)
    assert demos.motions == ('a', 'b') and len(demos) == 5
    assert demos.kept_fraction == pytest.approx(5 / 9)
    np.testing.assert_array_equal(demos.actions[:2], a.actions[:2])
    assert not list(tmp_path.glob('.*partial'))
    assert demos.lengths == (2, 3) and demos.split(0.15) == (slice(0, 2), slice(2, 5))


def test_pretraining_keeps_the_actor_that_does_best_on_held_out_motions():
    torch.manual_seed(0)
    model = ActorCritic(OBS, 69, NetworkConfig(actor_hidden=(64,), critic_hidden=(8,)))
    # Pure noise to clone: any fit of the training pairs is learnt by heart and only makes
    # the held-out loss worse, so the kept actor is an early one.
    demos = (torch.randn(32, OBS), 0.3 * torch.randn(32, 69))
    held_out = (torch.randn(32, OBS), 0.3 * torch.randn(32, 69))
    losses, step = pretrain_on_demos(model, demos, held_out, steps=400, batch_size=32,
                                     lr=3e-3, check_every=20)
    assert len(losses) == 21 and step < 400
    with torch.no_grad():
        final = float((model.actor(model.obs_norm(held_out[0])) - held_out[1]).pow(2).mean())
    assert final == pytest.approx(min(losses)) and min(losses) < losses[-1]


def test_bad_demo_folders_are_refused_with_what_to_do(tmp_path):
    with pytest.raises(PolicyConfigError, match='no .npz files'):
        read_demos((str(tmp_path),), OBS)
    write_demo(tmp_path, _tracked('a', [0.1, 0.1]), 'x')
    with pytest.raises(PolicyConfigError, match='size'):
        read_demos((str(tmp_path),), OBS + 1)
    np.savez(tmp_path / 'foreign.npz', format=np.array('something_else'))
    with pytest.raises(PolicyConfigError, match='foreign.npz cannot be read'):
        read_demos((str(tmp_path),), OBS)
    (tmp_path / 'foreign.npz').unlink()
    (tmp_path / 'broken.npz').write_bytes(b'not a zip')
    with pytest.raises(PolicyConfigError, match='broken.npz cannot be read'):
        read_demos((str(tmp_path),), OBS)


def test_the_cloning_term_pulls_the_mean_action_onto_the_demonstrations():
    torch.manual_seed(0)
    model = ActorCritic(OBS, 69, NetworkConfig(actor_hidden=(32,), critic_hidden=(32,)))
    obs = torch.randn(64, OBS)
    demos = (obs, torch.full((64, 69), 0.3))
    n = 32
    batch = {'obs': torch.randn(n, OBS), 'actions': torch.randn(n, 69),
             'logprobs': torch.zeros(n), 'values': torch.zeros(n),
             'advantages': torch.zeros(n), 'returns': torch.zeros(n)}
    with torch.no_grad():
        before = float(cloning_loss(model, demos, 64))
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-2)
    config = PPOConfig(epochs=4, minibatches=2, bc_coef=10.0)
    for _ in range(10):
        stats = ppo_update(model, optimizer, dict(batch), config, demos=demos)
    assert stats['bc_loss'] > 0.0
    with torch.no_grad():
        assert float(cloning_loss(model, demos, 64)) < 0.1 * before


def test_a_run_with_demos_trains_on_them_and_both_settings_go_together(tmp_path, tiny_config):
    with pytest.raises(PolicyConfigError, match='go together'):
        replace(tiny_config, demos=(str(tmp_path),))
    obs_size = tiny_config.env.obs_size
    write_demo(tmp_path / 'demos', _tracked('walk', [0.1] * 20, obs_size), 'x')
    config = replace(tiny_config, demos=(str(tmp_path / 'demos'),), bc_pretrain_steps=30,
                     bc_pretrain_batch=20, bc_pretrain_lr=1e-3,
                     ppo=replace(tiny_config.ppo, bc_coef=1.0))
    lines = []
    train(config, tmp_path / 'run', progress=lines.append)
    assert any(line.startswith('demos: 20 pairs of 1 motions') for line in lines)
    fitted = [line for line in lines if line.startswith('fitted to the demos: training')]
    first, last = (float(x) for x in fitted[0].split('loss ')[1].split(';')[0].split(' -> '))
    assert last < first and fitted[0].endswith('kept step 30 of 30')
    rows = [json.loads(x) for x in (tmp_path / 'run' / 'scalars.jsonl').read_text().split('\n')
            if x]
    assert all(r['loss/bc_loss'] > 0.0 for r in rows)
