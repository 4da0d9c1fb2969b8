"""``simxr eval imitator``: the table, results.json, the per-motion plot and a video."""

import argparse
import json
from pathlib import Path

from simxr_policy.cli_eval import register
from simxr_policy.cli_train import build_config
from simxr_policy.core.train import train

BANDAI_CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'imitator_bandai.yaml'


def _parser():
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest='command', required=True))
    return parser


def test_eval_a_checkpoint_with_baseline_and_video(tmp_path, tiny_config, capsys):
    run = train(tiny_config, tmp_path / 'run', progress=lambda s: None)
    args = _parser().parse_args([
        'eval', 'imitator', '--checkpoint', str(run.checkpoint), '--motions',
        'procedural:stand:1', 'procedural:walk:1', '--baseline', '--video', '1',
        '--out', str(tmp_path / 'eval')])
    assert args.run(args) == 0
    captured = capsys.readouterr()
    out = captured.out
    assert 'imitator' in out and 'PD-only baseline' in out and 'PHC' in out
    # Progress on stderr, per policy: clips done, rate, ETA.
    assert 'imitator [' in captured.err and 'PD-only baseline [' in captured.err
    assert '2/2 clips' in captured.err and 'clips/s' in captured.err and 'ETA' in captured.err
    report = json.loads((tmp_path / 'eval' / 'results.json').read_text())
    assert report['imitator']['summary']['num_motions'] == 2
    assert [m['name'] for m in report['PD-only baseline']['motions']] == [
        'procedural:stand:1', 'procedural:walk:1']
    assert (tmp_path / 'eval' / 'per_motion.png').stat().st_size > 1000
    videos = list((tmp_path / 'eval').glob('*.mp4'))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_bad_checkpoint_and_motions_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / 'bad.safetensors'
    bad.write_bytes(b'not a checkpoint')
    args = _parser().parse_args(['eval', 'imitator', '--checkpoint', str(bad)])
    assert args.run(args) == 2
    assert 'simxr eval imitator:' in capsys.readouterr().err


def test_the_shipped_config_parses():
    config = build_config(str(BANDAI_CONFIG), [])
    assert config.motions == ('@out/motions/bandai/train.txt',)
    assert config.val_motions == ('@out/motions/bandai/val.txt',)


def test_results_split_by_collection_and_kind():
    from simxr_eval.core.episode import evaluate_episode
    from simxr_policy.core.evaluate import by_collection, by_kind, EvalResult, MotionResult
    import numpy as np
    pos = np.zeros((5, 24, 3))
    far = pos + np.array([0.0, 0.0, 1.0])  # the reference a metre away: every rule fails
    motions = tuple(MotionResult(name, 5 / 30, evaluate_episode(pos, ref, name=name), speed)
                    for name, ref, speed in (('dataset-1_bow', pos, 0.05),
                                             ('dataset-2_walk', pos, 0.3),
                                             ('dataset-2_run', far, 2.5)))
    parts = by_collection(EvalResult(motions))
    assert list(parts) == ['dataset-1', 'dataset-2']
    assert parts['dataset-1'].summary()['success_rate'] == 1.0
    assert parts['dataset-2'].summary()['success_rate'] == 0.5
    assert parts['dataset-2'].summary()['num_motions'] == 2
    kinds = by_kind(EvalResult(motions))
    assert {k: v.summary()['num_motions'] for k, v in kinds.items()} == {
        'in place': 1, 'locomotion': 2}
    assert kinds['locomotion'].summary()['success_rate'] == 0.5
