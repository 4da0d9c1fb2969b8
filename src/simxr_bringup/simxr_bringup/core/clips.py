"""The real motion clips shipped for the demo and the tests (``clips/README.md``)."""

from __future__ import annotations

from pathlib import Path

from simxr_bringup.errors import BringupError

#: The teleop graphs' default clip: the shipped imitator follows it to the end.
DEFAULT_CLIP = 'dataset-2_raise-up-both-hands_elderly_022'
#: The demo's default clip: a val clip (7.5 s) the shipped quest2 student keeps its head on
#: to the end (it does on 17 of the 37 rendered stance val clips; --clip picks others).
DEMO_CLIP = 'dataset-2_wave-right-hand_elderly_011'
_SOURCE_DIR = Path(__file__).resolve().parents[2] / 'clips'


def clips_dir() -> Path:
    """Return the installed ``share/simxr_bringup/clips`` (or the source tree's ``clips/``)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        folder = Path(get_package_share_directory('simxr_bringup')) / 'clips'
        if folder.is_dir():
            return folder
    except (ImportError, LookupError, ValueError):
        pass
    return _SOURCE_DIR


def _clip_dirs() -> list[Path]:
    """Return the installed clip folder, then the source tree's (clips added since a build)."""
    return [d for d in dict.fromkeys((clips_dir(), _SOURCE_DIR)) if d.is_dir()]


def shipped_clips() -> list[str]:
    """Names of the shipped clips."""
    return sorted({p.stem for d in _clip_dirs() for p in d.glob('*.npz')})


def resolve_clip(name_or_path: str) -> Path:
    """Return a shipped clip by name, or a project motion .npz by path."""
    path = Path(name_or_path)
    if path.suffix == '.npz' and path.is_file():
        return path
    for folder in _clip_dirs():
        shipped = folder / f'{name_or_path}.npz'
        if shipped.is_file():
            return shipped
    raise BringupError(f'clip {name_or_path!r} is neither a shipped clip ('
                       f'{", ".join(shipped_clips())}) nor a motion .npz file')
