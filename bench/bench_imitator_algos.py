"""
PPO against SuperTrack at equal wall time on the same motions (issue 10, item 3).

Runs ``simxr train imitator`` twice *at the same time*, once per ``--algo``, from the same
config, seed, motions and warm start, for the same wall-clock minutes, so whatever else
loads the machine loads both alike; each gets one torch thread and one physics thread.
Then it prints both runs' evaluations (success on the training and the held-out motions,
E_g-mpjpe, ticks simulated) against wall time, and draws one plot with both learning
curves (``algos.png`` in ``--out``).

The training motions are ``--train-clips`` clips evenly spread over a motion list (default
the flat-foot Bandai train split of ``simxr motion import``); the held-out ones are
``--val`` (default its val split). Neither is shipped: import them first (README).

Usage: python bench/bench_imitator_algos.py [--minutes 25] [--train-clips 128]
           [--init runs/imitator_bandai_flat/actor.safetensors] [--out out/bench/algos]
"""

import argparse
import json
from pathlib import Path
import subprocess
import sys
import time

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

ALGOS = ('ppo', 'supertrack')
#: iterations between evaluations: about the same wall time for both (a SuperTrack
#: iteration does 12 gradient steps beside its 4096 ticks, about 3x a PPO iteration)
EVAL_EVERY = {'ppo': 36, 'supertrack': 12}


def motion_subset(listing: Path, count: int, out: Path) -> Path:
    """Write ``count`` entries evenly spread over motion list ``listing``; return the file."""
    names = [x.strip() for x in listing.read_text().splitlines()
             if x.strip() and not x.startswith('#')]
    step = max(len(names) / count, 1.0)
    picked = [names[int(i * step)] for i in range(min(count, len(names)))]
    base = listing.parent
    path = out / 'train_subset.txt'
    path.write_text(''.join(f'{(base / n).resolve()}\n' for n in picked))
    return path


def launch(algo: str, args: argparse.Namespace, train_list: Path) -> subprocess.Popen:
    """Start one training run in the background; its console goes to OUT/ALGO.log."""
    run_dir = args.out / algo
    sets = [f'motions=["@{train_list}"]', f'val_motions=["@{args.val}"]',
            f'max_wall_minutes={args.minutes}', f'init_from={args.init}',
            f'sampler.eval_every={EVAL_EVERY[algo]}', 'env.num_workers=1', 'torch_threads=1',
            'checkpoint_every=1000000']
    cmd = ['simxr', 'train', 'imitator', '--config', str(args.config), '--algo', algo,
           '--out', str(run_dir)]
    for s in sets:
        cmd += ['--set', s]
    log = (args.out / f'{algo}.log').open('w')
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)


def read_jsonl(path: Path) -> list[dict]:
    """Rows of a JSONL log (none if it is missing)."""
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def report(out: Path) -> None:
    """Print the evaluations of both runs and plot them against wall time."""
    fig, (ax_s, ax_e) = plt.subplots(1, 2, figsize=(12, 4.5))
    print(f'{"algo":>10} {"wall min":>8} {"ticks":>10} {"train succ":>10} {"val succ":>8} '
          f'{"val g-mpjpe":>11} {"val up %":>8}')
    for algo, color in zip(ALGOS, ('tab:blue', 'tab:red')):
        evals = read_jsonl(out / algo / 'evals.jsonl')
        for e in evals:
            v = e.get('val', {})
            print(f'{algo:>10} {e["wall_s"] / 60:8.1f} {e["ticks"]:10,} '
                  f'{e["success_rate"]:10.3f} {v.get("success_rate", float("nan")):8.3f} '
                  f'{v.get("g_mpjpe_mm", float("nan")):11.1f} '
                  f'{100 * v.get("time_up_fraction", float("nan")):8.1f}')
        if not evals:
            continue
        minutes = [e['wall_s'] / 60 for e in evals]
        ax_s.plot(minutes, [e['success_rate'] for e in evals], 'o--', color=color,
                  label=f'{algo}, train clips')
        ax_s.plot(minutes, [e['val']['success_rate'] for e in evals if 'val' in e], 'o-',
                  color=color, label=f'{algo}, val clips')
        ax_e.plot(minutes, [e['val']['g_mpjpe_mm'] for e in evals if 'val' in e], 's-',
                  color=color, label=f'{algo}, val')
    ax_s.set(xlabel='wall time (min)', ylabel='success (any body within 0.5 m)',
             title='success at equal wall time')
    ax_e.set(xlabel='wall time (min)', ylabel='E_g-mpjpe (mm)', title='val E_g-mpjpe')
    for ax in (ax_s, ax_e):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / 'algos.png', dpi=110)
    print(f'plot: {out / "algos.png"}')


def main() -> int:
    """Run both, wait, report."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--minutes', type=float, default=25.0, help='wall time of each run')
    p.add_argument('--train-list', type=Path,
                   default=Path('out/motions/bandai_flat/train.txt'))
    p.add_argument('--val', type=Path, default=Path('out/motions/bandai_flat/val.txt'))
    p.add_argument('--train-clips', type=int, default=128)
    p.add_argument('--config', type=Path,
                   default=Path('src/simxr_policy/config/imitator_bandai_flat.yaml'))
    p.add_argument('--init', default='runs/imitator_bandai_flat/actor.safetensors')
    p.add_argument('--out', type=Path, default=Path('out/bench/algos'))
    p.add_argument('--report-only', action='store_true', help='re-print and re-plot')
    args = p.parse_args()
    if not args.report_only:
        for path in (args.train_list, args.val, args.config):
            if not path.is_file():
                print(f'bench_imitator_algos: {path} is missing; import the motions first '
                      '(README: simxr motion import)', file=sys.stderr)
                return 2
        args.out.mkdir(parents=True, exist_ok=True)
        train_list = motion_subset(args.train_list, args.train_clips, args.out)
        t0 = time.time()
        procs = {a: launch(a, args, train_list) for a in ALGOS}
        codes = {a: p.wait() for a, p in procs.items()}
        print(f'both runs ended after {(time.time() - t0) / 60:.1f} min: exit codes {codes}')
    report(args.out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
