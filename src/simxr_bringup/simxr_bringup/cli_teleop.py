"""
``simxr teleop preview``: a video of the avatar driving the simulated robot, without ROS.

    simxr teleop preview [--motion procedural:wave:6] [--robot g1_23dof]
        [--avatar imitator|reference] [--seconds 6] [-o out/teleop/preview.mp4]

See ``core/teleop_preview.py``; ``simxr launch teleop_sim`` runs the same parts as nodes.
"""

import argparse
import sys

from simxr_bringup.core.teleop_preview import AVATARS, run_preview, TeleopPreviewConfig
from simxr_bringup.errors import BringupError
from simxr_policy.errors import PolicyError
from simxr_sim.errors import SimError
from simxr_teleop.errors import TeleopError


def run(args: argparse.Namespace) -> int:
    """Write the preview; return 0, or 2 on bad settings."""
    def progress(done: int, total: int) -> None:
        if done % 30 == 0 or done == total:
            print(f'  frame {done}/{total}', flush=True)
    try:
        config = TeleopPreviewConfig(motion=args.motion, robot=args.robot, avatar=args.avatar,
                                     checkpoint=args.checkpoint, seconds=args.seconds)
        result = run_preview(config, args.output, progress)
    except (BringupError, PolicyError, SimError, TeleopError) as exc:
        print(f'simxr teleop preview: {exc}', file=sys.stderr)
        return 2
    print(f'wrote {result.video}: {result.frames} frames; key points median '
          f'{result.key_point_mm_median:.0f} mm (p95 {result.key_point_mm_p95:.0f}); '
          f'{result.commands_sent} commands, largest joint speed '
          f'{100 * result.max_velocity_ratio:.0f}% of its rated velocity; interventions '
          f'{result.interventions or "none"}')
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``teleop preview`` to the simxr command line."""
    parser = subparsers.add_parser('teleop', help='teleoperation tools')
    sub = parser.add_subparsers(dest='teleop_command', required=True)
    preview = sub.add_parser('preview', help='video: the avatar drives the simulated robot')
    preview.add_argument('--motion', default='procedural:wave:6', help='reference motion spec')
    preview.add_argument('--robot', default='g1_23dof', help='robot description name or .yaml')
    preview.add_argument('--avatar', choices=AVATARS, default='imitator',
                         help='the simulated humanoid under the imitator, or the reference')
    preview.add_argument('--checkpoint', default='', help='imitator checkpoint (default: shipped)')
    preview.add_argument('--seconds', type=float, default=6.0)
    preview.add_argument('-o', '--output', default='out/teleop/preview.mp4')
    preview.set_defaults(run=run)
