"""
``simxr motion``: import, inspect and preview motions (argparse only, no ROS).

``register(subparsers)`` adds the ``motion`` command to a top-level ``simxr`` parser;
``main(argv)`` runs it standalone (``python -m simxr_sim.cli_motion ...``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.collection import import_folder


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``motion`` command (import / inspect / preview) to ``subparsers``."""
    p = subparsers.add_parser('motion', help='import, inspect and preview motions')
    sub = p.add_subparsers(dest='motion_command', required=True)

    imp = sub.add_parser('import', help='convert BVH / AMASS / procedural to a project .npz')
    imp.add_argument('source', help='a .bvh or AMASS .npz file, procedural:<kind> '
                     f'({", ".join(mo.KINDS)}), or a folder of them (imported recursively)')
    imp.add_argument('-o', '--output', required=True,
                     help='the .npz to write; for a folder source, the folder that receives '
                     'the .npz files and the train/val/test.txt motion lists')
    imp.add_argument('--format', default='auto', choices=['auto', 'bvh', 'amass', 'procedural'])
    imp.add_argument('--fps', type=float, default=None,
                     help='resample to this rate (procedural: the generation rate, default 30)')
    imp.add_argument('--units', default='auto', choices=['auto', 'm', 'cm', 'mm', 'inch'])
    imp.add_argument('--up', default='auto', choices=['auto', 'y', 'z'])
    imp.add_argument('--joint-map', default='auto', choices=['auto', *mo.JOINT_MAPS])
    imp.add_argument('--height-scale', type=float, default=1.0)
    imp.add_argument('--no-ground', action='store_true', help='skip ground alignment')
    imp.add_argument('--foot-skate', action='store_true', help='reduce foot skating (leg IK)')
    imp.add_argument('--duration', type=float, default=5.0, help='procedural: seconds')
    imp.add_argument('--seed', type=int, default=0, help='procedural: random seed')
    imp.set_defaults(run=_cmd_import)

    ins = sub.add_parser('inspect', help='frames, fps, duration, foot contact and skating')
    ins.add_argument('motion', help='a project .npz (or any importable file)')
    ins.add_argument('--contact-height', type=float, default=0.03,
                     help='a foot box is in contact below this height (m)')
    ins.set_defaults(run=_cmd_inspect)

    pre = sub.add_parser('preview', help='render a stick-figure preview video (.mp4 / .avi)')
    pre.add_argument('motion', help='a project .npz (or any importable file)')
    pre.add_argument('-o', '--output', required=True, help='video file (.mp4 or .avi)')
    pre.add_argument('--size', type=int, default=480, help='frame height in pixels')
    pre.add_argument('--max-frames', type=int, default=0, help='0: all frames')
    pre.set_defaults(run=_cmd_preview)
    return p


def _load_any(path: str) -> mo.Motion:
    return mo.import_motion(path)


def _cmd_import_folder(args: argparse.Namespace, cfg: mo.RetargetConfig) -> int:
    def progress(i: int, n: int, name: str) -> None:
        if i % 50 == 0 or i == n - 1:
            print(f'[{i + 1}/{n}] {name}', flush=True)

    report = import_folder(args.source, args.output, cfg, progress=progress)
    for path, reason in report.skipped:
        print(f'skipped {path}: {reason}', file=sys.stderr)
    counts = ', '.join(f'{k} {len(v)}' for k, v in report.splits.items())
    print(f'wrote {report.imported} motions to {args.output} ({report.reused} already there; '
          f'{len(report.skipped)} skipped); splits: {counts}; train with '
          f'motions: ["@{Path(args.output) / "train.txt"}"]')
    return 0 if report.imported else 2


def _cmd_import(args: argparse.Namespace) -> int:
    if Path(args.source).is_dir():
        return _cmd_import_folder(args, mo.RetargetConfig(
            joint_map=args.joint_map, units=args.units, up_axis=args.up,
            height_scale=args.height_scale, ground=not args.no_ground,
            foot_skate=args.foot_skate))
    if args.source.startswith('procedural:'):  # the spec the sim node's motions take
        args.format, args.source = 'procedural', args.source.split(':', 1)[1]
    if args.format == 'procedural':
        m = mo.generate(mo.ProceduralConfig(
            kind=args.source, duration=args.duration, fps=args.fps or 30.0, seed=args.seed,
            height_scale=args.height_scale))
    else:
        cfg = mo.RetargetConfig(joint_map=args.joint_map, units=args.units, up_axis=args.up,
                                height_scale=args.height_scale, ground=not args.no_ground,
                                foot_skate=args.foot_skate)
        fmt = 'auto' if args.format == 'auto' else args.format
        m = mo.import_motion(args.source, fmt, cfg)
        if args.fps:
            m = mo.resample(m, args.fps)
    out = mo.save(m, args.output)
    print(f'wrote {out}: {m.num_frames} frames at {m.fps:g} fps ({m.duration:.2f} s)')
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    m = _load_any(args.motion)
    s = mo.foot_stats(m, contact_height=args.contact_height)
    pos, _ = mo.fk(m)
    print(f'name: {m.name}')
    print(f'frames: {m.num_frames}  fps: {m.fps:g}  duration: {m.duration:.2f} s  '
          f'height_scale: {m.height_scale:g}')
    travel = np.linalg.norm(np.diff(m.root_trans[:, :2], axis=0), axis=-1).sum()
    print(f'root travel: {travel:.2f} m  pelvis height: {m.root_trans[:, 2].min():.3f}..'
          f'{m.root_trans[:, 2].max():.3f} m  head height max: {pos[:, 15, 2].max():.3f} m')
    for side in ('L', 'R'):
        print(f'foot {side}: contact {100 * s.contact_fraction[side]:.0f}% of frames, '
              f'skating {s.skate_cm_per_frame[side]:.2f} cm/frame')
    print(f'floor penetration: mean {s.penetration_mm_mean:.1f} mm, max '
          f'{s.penetration_mm_max:.1f} mm; median lowest foot point {s.float_mm_median:.1f} mm')
    for k, v in sorted(m.source.items()):
        print(f'source.{k}: {v if len(v) < 100 else v[:97] + "..."}')
    return 0


_LEFT = {i for i, n in enumerate(smpl.BODY_NAMES) if n.startswith('L_')}
_RIGHT = {i for i, n in enumerate(smpl.BODY_NAMES) if n.startswith('R_')}


def render_stick_frames(motion: mo.Motion, size: int = 480, max_frames: int = 0):
    """
    Yield BGR images (size x 2 size): a side and a front view of each frame.

    Views follow the pelvis and its heading (the figure faces right in the side view and the
    viewer in the front view); left bodies are drawn blue, right red, the floor grey.
    """
    import cv2

    pos, rot = mo.fk(motion)
    n = motion.num_frames if max_frames <= 0 else min(max_frames, motion.num_frames)
    scale = size / 2.4  # pixels per metre: 2.4 m tall views
    fwd = rot[:, 0, :, 0]
    yaw = np.arctan2(fwd[:, 1], fwd[:, 0])
    for t in range(n):
        img = np.full((size, 2 * size, 3), 255, dtype=np.uint8)
        c, s = np.cos(yaw[t]), np.sin(yaw[t])
        rel = pos[t] - pos[t, 0] * np.array([1.0, 1.0, 0.0])
        heading = np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1],
                            rel[:, 2]], -1)  # x forward, y left, z up
        floor = int(size * 0.9)
        # Side view: forward -> right. Front view: the figure's left appears on the right.
        for cx, horiz in ((size // 2, heading[:, 0]), (size + size // 2, heading[:, 1])):
            pts = np.stack([cx + horiz * scale, floor - heading[:, 2] * scale], -1)
            pts = np.round(pts).astype(int)
            cv2.line(img, (cx - size // 2, floor), (cx + size // 2 - 1, floor),
                     (160, 160, 160), 1)
            for i in range(1, smpl.NUM_BODIES):
                j = smpl.PARENTS[i]
                col = (200, 80, 0) if i in _LEFT else (0, 0, 200) if i in _RIGHT else (40,) * 3
                cv2.line(img, tuple(pts[j]), tuple(pts[i]), col, 2, cv2.LINE_AA)
        cv2.putText(img, f'{motion.name} {t}/{motion.num_frames}  side | front',
                    (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        yield img


def _cmd_preview(args: argparse.Namespace) -> int:
    import cv2

    m = _load_any(args.motion)
    out = Path(args.output)
    fourcc = cv2.VideoWriter_fourcc(*('mp4v' if out.suffix.lower() == '.mp4' else 'MJPG'))
    writer = cv2.VideoWriter(str(out), fourcc, m.fps, (2 * args.size, args.size))
    if not writer.isOpened():
        print(f'error: cannot open a video writer for {out}', file=sys.stderr)
        return 1
    count = 0
    try:
        for img in render_stick_frames(m, args.size, args.max_frames):
            writer.write(img)
            count += 1
    finally:
        writer.release()
    print(f'wrote {out}: {count} frames')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``simxr motion ...`` standalone; errors print one line and return 2."""
    parser = argparse.ArgumentParser(prog='simxr')
    register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except (mo.MotionError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
