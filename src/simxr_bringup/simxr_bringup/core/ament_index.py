"""
Find installed packages, their share folders and executables (ament_index, no ROS import).

A prefix (the venv, a colcon install space, /opt/ros/jazzy) holds a package when it has the
marker ``share/ament_index/resource_index/packages/<package>``; prefixes are searched in
``AMENT_PREFIX_PATH`` order, as ament_index_python does. colcon's isolated install spaces
put each package in its own prefix.
"""

import os
from pathlib import Path
from typing import Optional

from simxr_bringup.errors import PackageNotFoundError


def package_prefix(package: str, prefixes: Optional[str] = None) -> Path:
    """Return the install prefix of ``package``."""
    search = (prefixes if prefixes is not None else os.environ.get('AMENT_PREFIX_PATH', ''))
    for prefix in filter(None, search.split(os.pathsep)):
        marker = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages'
        if (marker / package).exists():
            return Path(prefix)
    raise PackageNotFoundError(
        f'package {package!r} is not installed in any prefix of AMENT_PREFIX_PATH; build the '
        f'workspace (make setup) and source scripts/env.sh')


def package_share(package: str) -> Path:
    """Return ``<prefix>/share/<package>``."""
    return package_prefix(package) / 'share' / package


def executable_path(package: str, executable: str) -> Path:
    """Return the path of a node executable installed by ``package`` (``lib/<package>/``)."""
    path = package_prefix(package) / 'lib' / package / executable
    if not os.access(path, os.X_OK):
        available = sorted(p.name for p in path.parent.glob('*')) if path.parent.is_dir() else []
        raise PackageNotFoundError(
            f'{package} has no executable {executable!r}; it installs: '
            f'{", ".join(available) or "none"}')
    return path
