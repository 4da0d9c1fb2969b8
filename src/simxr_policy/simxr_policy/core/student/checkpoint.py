"""Student checkpoints: the imitator's format (``core/checkpoint.py``) with a student's meta."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.student.networks import StudentNet
from simxr_sim.core.humanoid.model import fingerprint, HumanoidConfig
import torch

KIND = 'simxr_student'


def save_student(path: str | Path, net: StudentNet, rig: dict, humanoid: HumanoidConfig,
                 teacher: str, meta: dict[str, Any],
                 optimizer: torch.optim.Optimizer | None = None,
                 torch_rng: torch.Tensor | None = None) -> Path:
    """
    Write a student checkpoint atomically.

    It holds the network, rig (the mount and the views it was trained on), humanoid and
    teacher, plus ``meta`` (run state, figures, attribution).
    """
    full = {'kind': KIND, 'network': to_dict(net.config), 'rig': rig,
            'humanoid_fingerprint': fingerprint(humanoid), 'humanoid': to_dict(humanoid),
            'teacher': teacher, 'git_revision': ckpt.git_revision(), 'training_aids': 'none',
            **meta}
    return ckpt.save(path, net, full, optimizer, torch_rng)


def read_headset_checkpoint(path: str | Path, kind: str, what: str, remedy: str,
                            config_class: type) -> tuple[ckpt.Checkpoint, Any, Any]:
    """
    Read a headset-network checkpoint (a student's or KinPoly-v's) of ``kind``.

    Return (the checkpoint, its network config as ``config_class``, its rig); CheckpointError
    names ``what`` it is not and the ``remedy`` (how to get one).
    """
    from simxr_policy.core.config_io import from_dict
    from simxr_policy.errors import CheckpointError
    from simxr_sensors.core.rig_file import rig_from_dict
    state = ckpt.load(path)
    if state.meta.get('kind') != kind:
        raise CheckpointError(f'{path} is not a {what} checkpoint (kind '
                              f'{state.meta.get("kind")!r}); {remedy}')
    try:
        config = from_dict(config_class, state.meta['network'])
        rig = rig_from_dict(state.meta['rig'], f'{path} rig')
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f'checkpoint {path} has an unreadable config ({exc}); '
                              'retrain') from None
    return state, config, rig


def load_weights(net: torch.nn.Module, state: ckpt.Checkpoint, path: str | Path,
                 what: str) -> None:
    """Load the checkpoint's weights into ``net`` (float16 ones into float32 parameters)."""
    from simxr_policy.errors import CheckpointError
    try:
        net.load_state_dict(state.model_state())
    except RuntimeError as exc:
        raise CheckpointError(f'checkpoint {path} does not fit the {what} network '
                              f'({str(exc)[:160]}); retrain') from None


def is_student_checkpoint(path: str | Path) -> bool:
    """Whether ``path`` is a student checkpoint (its ``.json`` says ``kind: simxr_student``)."""
    import json
    meta = Path(path).with_suffix('.json')
    try:
        return json.loads(meta.read_text()).get('kind') == KIND
    except (OSError, ValueError, AttributeError):
        return False


def export_student(src: str | Path, dst: str | Path, extra_meta: dict[str, Any]) -> Path:
    """
    Write an inference-only copy of a student checkpoint.

    Float16 weights, no optimizer, RNG or sampler state; ``extra_meta`` adds attribution, the
    command and the figures.
    """
    from simxr_policy.core.student.policy import load_student
    policy = load_student(src)
    keep = {k: v for k, v in policy.meta.items()
            if k not in ('numpy_rng', 'sampler', 'tensor_sha256', 'kind', 'network', 'rig',
                         'humanoid_fingerprint', 'humanoid', 'teacher', 'git_revision',
                         'training_aids')}
    net = policy.net
    for param in net.parameters():   # weights in float16; the state statistics stay float64
        param.data = param.data.half()
    humanoid = HumanoidConfig(**policy.meta['humanoid'])
    return save_student(dst, net, policy.meta['rig'], humanoid, policy.meta['teacher'],
                        {**keep, **extra_meta, 'exported_from': str(src)})
