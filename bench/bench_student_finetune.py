"""
The student's encoder: cached features against end-to-end fine-tuning, at equal wall time.

Distillation trains on cached encoder features by default (the encoder is pre-trained on key
points, then frozen, so an update costs the MLP alone); ``finetune_encoder`` back-propagates
into the encoder too, on the views themselves (issue 11 asks for the difference). Both runs
start from the same shipped student (``init_from``, so neither pays for pre-training), with
the same config, data and seed, and run *at the same time* for the same wall minutes, one
torch thread and one physics thread each; then both runs' evaluations are printed against
wall time and drawn in one plot (``finetune.png`` in ``--out``).

Needs the quest2 datasets of ``config/student_quest2.yaml`` (README: simxr dataset generate).

Usage: python bench/bench_student_finetune.py [--minutes 25] [--init quest2]
           [--config src/simxr_policy/config/student_quest2.yaml] [--out out/bench/finetune]
"""

import argparse
from pathlib import Path
import sys
import time

from side_by_side import compare, run_together
import yaml

#: variant -> (finetune_encoder, iterations between evaluations: about equal wall time, an
#: end-to-end update costing several cached ones)
VARIANTS = {'cached': (False, 12), 'end_to_end': (True, 6)}


def command(name: str, args: argparse.Namespace) -> list[str]:
    """Return the ``simxr train student`` command line of one variant."""
    finetune, eval_every = VARIANTS[name]
    sets = [f'init_from={args.init}', f'finetune_encoder={str(finetune).lower()}',
            f'max_wall_minutes={args.minutes}', f'eval_every={eval_every}',
            'beta_iterations=0', 'torch_threads=1', 'num_workers=1', 'total_iterations=100000',
            'checkpoint_every=100000']
    cmd = ['simxr', 'train', 'student', '--config', str(args.config), '--out',
           str(args.out / name)]
    for s in sets:
        cmd += ['--set', s]
    return cmd


def main() -> int:
    """Run both, wait, report."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--minutes', type=float, default=25.0, help='wall time of each run')
    p.add_argument('--init', default='quest2', help='shipped student name or checkpoint')
    p.add_argument('--config', type=Path,
                   default=Path('src/simxr_policy/config/student_quest2.yaml'))
    p.add_argument('--out', type=Path, default=Path('out/bench/finetune'))
    p.add_argument('--report-only', action='store_true', help='re-print and re-plot')
    args = p.parse_args()
    if not args.report_only:
        missing = [d for d in yaml.safe_load(args.config.read_text())['datasets']
                   if not Path(d, 'manifest.json').is_file()]
        if missing:
            print(f'bench_student_finetune: dataset {missing[0]} is missing; generate it first '
                  '(README: simxr dataset generate)', file=sys.stderr)
            return 2
        args.out.mkdir(parents=True, exist_ok=True)
        t0 = time.time()
        codes = run_together({n: command(n, args) for n in VARIANTS}, args.out)
        print(f'both runs ended after {(time.time() - t0) / 60:.1f} min: exit codes {codes}')
    compare({n: args.out / n for n in VARIANTS}, 'samples', args.out / 'finetune.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
