"""
Imitator training variants at equal wall time on the same motions (issue 10, item 3).

Runs ``simxr train imitator`` once per variant *at the same time*, from the same config,
seed, motions and warm start, for the same wall-clock minutes, so whatever else loads the
machine loads them alike; each gets one torch thread and one physics thread. Then it prints
every run's evaluations (success on the training and the held-out motions, E_g-mpjpe, ticks
simulated) against wall time, and draws one plot with all learning curves (``algos.png``
in ``--out``).

The default variants are PPO against SuperTrack. ``--variant LABEL=ALGO[,KEY=VALUE...]``
replaces them: ``--variant control=ppo --variant gamma99=ppo,ppo.gamma=0.99`` compares a
hyper-parameter (``KEY=VALUE`` are ``--set`` overrides of the config; a list value keeps its
commas: ``--variant ahead=ppo,env.future_ticks=[5,15]``).

The training motions are ``--train-clips`` clips evenly spread over a motion list (default
the flat-foot Bandai train split of ``simxr motion import``; 0: all of it); the held-out
ones are ``--val`` (default its val split). Neither is shipped: import them first (README).

Usage: python bench/bench_imitator_algos.py [--minutes 25] [--train-clips 128]
           [--init runs/imitator_bandai_flat/actor.safetensors] [--out out/bench/algos]
           [--variant LABEL=ALGO[,KEY=VALUE...] ...] [--earlier LABEL=EVALS.jsonl ...]

``--earlier`` adds the evaluations of a run of another session (``runs/*/..._evals.jsonl``)
to the report: same motions, seed and warm start, so comparable at equal ticks (the third
panel), not at equal wall time.
"""

import argparse
from dataclasses import replace
from pathlib import Path
import re
import sys
import time

from side_by_side import compare, run_together

ALGOS = ('ppo', 'supertrack')
DEFAULT_VARIANTS = ('ppo=ppo', 'supertrack=supertrack')
#: iterations between evaluations: about the same wall time for both (a SuperTrack
#: iteration does 12 gradient steps beside its 4096 ticks, about 3x a PPO iteration)
EVAL_EVERY = {'ppo': 36, 'supertrack': 12}


def motion_subset(listing: Path, count: int, out: Path) -> Path:
    """Write ``count`` entries evenly spread over motion list ``listing``; return the file."""
    names = [x.strip() for x in listing.read_text().splitlines()
             if x.strip() and not x.startswith('#')]
    count = count or len(names)
    step = max(len(names) / count, 1.0)
    picked = [names[int(i * step)] for i in range(min(count, len(names)))]
    path = out / 'train_subset.txt'
    path.write_text(''.join(f'{(listing.parent / n).resolve()}\n' for n in picked))
    return path


def parse_variant(text: str) -> tuple[str, str, list[str]]:
    """Return (label, algo, overrides) of ``LABEL=ALGO[,KEY=VALUE...]``; ValueError if bad."""
    label, _, rest = text.partition('=')
    # commas inside brackets belong to a list value: env.future_ticks=[5,15]
    algo, *overrides = re.split(r',(?![^\[]*\])', rest)
    if not label or algo not in ALGOS or any('=' not in o for o in overrides):
        raise ValueError(f'--variant {text!r}: expected LABEL=ALGO[,KEY=VALUE...] with ALGO '
                         f'one of {", ".join(ALGOS)}')
    return label, algo, overrides


def parse_earlier(text: str) -> tuple[str, Path]:
    """Return (label, path) of ``LABEL=EVALS.jsonl``; ValueError if bad or missing."""
    label, _, path = text.partition('=')
    if not label or not Path(path).is_file():
        raise ValueError(f'--earlier {text!r}: expected LABEL=PATH of an evals.jsonl file '
                         'that exists')
    return label, Path(path)


def command(label: str, algo: str, overrides: list[str], args: argparse.Namespace,
            train_list: Path) -> list[str]:
    """Return the ``simxr train imitator`` command line of one run."""
    sets = [f'motions=["@{train_list}"]', f'val_motions=["@{args.val}"]',
            f'max_wall_minutes={args.minutes}', f'init_from={args.init}',
            f'sampler.eval_every={EVAL_EVERY[algo]}', 'env.num_workers=1', 'torch_threads=1',
            'checkpoint_every=1000000', *overrides]
    cmd = ['simxr', 'train', 'imitator', '--config', str(args.config), '--algo', algo,
           '--out', str(args.out / label)]
    for s in sets:
        cmd += ['--set', s]
    return cmd


def world_model_drift(run_dir: Path, val: Path, ticks: int = 64) -> None:
    """
    Print how far the SuperTrack run's world model drifts from the simulator, open loop.

    Real windows are collected on the held-out motions with the run's last policy (with its
    noise, as in training); the model is unrolled on their PD targets from their first state.
    """
    import numpy as np
    from simxr_policy.core import checkpoint as ckpt
    from simxr_policy.core.config_io import from_dict
    from simxr_policy.core.env import ImitationEnv
    from simxr_policy.core.networks import ActorCritic
    from simxr_policy.core.supertrack import collect, Replay
    from simxr_policy.core.train_config import TrainConfig
    from simxr_policy.core.train_run import load_library
    from simxr_policy.core.train_supertrack import WORLD_MODEL
    from simxr_policy.core.world_model import open_loop_error, WorldModel
    import torch
    last = ckpt.load(run_dir / 'last.safetensors')
    config = from_dict(TrainConfig, last.meta['config'])
    model = ActorCritic(config.env.obs_size, 69, config.network)
    model.load_state_dict(last.model_state())
    world = WorldModel(config.supertrack.world_model, 1.0 / config.env.humanoid.control_rate_hz)
    world.load_state_dict(ckpt.load(run_dir / WORLD_MODEL).model_state())
    library = load_library(config, (f'@{val}',))
    rng = np.random.default_rng(0)
    with ImitationEnv(replace(config.env, num_envs=32, num_workers=1), library) as env:
        replay = Replay(ticks, 32)
        collect(model, env, replay, np.zeros(32, np.int64), rng, ticks, env.reset_all(rng))
    lengths = (1, 2, 4, 8, 16, 32)
    print(f'world model open-loop body position error (mm), {run_dir}:')
    for length in lengths:
        drawn = replay.sample(rng, length, 256)
        if drawn is None:
            continue
        slots, envs = drawn
        err = open_loop_error(world, replay.states(slots, envs),
                              torch.from_numpy(replay.targets[slots[:-1], envs[None, :]]))
        print(f'  after {length:2d} ticks: {1000 * float(err[-1]):7.1f} mm '
              f'({len(envs)} windows)')


def main() -> int:
    """Run both, wait, report."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--minutes', type=float, default=25.0, help='wall time of each run')
    p.add_argument('--train-list', type=Path,
                   default=Path('out/motions/bandai_flat/train.txt'))
    p.add_argument('--val', type=Path, default=Path('out/motions/bandai_flat/val.txt'))
    p.add_argument('--train-clips', type=int, default=128, help='0: the whole list')
    p.add_argument('--config', type=Path,
                   default=Path('src/simxr_policy/config/imitator_bandai_flat.yaml'))
    p.add_argument('--init', default='runs/imitator_bandai_flat/actor.safetensors')
    p.add_argument('--out', type=Path, default=Path('out/bench/algos'))
    p.add_argument('--variant', action='append', default=None,
                   help='LABEL=ALGO[,KEY=VALUE...] (repeat; default: ppo and supertrack)')
    p.add_argument('--report-only', action='store_true', help='re-print and re-plot')
    p.add_argument('--earlier', action='append', default=[], metavar='LABEL=EVALS.jsonl',
                   help="also report an earlier run's evaluations (compare at equal ticks)")
    p.add_argument('--drift', action='store_true',
                   help='also measure the SuperTrack world model against the simulator')
    args = p.parse_args()
    try:
        variants = [parse_variant(v) for v in args.variant or DEFAULT_VARIANTS]
        earlier = dict(parse_earlier(e) for e in args.earlier)
    except ValueError as exc:
        print(f'bench_imitator_algos: {exc}', file=sys.stderr)
        return 2
    if not args.report_only:
        for path in (args.train_list, args.val, args.config):
            if not path.is_file():
                print(f'bench_imitator_algos: {path} is missing; import the motions first '
                      '(README: simxr motion import)', file=sys.stderr)
                return 2
        args.out.mkdir(parents=True, exist_ok=True)
        train_list = motion_subset(args.train_list, args.train_clips, args.out)
        t0 = time.time()
        codes = run_together({label: command(label, algo, sets, args, train_list)
                              for label, algo, sets in variants}, args.out)
        print(f'the runs ended after {(time.time() - t0) / 60:.1f} min: exit codes {codes}')
    compare({**earlier, **{label: args.out / label for label, _, _ in variants}}, 'ticks',
            args.out / 'algos.png')
    if args.drift:
        for label, algo, _ in variants:
            if algo == 'supertrack':
                world_model_drift(args.out / label, args.val)
    return 0


if __name__ == '__main__':
    sys.exit(main())
