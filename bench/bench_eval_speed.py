"""
The imitator's evaluation, before and after, side by side: wall time, environments stepped.

Run from the repository root (after ``source scripts/env.sh``):

    python bench/bench_eval_speed.py [--checkpoint PATH] [--motions SPEC ...]
        [--before REV] [--repeats 2]

Each code tree (git revision ``--before``, exported to a temporary folder, and the working
tree) runs in its own process and plays every motion once with the checkpoint's
deterministic action (``evaluate_imitator``, what ``simxr eval imitator`` and a training's
evaluations call), in interleaved rounds so that host noise hits both alike. It prints per
tree the median and p99 wall time of an evaluation, the environment-ticks the physics
stepped (``BatchPhysics.step``) against the ticks the motions needed, and the headline
figures, with the ratios to ``before``, and how many motions the two trees judge alike.
Defaults: the shipped imitator on 12 procedural clips of unequal lengths (no data needed);
for real motion, ``--motions @out/motions/bandai_stance/val.txt``.
"""

import argparse
from pathlib import Path
import statistics
import tempfile

import numpy as np
from side_by_side import source_tree, TreeProcess
from simxr_policy.core.shipped import shipped_checkpoint

DEFAULT_MOTIONS = tuple(f'procedural:{k}:{s}:{s}' for k in ('stand', 'walk', 'wave')
                        for s in (2, 4, 6, 9))

# The child measures one code tree; it uses only APIs that the old tree has too.
_CHILD = r"""
import json, sys, time
import numpy as np, torch
from simxr_policy.core.imitator import evaluate_imitator, Imitator
from simxr_sim.core import batch as batch_mod
from simxr_sim.core.reference import build_library


def main():
    args = json.loads(sys.argv[1])
    torch.set_num_threads(1)
    imitator = Imitator.load(args['checkpoint'])
    h = imitator.env_config.humanoid
    library = build_library(tuple(args['motions']), h.control_rate_hz, h.height_scale)
    stepped = [0]
    step = batch_mod.BatchPhysics.step

    def counted(self, targets, *rest, **kw):
        ids = rest[0] if rest else kw.get('env_ids')
        stepped[0] += self.num_envs if ids is None else len(ids)
        return step(self, targets, *rest, **kw)
    batch_mod.BatchPhysics.step = counted
    print(json.dumps({'ready': True}), flush=True)
    for line in sys.stdin:
        if not json.loads(line)['ticks']:
            break
        stepped[0] = 0
        t0 = time.perf_counter()
        result = evaluate_imitator(imitator, library)
        wall = time.perf_counter() - t0
        print(json.dumps({'wall_s': wall, 'stepped': stepped[0], 'summary': result.summary(),
                          'needed': int(sum(m.episode.frames for m in result.motions)),
                          'success': {m.name: bool(m.success) for m in result.motions}}),
              flush=True)


if __name__ == '__main__':
    main()
"""

_FIGURES = (('success_rate', 'Succ', 100.0, '%'), ('time_up_fraction', 'time up', 100.0, '%'),
            ('g_mpjpe_mm', 'E_g-mpjpe', 1.0, ' mm'), ('mpjpe_mm', 'E_mpjpe', 1.0, ' mm'))


def main() -> None:
    """Run both trees in interleaved rounds and print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--checkpoint', default=None,
                        help='an imitator checkpoint (default: the shipped one)')
    parser.add_argument('--motions', nargs='+', default=list(DEFAULT_MOTIONS),
                        help='motion specs, @list.txt')
    parser.add_argument('--before', default='1ac315a~1',
                        help='git revision of the baseline (default: before the slots)')
    parser.add_argument('--repeats', type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / 'child.py'
        script.write_text(_CHILD)
        trees = {f'before ({args.before})': source_tree(args.before, Path(tmp)),
                 'after': source_tree('worktree', Path(tmp))}
        checkpoint = Path(args.checkpoint) if args.checkpoint else shipped_checkpoint()
        child_args = {'checkpoint': str(checkpoint.resolve()),
                      'motions': args.motions}
        procs = {name: TreeProcess(script, tree, child_args) for name, tree in trees.items()}
        rounds: dict[str, list[dict]] = {name: [] for name in procs}
        try:
            for r in range(args.repeats):
                for name, proc in procs.items():
                    rounds[name].append(proc.run(1))
                    print(f'round {r + 1}: {name} {rounds[name][-1]["wall_s"]:.1f} s',
                          flush=True)
        finally:
            for proc in procs.values():
                proc.close()
    _report(rounds)


def _report(rounds: dict[str, list[dict]]) -> None:
    names = list(rounds)
    base = statistics.median(r['wall_s'] for r in rounds[names[0]])
    print(f'\n{"tree":<22} {"wall s median":>14} {"p99":>7} {"x before":>9} '
          f'{"env-ticks stepped":>18} {"needed":>8} ' +
          ' '.join(f'{label:>10}' for _, label, _, _ in _FIGURES))
    for name in names:
        walls = [r['wall_s'] for r in rounds[name]]
        med, p99 = statistics.median(walls), float(np.percentile(walls, 99))
        last = rounds[name][-1]
        figures = ' '.join(f'{last["summary"][key] * scale:>7.1f}{unit:<3}'
                           for key, _, scale, unit in _FIGURES)
        print(f'{name:<22} {med:>14.1f} {p99:>7.1f} {base / med:>8.2f}x '
              f'{last["stepped"]:>18,} {last["needed"]:>8,} {figures}')
    a, b = (rounds[n][-1]['success'] for n in names)
    alike = sum(a[k] == b[k] for k in a)
    print(f'\nmotions judged alike (head rule): {alike} of {len(a)}; repeats per tree: '
          f'{len(rounds[names[0]])}')


if __name__ == '__main__':
    main()
