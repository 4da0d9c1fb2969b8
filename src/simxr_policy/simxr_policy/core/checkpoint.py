"""
The imitator checkpoint format: one safetensors file (+ a JSON copy of its metadata).

``<name>.safetensors`` holds tensors only (loaded without pickle):

- ``model/<name>``: the ActorCritic state dict, including the observation normalizer's
  running ``obs_norm.mean`` / ``obs_norm.var`` / ``obs_norm.count`` (float64);
- ``optim/<param index>/<exp_avg|exp_avg_sq|step>``: Adam's state (training runs);
- ``rng/torch``: torch's CPU generator state (uint8).

Its header metadata (``dict[str, str]``) has ``format`` = ``simxr-imitator``,
``code_version`` (``CODE_VERSION``: bumped when the observation layout, the action
parametrization or this format changes) and ``meta``: a JSON object with the full training
config, ``humanoid_fingerprint`` (``simxr_sim`` model hash), ``motion_fingerprint`` (hash of
the training references), ``metrics``, ``git_revision``, ``iteration``, ``global_ticks``,
the numpy generator state, the hard-negative sampler state and ``tensor_sha256`` (a hash of
every tensor's bytes, checked on load: a flipped byte is refused, not silently used).
``<name>.json`` is the same ``meta`` for people to read; the safetensors header is the
authority.

Both files are written atomically (a temporary file in the same folder, fsync,
``os.replace``), so a run killed mid-write leaves the previous checkpoint intact.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
import subprocess
import tempfile
from typing import Any

import numpy as np
from safetensors import SafetensorError
from safetensors.torch import load as st_load, save as st_save
from simxr_policy.errors import CheckpointError
from simxr_sim.core.reference import MotionLibrary
import torch

FORMAT = 'simxr-imitator'
CODE_VERSION = '1'


def motion_fingerprint(library: MotionLibrary) -> str:
    """16-hex-digit hash of the motion names and their reference arrays."""
    h = hashlib.sha256()
    for name, track in library.items().items():
        h.update(name.encode())
        h.update(f'{track.fps:.6f}'.encode())
        h.update(np.ascontiguousarray(track.hinge_pos, dtype=np.float64).tobytes())
        h.update(np.ascontiguousarray(track.body_pos, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def git_revision() -> str:
    """``git describe``-like revision of this source tree (``+dirty`` if modified)."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=here, capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'],
                               cwd=here, capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    return rev + ('+dirty' if dirty.strip() else '')


def _tensor_hash(tensors: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for name in sorted(tensors):
        t = tensors[name].contiguous()
        h.update(name.encode())
        h.update(str(t.dtype).encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b'')
    return h.hexdigest()


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder + ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'wb') as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def optimizer_tensors(optimizer: torch.optim.Optimizer) -> dict[str, torch.Tensor]:
    """Adam-style per-parameter state as flat named tensors."""
    out = {}
    for i, state in optimizer.state_dict()['state'].items():
        for key, value in state.items():
            out[f'optim/{i}/{key}'] = torch.as_tensor(value).detach().cpu().clone()
    return out


def load_optimizer_tensors(optimizer: torch.optim.Optimizer,
                           tensors: dict[str, torch.Tensor]) -> None:
    """Restore ``optimizer_tensors`` into ``optimizer`` (same parameter order)."""
    state_dict = optimizer.state_dict()
    state: dict[int, dict[str, torch.Tensor]] = {}
    for name, value in tensors.items():
        if name.startswith('optim/'):
            _, index, key = name.split('/', 2)
            state.setdefault(int(index), {})[key] = value
    state_dict['state'] = state
    optimizer.load_state_dict(state_dict)


def save(path: str | Path, model: torch.nn.Module, meta: dict[str, Any],
         optimizer: torch.optim.Optimizer | None = None,
         torch_rng: torch.Tensor | None = None) -> Path:
    """Write a checkpoint (see the module docstring); return its path."""
    path = Path(path)
    tensors = {f'model/{k}': v.detach().cpu().clone().contiguous()
               for k, v in model.state_dict().items()}
    if optimizer is not None:
        tensors.update(optimizer_tensors(optimizer))
    if torch_rng is not None:
        tensors['rng/torch'] = torch_rng.clone()
    return _write(path, tensors, meta)


def update_meta(src: str | Path, changes: dict[str, Any], dst: str | Path | None = None) -> Path:
    """
    Write ``src`` with ``changes`` merged into its metadata to ``dst`` (default: in place).

    The tensors are the same bytes (their hash is checked on the way in and kept), so a
    shipped checkpoint can be renamed, or told the new name of its teacher, without retraining.
    """
    state = load(src)
    return _write(Path(dst or src), state.tensors, {**state.meta, **changes})


def _write(path: Path, tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> Path:
    meta = dict(meta, tensor_sha256=_tensor_hash(tensors))
    header = {'format': FORMAT, 'code_version': CODE_VERSION, 'meta': json.dumps(meta)}
    atomic_write(path, st_save(tensors, metadata=header))
    atomic_write(path.with_suffix('.json'), json.dumps(meta, indent=2, default=str).encode())
    return path


class Checkpoint:
    """A loaded checkpoint: ``meta`` (dict) and ``tensors`` by name."""

    def __init__(self, path: Path, meta: dict[str, Any], tensors: dict[str, torch.Tensor]):
        """Hold what ``load`` read."""
        self.path, self.meta, self.tensors = path, meta, tensors

    def model_state(self) -> dict[str, torch.Tensor]:
        """Return the model's state dict."""
        return {k[len('model/'):]: v for k, v in self.tensors.items() if k.startswith('model/')}

    def check_humanoid(self, humanoid_fingerprint: str) -> None:
        """Raise CheckpointError unless the checkpoint was trained on this humanoid."""
        trained = self.meta.get('humanoid_fingerprint')
        if trained != humanoid_fingerprint:
            raise CheckpointError(
                f'checkpoint {self.path} was trained on humanoid {trained}, this humanoid is '
                f'{humanoid_fingerprint} (different HumanoidConfig, model tables or MuJoCo '
                'version); use the humanoid settings stored in its config or retrain')

    def check_motions(self, motion_fp: str) -> None:
        """Raise CheckpointError unless the training motion set matches (for resuming)."""
        trained = self.meta.get('motion_fingerprint')
        if trained != motion_fp:
            raise CheckpointError(
                f'checkpoint {self.path} was trained on motion set {trained}, this run has '
                f'{motion_fp}; resume with the same motions or start a new run folder')


def load(path: str | Path) -> Checkpoint:
    """Read and verify a checkpoint; raise CheckpointError on any defect."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f'checkpoint {path} does not exist; train one with '
                              '"simxr train imitator" or pass the path of a .safetensors file')
    data = path.read_bytes()
    try:
        tensors = st_load(data)
        header_len = int.from_bytes(data[:8], 'little')
        header = json.loads(data[8:8 + header_len]).get('__metadata__') or {}
    except (SafetensorError, ValueError, UnicodeDecodeError) as exc:
        raise CheckpointError(f'checkpoint {path} is corrupt or not a safetensors file '
                              f'({exc}); use another checkpoint or retrain') from None
    if header.get('format') != FORMAT:
        raise CheckpointError(f'{path} is not a SimXR imitator checkpoint (format '
                              f'{header.get("format")!r}, expected {FORMAT!r})')
    if header.get('code_version') != CODE_VERSION:
        raise CheckpointError(
            f'checkpoint {path} has code version {header.get("code_version")!r}, this code '
            f'reads version {CODE_VERSION!r} (the observation layout, action '
            'parametrization or format changed); retrain or check out the matching code')
    try:
        meta = json.loads(header['meta'])
    except (KeyError, ValueError):
        raise CheckpointError(f'checkpoint {path} has no readable metadata; it is corrupt')
    if _tensor_hash(tensors) != meta.get('tensor_sha256'):
        raise CheckpointError(f'checkpoint {path} is corrupt: its tensors do not match the '
                              'stored hash; use another checkpoint or retrain')
    return Checkpoint(path, meta, tensors)
