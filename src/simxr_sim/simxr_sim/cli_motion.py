"""
``simxr motion``: import, inspect and preview motions (argparse only, no ROS).

``register(subparsers)`` adds the ``motion`` command to a top-level ``simxr`` parser;
``main(argv)`` runs it standalone (``python -m simxr_sim.cli_motion ...``).
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
import sys
from typing import Callable, Sequence

import numpy as np

from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.balance import balance_stats
from simxr_sim.core.motion.collection import import_folder
from simxr_sim.core.motion.spec import is_procedural, load_motion, load_one, SPEC_HELP
from simxr_sim.core.progress import ProgressBar
from simxr_sim.errors import SimError

# What a bad motion, file or setting raises: one line on stderr and exit status 2.
USER_ERRORS = (mo.MotionError, SimError, OSError)


def _user_errors(command: str) -> Callable:
    """Make ``run(args)`` answer a user error with one line on stderr and exit status 2."""
    def wrap(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        @functools.wraps(run)
        def guarded(args: argparse.Namespace) -> int:
            try:
                return run(args)
            except USER_ERRORS as exc:
                print(f'simxr motion {command}: {exc}', file=sys.stderr)
                return 2
        return guarded
    return wrap


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``motion`` command (import / inspect / preview) to ``subparsers``."""
    p = subparsers.add_parser('motion', help='import, inspect and preview motions')
    sub = p.add_subparsers(dest='motion_command', required=True)

    imp = sub.add_parser('import', help='convert BVH / AMASS / procedural to a project .npz')
    imp.add_argument('source', help='a .bvh or AMASS .npz file, procedural:<kind>[:<seconds>'
                     f'[:<seed>]] ({", ".join(mo.KINDS)}), or a folder of them (imported '
                     'recursively)')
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
    imp.add_argument('--ground', default='stance', choices=['stance', 'clip'],
                     help="stance: each frame's planted foot on the floor (default); clip: "
                          "the clip's lowest foot point, once")
    imp.add_argument('--foot-skate', action='store_true', help='reduce foot skating (leg IK)')
    imp.add_argument('--duration', type=float, default=5.0,
                     help='procedural: seconds, where the spec names none')
    imp.add_argument('--seed', type=int, default=0,
                     help='procedural: random seed, where the spec names none')
    imp.set_defaults(run=_cmd_import)

    ins = sub.add_parser('inspect', help='frames, fps, duration, foot contact and skating')
    ins.add_argument('motion', help=SPEC_HELP)
    ins.add_argument('--contact-height', type=float, default=0.03,
                     help='a foot box is in contact below this height (m)')
    ins.set_defaults(run=_cmd_inspect)

    pre = sub.add_parser('preview', help='render a stick-figure preview video (.mp4 / .avi)')
    pre.add_argument('motion', help=SPEC_HELP)
    pre.add_argument('-o', '--output', required=True, help='video file (.mp4 or .avi)')
    pre.add_argument('--size', type=int, default=480, help='frame height in pixels')
    pre.add_argument('--max-frames', type=int, default=0, help='0: all frames')
    pre.set_defaults(run=_cmd_preview)
    return p


def _cmd_import_folder(args: argparse.Namespace, cfg: mo.RetargetConfig) -> int:
    with ProgressBar(unit='files', label='import') as bar:
        report = import_folder(args.source, args.output, cfg,
                               progress=lambda i, n, name: bar.update(i, n, name))
        files = report.imported + len(report.skipped)
        bar.update(files, files)
    for path, reason in report.skipped:
        print(f'skipped {path}: {reason}', file=sys.stderr)
    counts = ', '.join(f'{k} {len(v)}' for k, v in report.splits.items())
    print(f'wrote {report.imported} motions to {args.output} ({report.reused} already there; '
          f'{len(report.skipped)} skipped); splits: {counts}; train with '
          f'motions: ["@{Path(args.output) / "train.txt"}"]')
    return 0 if report.imported else 2


@_user_errors('import')
def _cmd_import(args: argparse.Namespace) -> int:
    cfg = mo.RetargetConfig(joint_map=args.joint_map, units=args.units, up_axis=args.up,
                            height_scale=args.height_scale, ground=not args.no_ground,
                            ground_mode=args.ground, foot_skate=args.foot_skate)
    if Path(args.source).is_dir():
        return _cmd_import_folder(args, cfg)
    spec = args.source
    if args.format == 'procedural' and not is_procedural(spec):
        spec = f'procedural:{spec}'   # --format procedural walk
    if is_procedural(spec):
        m = load_motion(spec, args.height_scale, procedural=mo.ProceduralConfig(
            duration=args.duration, fps=args.fps or 30.0, seed=args.seed))
    else:
        m = load_motion(spec, args.height_scale, retarget=cfg, fmt=args.format)
        if args.fps:
            m = mo.resample(m, args.fps)
    out = mo.save(m, args.output)
    print(f'wrote {out}: {m.num_frames} frames at {m.fps:g} fps ({m.duration:.2f} s)')
    return 0


@_user_errors('inspect')
def _cmd_inspect(args: argparse.Namespace) -> int:
    m = load_one(args.motion)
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
    b = balance_stats(m)
    print(f'balance: centre of mass outside the feet in {100 * b.com_outside_fraction:.0f}% of '
          f'the supported frames (median {b.com_outside_median_mm:.0f} mm out); the higher '
          f'foot in double stance {b.stance_float_median_mm:.1f} mm above the floor (median)')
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


@_user_errors('preview')
def _cmd_preview(args: argparse.Namespace) -> int:
    from simxr_sim.core.render import check_video_path, write_video

    out = check_video_path(args.output)   # before any work
    if args.size < 16:
        raise SimError(f'--size {args.size} is too small; give at least 16 pixels')
    m = load_one(args.motion)
    video = write_video(render_stick_frames(m, args.size, args.max_frames), out, m.fps,
                        bgr=True)
    print(f'wrote {video.path}: {video.frames} frames')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``simxr motion ...`` standalone; errors print one line and return 2."""
    parser = argparse.ArgumentParser(prog='simxr')
    register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    return int(args.run(args))


if __name__ == '__main__':
    sys.exit(main())
