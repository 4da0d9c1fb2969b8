"""
The ``simxr`` command line.

Subcommands come from the packages of the workspace: each registers a function
``register(subparsers)`` under the entry-point group ``simxr.commands`` in its setup.py, so a
package adds a subcommand without touching this file. ``simxr --help`` lists what is
installed.
"""

import argparse
from importlib.metadata import entry_points
import os
import sys
from typing import Optional, Sequence

ENTRY_POINT_GROUP = 'simxr.commands'


def build_parser() -> argparse.ArgumentParser:
    """Return the parser with every installed subcommand registered."""
    # MuJoCo picks its OpenGL backend at import; without a display, EGL (Mesa) works.
    os.environ.setdefault('MUJOCO_GL', 'egl')
    parser = argparse.ArgumentParser(
        prog='simxr', description='SimXR: a simulated avatar driven by XR headset sensors.')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for entry in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            register = entry.load()
        except ImportError as exc:  # one broken package must not take the others down
            print(f'simxr: subcommand {entry.name!r} ({entry.value}) is unavailable: {exc}',
                  file=sys.stderr)
            continue
        register(subparsers)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the subcommand named in ``argv``; return its exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
