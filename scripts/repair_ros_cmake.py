"""
Repair the stale include paths in the ROS 2 wheels' exported CMake files.

The ros-jazzy-* wheels were built in a manylinux container; their CMake exports name that
container's Python and numpy include folders (``/opt/python/cp311-cp311/...``), so configuring
any package against them fails with "Imported target ... includes non-existent path". This
rewrites those strings to this interpreter's folders. Idempotent: a second run changes nothing.

Usage: python scripts/repair_ros_cmake.py [PREFIX]   (PREFIX defaults to sys.prefix)
"""

from pathlib import Path
import re
import sys
import sysconfig

import numpy

# Include folders of the wheel builders' interpreters, as they appear in the exports.
_STALE_PYTHON_INCLUDE = re.compile(r'/opt/python/cp3\d+-cp3\d+t?/include/python3\.\d+t?')
_STALE_NUMPY_INCLUDE = re.compile(
    r'/opt/python/cp3\d+-cp3\d+t?/lib/python3\.\d+t?/site-packages/numpy/(?:_core|core)/include')


def repair(prefix: Path) -> int:
    """Rewrite stale include paths under ``prefix/share``; return the number of files changed."""
    python_include = sysconfig.get_paths()['include']
    numpy_include = numpy.get_include()
    changed = 0
    for cmake_file in sorted((prefix / 'share').glob('**/cmake/*.cmake')):
        text = cmake_file.read_text(encoding='utf-8', errors='surrogateescape')
        fixed = _STALE_NUMPY_INCLUDE.sub(numpy_include, text)
        fixed = _STALE_PYTHON_INCLUDE.sub(python_include, fixed)
        if fixed != text:
            cmake_file.write_text(fixed, encoding='utf-8', errors='surrogateescape')
            changed += 1
    return changed


def main() -> int:
    prefix = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(sys.prefix)
    if not (prefix / 'share').is_dir():
        print(f'repair_ros_cmake: {prefix}/share does not exist; is {prefix} the venv?',
              file=sys.stderr)
        return 2
    changed = repair(prefix)
    print(f'repair_ros_cmake: {changed} CMake file(s) rewritten under {prefix}/share')
    return 0


if __name__ == '__main__':
    sys.exit(main())
