"""``simxr train imitator``: parser, config file + overrides, bad keys, a tiny run."""

import argparse
import json
from pathlib import Path
import signal
import subprocess
import sys

import pytest
from simxr_policy.cli_train import build_config, register
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.train import train
from simxr_policy.errors import PolicyConfigError

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'imitator.yaml'


def _parser():
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest='command', required=True))
    return parser


def test_config_file_and_overrides():
    config = build_config(str(CONFIG), ['env.num_envs=8', 'ppo.lr=1e-4',
                                        'network.actor_hidden=[64, 64]',
                                        'motions=[procedural:stand:2]'])
    assert config.env.num_envs == 8 and config.ppo.lr == 1e-4
    assert config.network.actor_hidden == (64, 64)
    assert config.motions == ('procedural:stand:2',)
    assert config.env.reward.w_pos == 0.5


def test_bad_keys_and_values_are_named():
    with pytest.raises(PolicyConfigError, match='env.bogus'):
        build_config(None, ['env.bogus=1'])
    with pytest.raises(PolicyConfigError, match='ppo.epochs'):
        build_config(None, ['ppo.epochs=many'])


def test_tiny_run_through_the_command(tmp_path, capsys):
    args = _parser().parse_args([
        'train', 'imitator', '--out', str(tmp_path / 'run'),
        '--set', 'motions=[procedural:stand:1]', '--set', 'total_iterations=2',
        '--set', 'env.num_envs=2', '--set', 'env.num_workers=1',
        '--set', 'ppo.rollout_steps=4', '--set', 'sampler.eval_every=1',
        '--set', 'network.actor_hidden=[16]', '--set', 'network.critic_hidden=[16]'])
    assert args.run(args) == 0
    out = capsys.readouterr().out
    assert 'pos=' in out and 'succ' in out and 'done: 2 iterations' in out
    assert (tmp_path / 'run' / 'learning_curve.png').is_file()
    assert (tmp_path / 'run' / 'final.safetensors').is_file()
    bad = _parser().parse_args(['train', 'imitator', '--set', 'env.num_envs=0',
                                '--out', str(tmp_path / 'bad')])
    assert bad.run(bad) == 2


def test_export_writes_an_inference_checkpoint(tmp_path, tiny_config, capsys):
    run = train(tiny_config, tmp_path / 'run', progress=lambda s: None)
    meta = tmp_path / 'meta.json'
    meta.write_text(json.dumps({'license': 'CC BY-NC 4.0'}))
    args = _parser().parse_args(['train', 'export', str(run.checkpoint), '-o',
                                 str(tmp_path / 'ship.safetensors'), '--meta', str(meta)])
    assert args.run(args) == 0
    shipped = Imitator.load(tmp_path / 'ship.safetensors')
    assert shipped.meta['license'] == 'CC BY-NC 4.0' and shipped.meta['inference_only']
    assert (tmp_path / 'ship.safetensors').stat().st_size < run.checkpoint.stat().st_size
    bad = _parser().parse_args(['train', 'export', str(tmp_path / 'none.safetensors'), '-o',
                                str(tmp_path / 'x.safetensors')])
    assert bad.run(bad) == 2 and 'simxr train export' in capsys.readouterr().err


TINY_SETS = ['--set', 'motions=[procedural:stand:1]', '--set', 'env.num_envs=2',
             '--set', 'env.num_workers=1', '--set', 'ppo.rollout_steps=4',
             '--set', 'sampler.eval_every=1000', '--set', 'checkpoint_every=1',
             '--set', 'network.actor_hidden=[16]', '--set', 'network.critic_hidden=[16]']


def test_sigterm_keeps_the_last_checkpoint_and_the_run_resumes(tmp_path, wait_for, capsys):
    out = tmp_path / 'run'
    command = ['train', 'imitator', '--out', str(out), '--set', 'total_iterations=100000',
               *TINY_SETS]
    child = subprocess.Popen([sys.executable, '-m', 'simxr_bringup.cli', *command],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: (out / 'last.json').is_file() or child.poll() is not None,
                 timeout=120.0, message='the first checkpoint')
        child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=60)
    finally:
        child.kill()
    assert child.returncode == 130, err[-2000:]
    assert 'interrupted' in err and '--resume' in err
    done = json.loads((out / 'last.json').read_text())['iteration']
    args = _parser().parse_args(['train', 'imitator', '--out', str(out), '--resume', '--set',
                                 f'total_iterations={done + 2}', *TINY_SETS])
    assert args.run(args) == 0
    printed = capsys.readouterr().out
    assert f'resumed {out / "last.safetensors"} at iteration {done}' in printed
    assert f'done: {done + 2} iterations' in printed


def test_export_of_a_student_checkpoint_writes_a_float16_student(tmp_path, capsys):
    import torch
    from simxr_policy.core.student.checkpoint import save_student
    from simxr_policy.core.student.networks import StudentNet, StudentNetConfig
    from simxr_policy.core.student.policy import load_student
    from simxr_sensors.core.rig_file import find_rig
    from simxr_sim.core.humanoid.model import HumanoidConfig
    torch.manual_seed(0)
    net = StudentNet(StudentNetConfig(name='headset_only', num_views=0, hidden=(16,)))
    src = save_student(tmp_path / 'run.safetensors', net, find_rig('quest2').to_dict(),
                       HumanoidConfig(), 'test', {'iteration': 3})
    (tmp_path / 'meta.json').write_text(json.dumps({'license': 'test-license'}))
    args = _parser().parse_args(['train', 'export', str(src), '-o',
                                 str(tmp_path / 'shipped.safetensors'), '--meta',
                                 str(tmp_path / 'meta.json')])
    assert args.run(args) == 0, capsys.readouterr().err
    shipped = load_student(tmp_path / 'shipped.safetensors')
    assert shipped.meta['license'] == 'test-license' and shipped.meta['iteration'] == 3
    from simxr_policy.core import checkpoint as ckpt
    weights = [v for k, v in ckpt.load(tmp_path / 'shipped.safetensors').tensors.items()
               if k.startswith('model/') and v.is_floating_point()]
    assert weights and any(v.dtype == torch.float16 for v in weights)


def test_track_writes_one_demo_a_motion_skips_them_again_and_refuses_bad_shards(
        tmp_path, capsys):
    out = tmp_path / 'demos'
    argv = ['train', 'track', '--motions', 'procedural:stand:0.4:0', 'procedural:wave:0.4:1',
            '--out', str(out), '--set', 'num_samples=3', '--set', 'lookahead_ticks=1']
    args = _parser().parse_args(argv)
    assert args.run(args) == 0
    assert sorted(p.name for p in out.glob('*.npz')) == [
        'procedural:stand:0.4:0.npz', 'procedural:wave:0.4:1.npz']
    assert '2 motions tracked' in capsys.readouterr().out
    args = _parser().parse_args(argv + ['--shard', '1/2'])
    assert args.run(args) == 0
    printed = capsys.readouterr().out
    assert '0 motions tracked (0 without a failure), 1 already' in printed
    assert 'procedural:wave:0.4:1: already there' in printed
    args = _parser().parse_args(argv + ['--shard', '2/2'])
    assert args.run(args) == 2
    assert 'shard 2/2' in capsys.readouterr().err
