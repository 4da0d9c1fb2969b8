"""
Dataset generation throughput, before and after, side by side in one run.

Runs ``simxr_data.core.dataset.generate`` (what ``simxr dataset generate`` calls) on the
same motions with the same settings (quest2 rig, training size 4 x 160x120, default domain
randomization) once per version of the ``simxr_data`` package, in a fresh interpreter each:
``--revs`` names git revisions (the Python packages of that revision are exported into a
temporary folder and put first on PYTHONPATH, so each version runs with the code it was
committed with) and ``worktree`` the working tree itself; ``REV+NAME=VALUE`` runs a version
with an environment variable set (e.g. ``worktree+LP_NUM_THREADS=2``, Mesa's raster threads
per process). Versions are run in turns (A B A B ...) for ``--rounds`` rounds, so that the
load of other processes on the machine falls on all of them alike; the table (printed after
every round) gives per version the median frames/s (a frame is the rig's four views plus
CameraInfo, pose, /tf and the reference pose, all written to MCAP), the spread over rounds,
CPU milliseconds per frame (this process and its workers: the figure least bent by other
load), and the ratios to the first version (frames/s: median over rounds of the per-round
ratios). Listing one revision per change (``--revs A,B,C,worktree``) shows what each change
bought.

Motions: ``--motions`` (comma-separated specs, default two 4 s procedural motions, which need
no data) plus ``--bandai N`` clips evenly spread over the shared Bandai BVH files, imported
once into project .npz files first (as ``simxr motion import`` would), so no version pays
for BVH retargeting.

Usage: nice python bench/bench_dataset_generate.py [--revs a0f8418,worktree] [--jobs 2]
           [--rounds 3] [--bandai 4] [--motions procedural:walk:4:0] [--max-frames 0]
"""

import argparse
import json
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from side_by_side import source_tree

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_BANDAI = ROOT.parent / 'shared' / 'motions' / 'bandai'
#: The last commit of src/simxr_data before the generation speed-ups.
BEFORE = 'a0f8418'


def child(spec: dict) -> None:
    """Generate one dataset (in this fresh interpreter) and print a JSON line of figures."""
    import simxr_data
    from simxr_data.core.dataset import DatasetConfig, generate
    config = DatasetConfig(rig=spec['rig'], resolution='training',
                           max_frames=spec['max_frames'])
    usage = [resource.getrusage(resource.RUSAGE_SELF),
             resource.getrusage(resource.RUSAGE_CHILDREN)]
    start = time.perf_counter()
    manifest = generate(spec['motions'], Path(spec['out']), config, jobs=spec['jobs'])
    wall = time.perf_counter() - start
    cpu = sum(u.ru_utime + u.ru_stime for u in (resource.getrusage(resource.RUSAGE_SELF),
                                                resource.getrusage(resource.RUSAGE_CHILDREN)))
    cpu -= sum(u.ru_utime + u.ru_stime for u in usage)
    print(json.dumps({'frames': manifest['frames'], 'wall': wall, 'cpu': cpu,
                      'sequences': len(manifest['sequences']),
                      'package': str(Path(simxr_data.__file__).parent)}))


def import_bandai(folder: Path, count: int, tmp: Path) -> list[str]:
    """Import ``count`` evenly spread Bandai BVH clips into .npz files; return their paths."""
    from simxr_sim.core import motion as mo
    clips = sorted(folder.glob('*/*.bvh'))
    if not clips:
        print(f'no BVH clips under {folder}: --bandai skipped (the Bandai Namco Research '
              'Motion Dataset is not part of the repository)', file=sys.stderr)
        return []
    picks = np.linspace(0, len(clips) - 1, min(count, len(clips))).round().astype(int)
    (tmp / 'motions').mkdir()
    out = []
    for i in picks:
        motion = mo.import_motion(clips[i])
        out.append(str(mo.save(motion, tmp / 'motions' / f'{clips[i].stem}.npz')))
    return out


def run_child(sources: list[Path], spec: dict, extra_env: dict) -> dict:
    """Run one generation in a fresh interpreter with ``sources`` first on PYTHONPATH."""
    env = dict(os.environ, **extra_env)
    env['PYTHONPATH'] = os.pathsep.join([str(s) for s in sources]
                                        + [env.get('PYTHONPATH', '')])
    proc = subprocess.run([sys.executable, __file__, '--child', json.dumps(spec)], env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f'generation with {sources[0]} failed:\n{proc.stderr[-3000:]}')
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> int:
    """Print the before/after table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--revs', default=f'{BEFORE},worktree',
                    help='comma-separated git revisions of simxr_data, or worktree')
    ap.add_argument('--motions', default='procedural:walk:4:0,procedural:wave:4:1')
    ap.add_argument('--bandai', type=int, default=0, help='add N Bandai clips')
    ap.add_argument('--bandai-dir', type=Path, default=DEFAULT_BANDAI)
    ap.add_argument('--jobs', type=int, default=2, help='generation worker processes')
    ap.add_argument('--rounds', type=int, default=3)
    ap.add_argument('--max-frames', type=int, default=0, help='frames per sequence (0: all)')
    ap.add_argument('--rig', default='quest2')
    ap.add_argument('--child', default='', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(json.loads(args.child))
        return 0
    revs = [r.strip() for r in args.revs.split(',') if r.strip()]
    with tempfile.TemporaryDirectory(prefix='bench_dataset_generate_') as tmp_name:
        tmp = Path(tmp_name)
        motions = [m for m in args.motions.split(',') if m]
        motions += import_bandai(args.bandai_dir, args.bandai, tmp) if args.bandai else []
        trees, sources, envs = {}, {}, {}
        for rev in revs:
            name, *assignments = rev.split('+')
            envs[rev] = dict(a.split('=', 1) for a in assignments)
            trees[name] = trees.get(name) or source_tree(name, tmp)
            sources[rev] = trees[name]
        results: dict[str, list[dict]] = {rev: [] for rev in revs}
        for r in range(args.rounds):
            for rev in revs:
                spec = {'motions': motions, 'out': str(tmp / f'out_{r}_{rev}'),
                        'jobs': args.jobs, 'max_frames': args.max_frames, 'rig': args.rig}
                res = run_child(sources[rev], spec, envs[rev])
                results[rev].append(res)
                print(f'round {r + 1}/{args.rounds} {rev:>10s}: {res["frames"]} frames in '
                      f'{res["wall"]:6.1f} s = {res["frames"] / res["wall"]:6.1f} frames/s, '
                      f'{1e3 * res["cpu"] / res["frames"]:6.1f} CPU ms/frame '
                      f'({res["package"]})', file=sys.stderr, flush=True)
            table(revs, results, motions, args)
    return 0


def table(revs: list[str], results: dict[str, list[dict]], motions: list[str],
          args: argparse.Namespace) -> None:
    """Print the comparison of the rounds run so far."""
    rounds = len(results[revs[-1]])
    frames = results[revs[0]][0]['frames']
    print(f'\n{args.rig} training size, default randomization, jobs={args.jobs}, '
          f'{len(motions)} motions = {frames} frames per run, {rounds} round(s) '
          f'(interleaved); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs')
    width = max(10, *(len(r) for r in revs))
    print(f'| {"simxr_data":<{width}} | {"frames/s (median)":>17} | {"min - max":>13} | '
          f'{"CPU ms/frame":>12} | {"x vs " + revs[0]:>15} | {"CPU x":>6} |')
    print('|' + '|'.join('-' * (w + 2) for w in (width, 17, 13, 12, 15, 6)) + '|')
    base = [res['frames'] / res['wall'] for res in results[revs[0]]]
    base_cpu = statistics.median(res['cpu'] / res['frames'] for res in results[revs[0]])
    for rev in revs:
        rates = [res['frames'] / res['wall'] for res in results[rev]][:rounds]
        cpu = statistics.median(res['cpu'] / res['frames'] for res in results[rev][:rounds])
        ratio = statistics.median(a / b for a, b in zip(rates, base))
        print(f'| {rev:<{width}} | {statistics.median(rates):17.1f} | '
              f'{min(rates):5.1f} - {max(rates):5.1f} | {1e3 * cpu:12.1f} | {ratio:14.2f}x | '
              f'{base_cpu / cpu:5.2f}x |', flush=True)
    print("x vs: median over rounds of frames/s over the first version's in the same round; "
          "CPU x: its CPU ms/frame over this one's (both over every process of the run)")
    return 0


if __name__ == '__main__':
    sys.exit(main())
