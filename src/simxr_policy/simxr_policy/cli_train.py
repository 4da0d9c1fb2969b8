"""
``simxr train imitator``: training of the motion imitator (teacher), PPO or SuperTrack.

    simxr train imitator --config src/simxr_policy/config/imitator.yaml
        --out out/train/imitator --set env.num_envs=64 --set ppo.lr=2e-4 [--resume]
        [--algo ppo|supertrack]
    simxr train export out/train/imitator/last.safetensors -o shipped.safetensors --meta m.json

The config file holds the fields of ``TrainConfig`` (``core/train.py``); ``--set key=value``
overrides any of them (values parsed as YAML). Progress lines show the per-term reward and,
after each hard-negative evaluation, the success rate on the training motions. The run
writes checkpoints, a JSONL scalar log and ``learning_curve.png`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from simxr_policy.cli_kinpoly import add_train_kinpoly
from simxr_policy.cli_student import add_train_student
from simxr_policy.cli_track import add_train_track
from simxr_policy.core.config_io import apply_overrides, from_dict, load_yaml
from simxr_policy.core.imitator import export_inference
from simxr_policy.core.student.checkpoint import export_student, is_student_checkpoint
from simxr_policy.core.train import train
from simxr_policy.core.train_config import ALGOS, LAST, TrainConfig
from simxr_policy.core.train_log import plot_learning_curve
from simxr_policy.errors import PolicyError
from simxr_policy.graceful_stop import GracefulStop
from simxr_sim.errors import SimError


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``train`` command (sub-command ``imitator``) to ``subparsers``."""
    parser = subparsers.add_parser('train', help='train policies (the motion imitator)')
    sub = parser.add_subparsers(dest='train_command', required=True)
    imitator = sub.add_parser('imitator', help='train the motion imitator (PPO or SuperTrack)')
    imitator.add_argument('--config', default=None,
                          help='YAML file of TrainConfig fields (default: built-in defaults)')
    imitator.add_argument('--set', dest='overrides', action='append', default=[],
                          metavar='KEY=VALUE', help='override a config field, e.g. '
                          'env.num_envs=32 (repeatable)')
    imitator.add_argument('--algo', choices=ALGOS, default=None,
                          help="the method (TrainConfig.algo; default: the config's, ppo): "
                          'ppo, or supertrack (a learned world model, the policy optimized '
                          'through it)')
    imitator.add_argument('--out', default='out/train/imitator',
                          help='run folder: checkpoints, logs, learning curve')
    imitator.add_argument('--resume', action='store_true',
                          help='continue from OUT/last.safetensors if it exists')
    imitator.add_argument('--print-config', action='store_true',
                          help='print the resolved config and exit')
    imitator.set_defaults(run=run_imitator)
    export = sub.add_parser('export', help='write an inference-only copy of a checkpoint '
                            '(no optimizer, RNG or critic) for shipping')
    export.add_argument('checkpoint', help='a checkpoint of "simxr train imitator" or '
                        '"simxr train student" (float16 weights for a student)')
    export.add_argument('-o', '--output', required=True, help='the .safetensors to write')
    export.add_argument('--meta', default=None,
                        help='a JSON file of extra metadata (data attribution, license, '
                        'training command, evaluation figures) to store with it')
    export.set_defaults(run=run_export)
    add_train_student(sub)
    add_train_kinpoly(sub)
    add_train_track(sub)
    return parser


def build_config(path: str | None, overrides: list[str]) -> TrainConfig:
    """Resolve the config file and the overrides into a TrainConfig."""
    data = load_yaml(path) if path else {}
    return from_dict(TrainConfig, apply_overrides(data, overrides))


def _interrupted(out: Path) -> int:
    """Say where an interrupted run's last checkpoint is; return 130."""
    last = out / LAST
    where = 'no checkpoint was written yet'
    if last.is_file():
        meta = json.loads(last.with_suffix('.json').read_text())
        where = f'{last} holds iteration {meta["iteration"]}'
    print(f'simxr train imitator: interrupted; {where}; continue with --resume',
          file=sys.stderr)
    return 130


def run_export(args: argparse.Namespace) -> int:
    """Export; return 0, or 2 on a bad checkpoint or metadata file."""
    try:
        extra = json.loads(Path(args.meta).read_text()) if args.meta else {}
        if is_student_checkpoint(args.checkpoint):
            path = export_student(args.checkpoint, args.output, extra)
        else:
            path = export_inference(args.checkpoint, args.output, extra)
    except (PolicyError, OSError, ValueError) as exc:
        print(f'simxr train export: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {path} and {path.with_suffix(".json")} ({path.stat().st_size / 1e6:.1f} MB)')
    return 0


def run_imitator(args: argparse.Namespace) -> int:
    """Train; return 0 on success, 2 on bad settings or data."""
    try:
        algo = [f'algo={args.algo}'] if args.algo else []
        config = build_config(args.config, args.overrides + algo)
        if args.print_config:
            from simxr_policy.core.config_io import to_dict
            print(json.dumps(to_dict(config), indent=2))
            return 0
        with GracefulStop('simxr train imitator') as stop:
            result = train(config, args.out, resume=args.resume,
                           progress=lambda line: print(line, flush=True),
                           stop_requested=lambda: stop.requested)
    except (PolicyError, SimError) as exc:
        print(f'simxr train imitator: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted(Path(args.out))
    if stop.requested:
        return _interrupted(Path(args.out))
    curve = plot_learning_curve(args.out)
    print(f'done: {result.iteration} iterations, {result.global_ticks:,} ticks, '
          f'{result.wall_s / 60:.1f} min; checkpoint {result.checkpoint}; curve {curve}')
    if result.last_eval:
        print('last evaluation on the training motions: ' + json.dumps(result.last_eval))
    return 0
