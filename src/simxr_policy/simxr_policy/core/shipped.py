"""Where the imitator shipped with the repository lives (installed share/ or the source tree)."""

from __future__ import annotations

from pathlib import Path

from simxr_policy.errors import CheckpointError

SHIPPED_CHECKPOINT = 'imitator_bandai.safetensors'
_SOURCE_DIR = Path(__file__).resolve().parents[2] / 'checkpoints'


def shipped_checkpoint(filename: str = SHIPPED_CHECKPOINT) -> Path:
    """
    Return the path of a shipped checkpoint (default: the imitator).

    The installed copy (``share/simxr_policy/checkpoints``) comes first; the source tree's
    ``src/simxr_policy/checkpoints`` serves a workspace built before the checkpoint was added.
    """
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('simxr_policy')) / 'checkpoints')
    except (ImportError, LookupError, ValueError):
        pass
    candidates.append(_SOURCE_DIR)
    for folder in candidates:
        if (folder / filename).is_file():
            return folder / filename
    raise CheckpointError(f'the shipped checkpoint {filename} is in none of '
                          f'{[str(c) for c in candidates]}; pass a checkpoint path or train one '
                          'with "simxr train imitator"')


def resolve_imitator(name: str = '') -> Path:
    """
    Return the imitator a config or a student's metadata names.

    ``''`` is the shipped default; the file name of a shipped checkpoint (a student's
    ``teacher``, e.g. ``imitator_bandai_stage1.safetensors``, the teacher the shipped students
    were distilled from) is that file; anything else is a path.
    """
    if not name:
        return shipped_checkpoint()
    if Path(name).name == name:
        try:
            return shipped_checkpoint(name)
        except CheckpointError:
            pass
    return Path(name)
