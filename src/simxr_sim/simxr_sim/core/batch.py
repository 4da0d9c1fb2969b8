"""
N humanoids stepped together for training, on worker processes over shared memory.

Measured on the 2-core dev machine (64 envs, 8 substeps per tick, step + read_state,
medians of 7 interleaved runs, env-ticks/s): serial 1448, a 2-thread pool over separate
MjData 1704 (1.18x; ``mj_step`` releases the GIL, but about 100 us per env tick of NumPy
bookkeeping and state reading does not), 2 processes with pickled pipes 1949 (1.35x). So the
environments live in ``num_workers`` processes, one contiguous chunk each; targets, flags
and state arrays pass through one shared-memory block and the pipes carry only commands
(bench/bench_physics.py: 1.26-1.80x serial on this noisy host).
With ``num_workers=1`` everything runs in this process (no start-up cost; used by tests).

Each environment is a ``Physics`` with its own MjData; results are bitwise equal to stepping
the same environments one by one. Workers start with ``spawn`` (safe after ``rclpy.init``)
and need about a second each to import MuJoCo.
"""

from __future__ import annotations

import multiprocessing as mp
from multiprocessing.connection import Connection
from multiprocessing.shared_memory import SharedMemory
import os
import weakref

import numpy as np

from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.humanoid.model import build_model, HumanoidConfig
from simxr_sim.core.physics import Physics
from simxr_sim.errors import ConfigError, ResetError, SimError, TargetError

_STATE_SHAPES = {
    'time': (), 'body_pos': (smpl.NUM_BODIES, 3), 'body_quat': (smpl.NUM_BODIES, 4),
    'body_lin_vel': (smpl.NUM_BODIES, 3), 'body_ang_vel': (smpl.NUM_BODIES, 3),
    'joint_pos': (smpl.NUM_DOF,), 'joint_vel': (smpl.NUM_DOF,),
    'floor_contact': (smpl.NUM_BODIES,), 'joint_torque': (smpl.NUM_DOF,),
}
_SHAPES = {**_STATE_SHAPES, 'targets': (smpl.NUM_DOF,), 'diverged': ()}


def _views(buffer: memoryview, num_envs: int) -> dict[str, np.ndarray]:
    """Float64 arrays (num_envs, *shape) laid out back to back in ``buffer``."""
    out, offset = {}, 0
    for name, shape in _SHAPES.items():
        full = (num_envs, *shape)
        out[name] = np.ndarray(full, dtype=np.float64, buffer=buffer, offset=offset)
        offset += 8 * int(np.prod(full))
    return out


def _nbytes(num_envs: int) -> int:
    return sum(8 * num_envs * int(np.prod(s)) for s in _SHAPES.values())


class _EnvGroup:
    """The environments ``env_ids`` of a batch, reading and writing the batch arrays."""

    def __init__(self, config: HumanoidConfig, env_ids: range,
                 arrays: dict[str, np.ndarray]) -> None:
        model = build_model(config)
        self.env_ids, self.arrays = env_ids, arrays
        self.envs = {i: Physics(config, model=model) for i in env_ids}
        for i in env_ids:
            self._write_state(i)

    def _write_state(self, i: int) -> None:
        state = self.envs[i].read_state()
        for name in _STATE_SHAPES:
            self.arrays[name][i] = getattr(state, name)

    def step(self) -> dict[int, str]:
        reasons = {}
        for i in self.env_ids:
            result = self.envs[i].step(self.arrays['targets'][i])
            self.arrays['diverged'][i] = result.diverged
            if result.diverged:
                reasons[i] = result.reason
            self._write_state(i)
        return reasons

    def reset(self, ids: list[int], parts: list[list[np.ndarray | None]]) -> dict[int, str]:
        for i, args in zip(ids, parts):
            self.envs[i].reset(*args)
            self.arrays['diverged'][i] = 0.0
            self._write_state(i)
        return {}


def _worker(conn: Connection, shm_name: str, num_envs: int, config: HumanoidConfig,
            env_ids: range) -> None:
    """Process entry point: serve 'step' / 'reset' / 'close' commands for one group."""
    shm = SharedMemory(name=shm_name)
    group = _EnvGroup(config, env_ids, _views(shm.buf, num_envs))
    conn.send(None)
    while True:
        cmd, arg = conn.recv()
        if cmd == 'close':
            break
        try:
            conn.send(group.step() if cmd == 'step' else group.reset(*arg))
        except SimError as exc:
            conn.send(exc)
    del group  # drop the views into the block before closing it
    shm.close()


def _shutdown(conns: list[Connection], procs: list, shm: SharedMemory | None) -> None:
    for conn in conns:
        try:
            conn.send(('close', None))
        except (BrokenPipeError, OSError):
            pass
    for proc in procs:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
    if shm is not None:
        shm.close()
        shm.unlink()


class BatchPhysics:
    """``num_envs`` independent humanoids with batched targets and state arrays."""

    def __init__(self, num_envs: int, config: HumanoidConfig = HumanoidConfig(),
                 num_workers: int | None = None) -> None:
        """Start the environments; ``num_workers`` defaults to the CPU count (1 = in-process)."""
        workers = (os.cpu_count() or 1) if num_workers is None else num_workers
        if num_envs < 1 or workers < 1:
            raise ConfigError(f'num_envs = {num_envs} and num_workers = {num_workers} must be '
                              'at least 1')
        self.config, self.num_envs = config, num_envs
        workers = min(workers, num_envs)
        bounds = np.linspace(0, num_envs, workers + 1).round().astype(int)
        chunks = [range(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
        self._chunks = chunks
        self._conns: list[Connection] = []
        self._procs: list = []
        self._local: _EnvGroup | None = None
        self.last_reasons: dict[int, str] = {}
        if workers == 1:
            self._shm = None
            self._arrays = _views(memoryview(bytearray(_nbytes(num_envs))), num_envs)
            self._local = _EnvGroup(config, chunks[0], self._arrays)
        else:
            self._shm = SharedMemory(create=True, size=_nbytes(num_envs))
            self._arrays = _views(self._shm.buf, num_envs)
            ctx = mp.get_context('spawn')
            for chunk in chunks:
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_worker, daemon=True,
                                   args=(child, self._shm.name, num_envs, config, chunk))
                proc.start()
                self._conns.append(parent)
                self._procs.append(proc)
            self._finalizer = weakref.finalize(self, _shutdown, self._conns, self._procs,
                                               self._shm)
            self._gather()

    def close(self) -> None:
        """Stop the worker processes and free the shared memory (idempotent)."""
        if self._local is None and self._finalizer.alive:
            self._arrays = {}
            self._finalizer()

    def __enter__(self) -> 'BatchPhysics':
        """Use as a context manager that closes the workers."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the workers."""
        self.close()

    def reset(self, env_ids: np.ndarray, root_pos: np.ndarray | None = None,
              root_quat: np.ndarray | None = None, joint_pos: np.ndarray | None = None,
              root_lin_vel: np.ndarray | None = None, root_ang_vel: np.ndarray | None = None,
              joint_vel: np.ndarray | None = None) -> None:
        """
        Reset the environments ``env_ids`` (K,); each given array has a leading K axis.

        Raises ResetError on bad ids or values (environments before the bad one may already
        be reset).
        """
        ids = [int(i) for i in np.asarray(env_ids).reshape(-1)]
        if any(not 0 <= i < self.num_envs for i in ids):
            raise ResetError(f'env_ids {ids} must lie in [0, {self.num_envs})')
        parts = (root_pos, root_quat, joint_pos, root_lin_vel, root_ang_vel, joint_vel)
        for p in parts:
            if p is not None and len(p) != len(ids):
                raise ResetError(f'reset arrays need a leading axis of len(env_ids) = {len(ids)}')
        args = [[None if p is None else p[k] for p in parts] for k in range(len(ids))]
        if self._local is not None:
            self._local.reset(ids, args)
            return
        for conn, chunk in zip(self._conns, self._chunks):
            mine = [k for k, i in enumerate(ids) if i in chunk]
            conn.send(('reset', ([ids[k] for k in mine], [args[k] for k in mine])))
        self._gather()

    def step(self, targets: np.ndarray) -> np.ndarray:
        """
        Run one control tick for all environments; return the (N,) diverged flags.

        ``last_reasons`` maps the diverged environments to their reasons afterwards.
        """
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (self.num_envs, smpl.NUM_DOF):
            raise TargetError(f'targets must have shape ({self.num_envs}, {smpl.NUM_DOF}), '
                              f'got {targets.shape}')
        self._arrays['targets'][:] = targets
        if self._local is not None:
            self.last_reasons = self._local.step()
        else:
            for conn in self._conns:
                conn.send(('step', None))
            self.last_reasons = self._gather()
        return self._arrays['diverged'] > 0.5

    def read_state(self) -> HumanoidStateArrays:
        """Stacked states (copies): every field gains a leading (N,) axis (``time`` too)."""
        fields = {name: self._arrays[name].copy() for name in _STATE_SHAPES}
        fields['floor_contact'] = fields['floor_contact'] > 0.5
        return HumanoidStateArrays(**fields)

    def _gather(self) -> dict[int, str]:
        reasons, error = {}, None
        for conn in self._conns:
            reply = conn.recv()
            if isinstance(reply, Exception):
                error = reply
            elif reply:
                reasons.update(reply)
        if error is not None:
            raise error
        return reasons
