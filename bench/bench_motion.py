"""
Benchmark: import and retarget the shared Bandai BVH clips; print timings and quality.

Usage: ``PYTHONPATH=src/simxr_sim python bench/bench_motion.py [--bandai PATH] [--every K]``.
Quality is measured against the source skeleton: bone-direction error of the mapped bones
(deg), position error of the mapped joints relative to the hip centre after height scaling (mm;
includes the unavoidable proportion differences between the rigs), foot-floor penetration (mm) and
foot skating (cm/frame while a foot box is within 3 cm of the floor), before and after the
cleanup (foot-skate reduction by leg IK).
"""

import argparse
from pathlib import Path
import resource
import sys
import time
import tracemalloc

import numpy as np
from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.metrics import bone_direction_errors, root_relative_position_errors
from simxr_sim.core.motion.retarget import PRIMARY_CHILD

DEFAULT_BANDAI = Path(__file__).resolve().parents[2] / 'shared' / 'motions' / 'bandai'


def _quality(motion, res):
    names = smpl.BODY_NAMES
    pairs = [(i, smpl.body_index(c)) for i, n in enumerate(names)
             if i > 0 and (c := PRIMARY_CHILD[n]) is not None
             and n in res.joint_map and c in res.joint_map]
    bodies = [i for i in range(1, smpl.NUM_BODIES) if res.mapped[i]]
    s = mo.foot_stats(motion)
    return {
        'dir_deg': float(bone_direction_errors(motion, res.source_positions, pairs).mean()),
        'pos_mm': 1000 * float(root_relative_position_errors(
            motion, res.source_positions, bodies, origin='hips').mean()),
        'float_mm': s.float_mm_median,
        'pen_mm': s.penetration_mm_mean,
        'pen_max_mm': s.penetration_mm_max,
        'skate_cm': s.skate_cm_per_frame_mean,
        'contact': float(np.mean(list(s.contact_fraction.values()))),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--bandai', default=str(DEFAULT_BANDAI))
    ap.add_argument('--every', type=int, default=1, help='use every K-th clip (1: all)')
    args = ap.parse_args()
    root = Path(args.bandai)
    clips = sorted(root.glob('**/*.bvh'))[::max(1, args.every)]
    if not clips:
        print(f'no BVH clips under {root}; pass --bandai PATH (the Bandai Namco Research '
              'Motion Dataset, not part of the repository)')
        return 1

    parse_t, retarget_t, clean_t, frames = [], [], [], 0
    before, after = [], []
    start = time.perf_counter()
    for clip in clips:
        t0 = time.perf_counter()
        bvh = mo.read_bvh(clip)
        t1 = time.perf_counter()
        res = mo.retarget_bvh_detailed(bvh, mo.RetargetConfig())
        t2 = time.perf_counter()
        cleaned = mo.reduce_foot_skate(res.motion)
        t3 = time.perf_counter()
        parse_t.append(t1 - t0)
        retarget_t.append(t2 - t1)
        clean_t.append(t3 - t2)
        frames += bvh.num_frames
        before.append(_quality(res.motion, res))
        after.append(_quality(cleaned, res))
    total = time.perf_counter() - start

    # Peak Python-side allocation of one import of the longest clip.
    longest = max(clips, key=lambda p: p.stat().st_size)
    tracemalloc.start()
    mo.reduce_foot_skate(mo.import_bvh(longest))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    per = np.array(parse_t) + np.array(retarget_t)
    print(f'{len(clips)} clips, {frames} frames ({frames / 30 / 60:.1f} min at 30 fps)')
    print(f'import+retarget per clip: median {1000 * np.median(per):.1f} ms '
          f'(parse {1000 * np.median(parse_t):.1f} ms, retarget '
          f'{1000 * np.median(retarget_t):.1f} ms); cleanup median '
          f'{1000 * np.median(clean_t):.1f} ms')
    print(f'total incl. metrics: {total:.1f} s; import+retarget only: {per.sum():.1f} s '
          f'({frames / per.sum():.0f} frames/s)')
    print(f'peak memory: tracemalloc {peak / 2 ** 20:.1f} MiB for the longest clip '
          f'({longest.name}), process max RSS {rss:.0f} MiB')
    print()
    keys = [('dir_deg', 'bone direction error (deg, mean)'),
            ('pos_mm', 'hip-centre-relative joint position error (mm)'),
            ('pen_mm', 'foot-floor penetration (mm, mean per frame)'),
            ('pen_max_mm', 'foot-floor penetration (mm, max per clip, mean)'),
            ('float_mm', 'lowest foot point (mm, median per clip)'),
            ('skate_cm', 'foot skating (cm/frame in contact)'),
            ('contact', 'foot contact fraction')]
    print(f'| {"metric (mean over clips)":<48} | {"retarget+ground":>15} | '
          f'{"+ foot-skate IK":>15} | {"ratio":>6} |')
    print(f'|{"-" * 50}|{"-" * 17}|{"-" * 17}|{"-" * 8}|')
    for k, label in keys:
        b = float(np.mean([q[k] for q in before]))
        a = float(np.mean([q[k] for q in after]))
        ratio = f'{a / b:6.2f}' if abs(b) > 1e-3 else '     -'
        print(f'| {label:<48} | {b:15.3f} | {a:15.3f} | {ratio} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
