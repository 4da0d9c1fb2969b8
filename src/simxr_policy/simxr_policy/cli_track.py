"""
``simxr train track``: demonstrations for the imitator from the sampling-based tracker.

    simxr train track --motions @out/motions/bandai_stance/train.txt --out out/demos/train
        [--checkpoint C] [--set num_samples=32 --set max_ticks=120] [--shard 0/2]

The tracker (``core/sampling_tracker.py``) follows each motion with many perturbed copies of
the imitator's actions and keeps the best; ``--out`` gets one ``<motion>.npz`` per motion,
written atomically, so a second run (or ``--shard K/N`` processes side by side, one per core)
skips what is there. Train on them with ``simxr train imitator --set demos=[FOLDER]
--set ppo.bc_coef=...``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from simxr_policy.core.config_io import apply_overrides, from_dict
from simxr_policy.core.demos import track_motions
from simxr_policy.core.sampling_tracker import TrackedMotion, TrackerConfig
from simxr_policy.core.shipped import shipped_checkpoint
from simxr_policy.errors import PolicyConfigError, PolicyError
from simxr_sim.errors import SimError


def add_train_track(sub: argparse._SubParsersAction) -> None:
    """Add ``simxr train track`` to the ``train`` sub-commands."""
    track = sub.add_parser('track', help='demonstrations: a sampling-based tracker, the '
                           'imitator as its proposal, follows each motion (one .npz each)')
    track.add_argument('--motions', nargs='+', required=True,
                       help='motion specs: .npz, procedural:..., @list.txt')
    track.add_argument('--out', required=True, help='folder of the demonstrations')
    track.add_argument('--checkpoint', default=None,
                       help='the proposal imitator (default: the shipped one)')
    track.add_argument('--set', dest='overrides', action='append', default=[],
                       metavar='KEY=VALUE', help='a TrackerConfig field, e.g. num_samples=32')
    track.add_argument('--shard', default='0/1', metavar='K/N',
                       help='track every N-th motion from the K-th (N processes side by side)')
    track.set_defaults(run=run_track)


def _shard(text: str) -> tuple[int, int]:
    try:
        index, count = (int(x) for x in text.split('/'))
    except ValueError:
        raise PolicyConfigError(f'--shard {text!r}: use K/N, e.g. 0/2') from None
    return index, count


def _line(i: int, n: int, result: TrackedMotion | None, name: str, t0: float) -> str:
    if result is None:
        return f'[{i}/{n}] {name}: already there'
    fail = result.first_failure()
    state = 'tracked' if fail == len(result.distances) else f'failed at tick {fail}'
    return (f'[{i}/{n}] {name}: {len(result.actions)} ticks, {state}, farthest '
            f'{1000 * result.distances.max():.0f} mm, {result.retries} retries, '
            f'{result.sim_ticks} physics ticks ({time.perf_counter() - t0:.0f} s so far)')


def run_track(args: argparse.Namespace) -> int:
    """Track; return 0, or 2 on bad settings, motions or checkpoint."""
    t0 = time.perf_counter()
    try:
        config = from_dict(TrackerConfig, apply_overrides({}, args.overrides))
        checkpoint = Path(args.checkpoint) if args.checkpoint else shipped_checkpoint()
        report = track_motions(
            checkpoint, tuple(args.motions), args.out, config, _shard(args.shard),
            lambda i, n, result, name: print(_line(i, n, result, name, t0), flush=True))
    except (PolicyError, SimError) as exc:
        print(f'simxr train track: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'simxr train track: interrupted; the motions done are in {args.out} (run '
              'again to go on)', file=sys.stderr)
        return 130
    whole = sum(r.first_failure() == len(r.distances) for r in report.tracked)
    print(f'simxr train track: {len(report.tracked)} motions tracked ({whole} without a '
          f'failure), {len(report.found)} already in {args.out}')
    return 0
