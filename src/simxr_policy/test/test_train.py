"""The training loop: it runs, logs, plots, and a resumed run equals an uninterrupted one."""

import json
import os
import signal

import numpy as np
import pytest
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.train import train
from simxr_policy.core.train_config import FINAL, LAST
from simxr_policy.core.train_log import plot_learning_curve
from simxr_policy.errors import CheckpointError, PolicyConfigError
from simxr_policy.graceful_stop import GracefulStop
import torch


def _weights(path):
    return ckpt.load(path).model_state()


def test_resume_is_exact(tmp_path, tiny_config):
    quiet = {'progress': lambda s: None}
    full = train(tiny_config, tmp_path / 'full', **quiet)
    assert full.iteration == 4 and full.checkpoint.name == FINAL
    part = train(tiny_config, tmp_path / 'part', stop_at=2, **quiet)
    assert part.iteration == 2 and part.checkpoint.name == LAST
    resumed = train(tiny_config, tmp_path / 'part', resume=True, **quiet)
    assert resumed.iteration == 4 and resumed.global_ticks == full.global_ticks
    a, b = _weights(full.checkpoint), _weights(resumed.checkpoint)
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
    rows = [json.loads(x) for x in (tmp_path / 'part' / 'scalars.jsonl').read_text().splitlines()]
    assert [r['iteration'] for r in rows] == [0, 1, 2, 3]
    assert {'reward/pos', 'reward/power', 'episode/length', 'eval/success_rate'} <= \
        set(rows[1])
    assert plot_learning_curve(tmp_path / 'part').stat().st_size > 1000


def test_a_requested_stop_checkpoints_the_iteration_it_ends(tmp_path, tiny_config):
    asked = iter([False, False, True])   # a Ctrl-C during iteration 3 (checkpoint_every 2)
    run = train(tiny_config, tmp_path / 'run', progress=lambda s: None,
                stop_requested=lambda: next(asked))
    assert run.iteration == 3 and run.checkpoint.name == LAST
    assert json.loads((tmp_path / 'run' / 'last.json').read_text())['iteration'] == 3
    resumed = train(tiny_config, tmp_path / 'run', resume=True, progress=lambda s: None)
    assert resumed.iteration == 4 and resumed.checkpoint.name == FINAL


def test_graceful_stop_asks_on_the_first_signal_and_aborts_on_the_second():
    with GracefulStop('test') as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGTERM) != stop._handle   # the previous handler is back


def test_resume_refuses_other_motions_or_config(tmp_path, tiny_config):
    from dataclasses import replace
    train(tiny_config, tmp_path / 'run', stop_at=2, progress=lambda s: None)
    with pytest.raises(CheckpointError, match='motion set'):
        train(replace(tiny_config, motions=('procedural:stand:1',)), tmp_path / 'run',
              resume=True, progress=lambda s: None)
    with pytest.raises(PolicyConfigError, match='another config'):
        train(replace(tiny_config, seed=5), tmp_path / 'run', resume=True,
              progress=lambda s: None)
    with pytest.raises(PolicyConfigError, match='another config'):
        train(replace(tiny_config, sampler=replace(tiny_config.sampler, boost=9.0)),
              tmp_path / 'run', resume=True, progress=lambda s: None)


def test_resume_takes_a_new_evaluation_and_checkpoint_cadence(tmp_path, tiny_config):
    from dataclasses import replace
    train(tiny_config, tmp_path / 'run', stop_at=2, progress=lambda s: None)
    slower = replace(tiny_config, checkpoint_every=tiny_config.checkpoint_every + 1,
                     sampler=replace(tiny_config.sampler,
                                     eval_every=tiny_config.sampler.eval_every + 5))
    resumed = train(slower, tmp_path / 'run', resume=True, progress=lambda s: None)
    assert resumed.iteration == tiny_config.total_iterations


def _levitation(path):
    """Write a motion no humanoid can follow without an external force: rising 1 m in 1 s."""
    from dataclasses import replace
    from simxr_sim.core.motion import rest_motion, save
    m = rest_motion(30)
    trans = m.root_trans.copy()
    trans[:, 2] += np.linspace(0.0, 1.0, 30)
    return save(replace(m, root_trans=trans, name='levitate'), path)


def test_an_unfollowable_motion_fails_cleanly_and_is_reported(tmp_path, tiny_config):
    from dataclasses import replace
    lines = []
    config = replace(tiny_config, motions=('procedural:stand:1', str(_levitation(
        tmp_path / 'levitate.npz'))))
    result = train(config, tmp_path / 'run', progress=lines.append)
    assert result.iteration == config.total_iterations
    assert result.last_eval['failed'] == ['levitate']
    evals = [json.loads(x) for x in (tmp_path / 'run' / 'evals.jsonl').read_text().splitlines()]
    assert all('levitate' in e['failed'] for e in evals)
    assert any('succ 0.50' in line for line in lines)


def test_validation_motions_are_evaluated_and_must_be_held_out(tmp_path, tiny_config):
    from dataclasses import replace
    config = replace(tiny_config, val_motions=('procedural:wave:1',))
    train(config, tmp_path / 'run', progress=lambda s: None)
    evals = [json.loads(x) for x in (tmp_path / 'run' / 'evals.jsonl').read_text().splitlines()]
    assert [e['val']['num_motions'] for e in evals] == [1, 1]
    rows = [json.loads(x) for x in (tmp_path / 'run' / 'scalars.jsonl').read_text().splitlines()]
    assert 'val/g_mpjpe_mm' in rows[1] and 'val/g_mpjpe_mm' not in rows[0]
    with pytest.raises(PolicyConfigError, match='held out'):
        train(replace(tiny_config, val_motions=tiny_config.motions[:1]), tmp_path / 'bad',
              progress=lambda s: None)


@pytest.mark.slow
def test_same_seed_and_config_give_the_same_first_1000_updates(tmp_path, tiny_config):
    """50 iterations x 4 epochs x 5 minibatches = 1,000 gradient updates, twice, bit for bit."""
    from dataclasses import replace
    config = replace(tiny_config, total_iterations=50, checkpoint_every=50,
                     ppo=replace(tiny_config.ppo, epochs=4, minibatches=5),
                     sampler=replace(tiny_config.sampler, eval_every=25))
    a = train(config, tmp_path / 'a', progress=lambda s: None)
    b = train(config, tmp_path / 'b', progress=lambda s: None)
    wa, wb = _weights(a.checkpoint), _weights(b.checkpoint)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    rows = [(tmp_path / r / 'scalars.jsonl').read_text().splitlines() for r in 'ab']
    strip = [[{k: v for k, v in json.loads(x).items() if not k.startswith(('wall', 'perf'))}
              for x in r] for r in rows]
    assert strip[0] == strip[1] and len(strip[0]) == 50
    assert len({r['reward/total'] for r in strip[0]}) > 1  # it did learn something


def test_device_setting(monkeypatch):
    from dataclasses import replace
    from simxr_policy.core.train_config import resolve_device, TrainConfig
    with pytest.raises(PolicyConfigError, match='device'):
        TrainConfig(device='tpu')
    monkeypatch.setattr(torch.cuda, 'is_available', lambda: False)
    assert resolve_device('auto') == torch.device('cpu')
    with pytest.raises(PolicyConfigError, match='no CUDA device'):
        resolve_device('cuda')
    assert replace(TrainConfig(), device='auto').device == 'auto'
