"""The training loop: it runs, logs, plots, and a resumed run equals an uninterrupted one."""

import json

import pytest
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.train import FINAL, LAST, plot_learning_curve, train
from simxr_policy.errors import CheckpointError, PolicyConfigError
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


def test_resume_refuses_other_motions_or_config(tmp_path, tiny_config):
    from dataclasses import replace
    train(tiny_config, tmp_path / 'run', stop_at=2, progress=lambda s: None)
    with pytest.raises(CheckpointError, match='motion set'):
        train(replace(tiny_config, motions=('procedural:stand:1',)), tmp_path / 'run',
              resume=True, progress=lambda s: None)
    with pytest.raises(PolicyConfigError, match='another config'):
        train(replace(tiny_config, seed=5), tmp_path / 'run', resume=True,
              progress=lambda s: None)
