"""
In-frame rates: how often each evaluation joint is seen by at least one headset camera.

Over the shared Bandai BVH clips (imported and retargeted as the dataset writer does:
``load_source_motion`` then ``ReferenceTrack`` at the rig's camera rate), per rig, the
fraction of frames in which each of the 11 evaluation joints (``smpl.METRIC_BODIES``)
projects through at least one camera's fisheye model inside its image and valid circle.
Geometry only (no rendering, no occlusion): the headset pose comes from the reference head
as ``egocentric.headset_pose`` computes it for the bags, the cameras are the rig's nominal
extrinsics (no randomization jitter). Printed beside the SimXR paper's in-frame figures for
its Quest 2 rig.

Usage: python bench/bench_inframe.py [--bandai DIR] [--every K] [--rigs quest2,aria]
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np
from simxr_data.core.dataset import load_source_motion
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import quat_to_mat as quat_to_matrix
from simxr_sim.core.reference import ReferenceTrack

DEFAULT_BANDAI = Path(__file__).resolve().parents[2] / 'shared' / 'motions' / 'bandai'
#: The paper's in-frame rates for its Quest 2 rig (%, low-high over left/right and sets).
PAPER_QUEST2 = {'Shoulder': '4-18', 'Elbow': '61-76', 'Wrist': '92-97'}


def _head_rotations(body_quat, head):
    """Return (T, 3, 3) world rotations of the head body."""
    return np.stack([quat_to_matrix(q) for q in body_quat[:, head]])


def in_view(rig, body_pos, body_quat):
    """Return (T, 11) whether each metric joint is inside any camera's view, per frame."""
    head = smpl.body_index(rig.head_body)
    rot_head = _head_rotations(body_quat, head)
    off = rig.head_offset
    headset_pos = body_pos[:, head] + rot_head @ off.translation
    headset_rot = rot_head @ off.rotation
    joints = body_pos[:, [smpl.body_index(n) for n in smpl.METRIC_BODIES]]
    # Joints in the headset frame: R^T (p - t), per frame.
    local = np.einsum('tji,tnj->tni', headset_rot, joints - headset_pos[:, None])
    flat = local.reshape(-1, 3)
    seen = np.zeros(flat.shape[0], dtype=bool)
    for cam in rig.models('native'):
        seen |= cam.project_headset(flat)[1]
    return seen.reshape(local.shape[:2])


def main() -> int:
    """Print the in-frame table per rig."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--bandai', type=Path, default=DEFAULT_BANDAI)
    ap.add_argument('--every', type=int, default=1, help='use every K-th clip (1: all)')
    ap.add_argument('--rigs', default='quest2,aria')
    args = ap.parse_args()
    clips = sorted(args.bandai.glob('*/*.bvh'))
    if not clips:
        print(f'no BVH clips under {args.bandai}; pass --bandai DIR (the Bandai Namco '
              'Research Motion Dataset, not part of the repository)', file=sys.stderr)
        return 0
    total_clips = len(clips)
    clips = clips[::max(1, args.every)]
    rigs = [find_rig(name) for name in args.rigs.split(',')]
    seen = {r.name: [] for r in rigs}
    elevation = []
    frames = 0
    start = time.perf_counter()
    for clip in clips:
        fps = rigs[0].cameras[0].fps
        track = ReferenceTrack(load_source_motion(str(clip)), fps)
        body_pos = np.asarray(track.body_pos, dtype=np.float64)
        body_quat = np.asarray(track.body_quat, dtype=np.float64)
        frames += body_pos.shape[0]
        for rig in rigs:
            if rig.cameras[0].fps != fps:
                raise SystemExit(f'rig {rig.name} runs at {rig.cameras[0].fps} Hz, '
                                 f'{rigs[0].name} at {fps}: run them separately')
            seen[rig.name].append(in_view(rig, body_pos, body_quat))
        forward = _head_rotations(body_quat, smpl.body_index('Head'))[:, :, 0]
        elevation.append(np.degrees(np.arcsin(np.clip(forward[:, 2], -1.0, 1.0))))
    elapsed = time.perf_counter() - start
    elev = np.concatenate(elevation)
    print(f'{len(clips)} of {total_clips} Bandai clips (every {max(1, args.every)}), '
          f'{frames} frames ({frames / fps / 3600:.2f} h at {fps:g} Hz), {elapsed:.1f} s; '
          f'head forward elevation median {np.median(elev):+.1f} deg '
          f'(p10 {np.percentile(elev, 10):+.1f}, p90 {np.percentile(elev, 90):+.1f})')
    rates = {name: 100.0 * np.concatenate(v).mean(axis=0) for name, v in seen.items()}
    clip_rates = {name: 100.0 * np.array([s.mean(axis=0) for s in v])
                  for name, v in seen.items()}
    names = [r.name for r in rigs]
    header = ' | '.join(f'{n + " %":>9} {"clip med":>8}' for n in names)
    print(f'\n| {"joint":<10} | {header} | {"paper Quest %":>13} |')
    print('|' + '-' * 12 + '|' + '|'.join('-' * 20 for _ in names) + '|' + '-' * 15 + '|')
    for j, joint in enumerate(smpl.METRIC_BODIES):
        cells = ' | '.join(f'{rates[n][j]:9.1f} {np.median(clip_rates[n][:, j]):8.1f}'
                           for n in names)
        paper = PAPER_QUEST2.get(joint[2:] if joint[1] == '_' else joint, '-')
        print(f'| {joint:<10} | {cells} | {paper:>13} |')
    print('\nrig %: frames (pooled over clips) with the joint inside at least one camera '
          "(image and valid circle); clip med: median of the clips' rates.")
    return 0


if __name__ == '__main__':
    sys.exit(main())
