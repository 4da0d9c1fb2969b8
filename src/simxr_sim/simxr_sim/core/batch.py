"""
N humanoids stepped together for training, in C on MuJoCo's batch thread pool.

One ``mujoco.batch.Batch`` (MuJoCo >= 4) holds every environment as a state row with its
own MjData (``persistent``); a control tick writes all targets at once and runs
``substeps`` physics steps of every environment on ``num_workers`` threads (the caller's
included) in one call that releases the GIL, then computes the position and velocity
stages at the new state, exactly like ``Physics.step`` (``mj_step2`` + ``mj_step(n - 1)``
+ ``mj_step1``). Reading the state is a handful of NumPy gathers over the whole batch; the
floor contacts come from the model's per-body contact sensors. Results are bitwise equal
to stepping the same environments one by one with ``Physics`` at any thread count
(tested), so runs stay deterministic.

Measured on the 2-core dev machine beside a training run and other jobs (load 5-30, so
only ratios mean something; bench/bench_env_throughput.py throughput, the training rollout
loop with the policy, 8 substeps, old and new interleaved in one run): the median tick is
1.46-1.95x shorter than with the former design (one worker process per core, targets and
state in shared memory, commands through pipes) at 64 envs in three runs and 1.71x at 128
envs, and the p99 tick 0.3-0.8 s against 7-10 s (a descheduled worker stalls every tick).

Divergence is handled as in ``Physics`` (see its module docstring), per environment and
vectorised: non-finite targets, MuJoCo's bad-state warnings (it resets that MjData itself),
NaN/Inf in qpos/qacc or any speed above ``divergence_speed_limit`` flag the environment
and put it back to its last good tick's state with zero velocities.
"""

from __future__ import annotations

import os

import mujoco
from mujoco import batch as mjbatch
import numpy as np

from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import (HumanoidAccessor, HumanoidStateArrays,
                                               origin_velocities)
from simxr_sim.core.humanoid.model import build_model, floor_sensor_name, HumanoidConfig
from simxr_sim.errors import ConfigError, DivergenceError, ResetError, TargetError

_BAD_STATE_WARNINGS = np.array([
    mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL,
], dtype=int)
_NUMBER = 1  # mjWarningStat is (lastinfo, number)
_RESET_PARTS = (('root_pos', 3), ('root_quat', 4), ('joint_pos', smpl.NUM_DOF),
                ('root_lin_vel', 3), ('root_ang_vel', 3), ('joint_vel', smpl.NUM_DOF))


class BatchPhysics:
    """``num_envs`` independent humanoids with batched targets and state arrays."""

    def __init__(self, num_envs: int, config: HumanoidConfig = HumanoidConfig(),
                 num_workers: int | None = None) -> None:
        """Build the batch; ``num_workers`` threads (default: the CPU count; 1: no pool)."""
        workers = (os.cpu_count() or 1) if num_workers is None else num_workers
        if num_envs < 1 or workers < 1:
            raise ConfigError(f'num_envs = {num_envs} and num_workers = {num_workers} must be '
                              'at least 1')
        self.config, self.num_envs = config, num_envs
        self.model = build_model(config)
        self._batch: mjbatch.Batch | None = mjbatch.Batch(
            self.model, num_envs, nthread=min(workers, num_envs), persistent=True)
        self._named = HumanoidAccessor(self.model, mujoco.MjData(self.model))
        b = self._batch
        self._qpos, self._qvel, self._ctrl = b.bind('qpos'), b.bind('qvel'), b.bind('ctrl')
        self._warmstart, self._time = b.bind('qacc_warmstart'), b.bind('time')
        self._out = {name: b.bind(name) for name in
                     ('xpos', 'xquat', 'xmat', 'cvel', 'subtree_com', 'actuator_force',
                      'qacc', 'sensordata')}
        self._floor_adr = np.array([self.model.sensor(floor_sensor_name(n)).adr[0]
                                    for n in smpl.BODY_NAMES])
        self._good = np.zeros_like(b.state)
        # The state row of mj_resetData: writing it is a reset without clearing a whole MjData
        # (mjb_reset's cost); derived fields follow from the forward pass after the writes.
        b.reset(np.arange(1), stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._default_row = b.state[0].copy()
        #: divergences per environment since construction
        self.divergence_count = np.zeros(num_envs, dtype=np.int64)
        self.last_reasons: dict[int, str] = {}
        self.reset(np.arange(num_envs))

    def close(self) -> None:
        """Free the batch and its threads (idempotent)."""
        self._qpos = self._qvel = self._ctrl = self._warmstart = self._time = None
        self._out = {}
        self._batch = None

    def __enter__(self) -> 'BatchPhysics':
        """Use as a context manager that frees the batch."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Free the batch."""
        self.close()

    def reset(self, env_ids: np.ndarray, root_pos: np.ndarray | None = None,
              root_quat: np.ndarray | None = None, joint_pos: np.ndarray | None = None,
              root_lin_vel: np.ndarray | None = None, root_ang_vel: np.ndarray | None = None,
              joint_vel: np.ndarray | None = None) -> None:
        """
        Reset the environments ``env_ids`` (K,); each given array has a leading K axis.

        Same pose, velocities and targets as ``Physics.reset`` (omitted parts: the rest
        pose, at rest). Raises ResetError on bad ids or values; then nothing is reset.
        """
        ids = np.asarray(env_ids, dtype=np.int64).reshape(-1)
        if ids.size == 0:
            return
        if ids.min() < 0 or ids.max() >= self.num_envs or np.unique(ids).size != ids.size:
            raise ResetError(f'env_ids {ids.tolist()} must be distinct and lie in '
                             f'[0, {self.num_envs})')
        order = np.argsort(ids)
        values = (root_pos, root_quat, joint_pos, root_lin_vel, root_ang_vel, joint_vel)
        given = dict(zip([name for name, _ in _RESET_PARTS], values))
        parts = {name: self._reset_part(name, given[name], size, len(ids))[order]
                 for name, size in _RESET_PARTS}
        if (np.linalg.norm(parts['root_quat'], axis=-1) < 1e-9).any():
            raise ResetError('root_quat has zero norm; pass a unit quaternion (w, x, y, z)')
        ids = ids[order]
        b = self._batch
        b.state[ids] = self._default_row
        qpos, qvel = self._named.state_rows(**parts)
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        self._ctrl[np.ix_(ids, self._named.actuator_ids)] = parts['joint_pos']
        b.forward(ids)
        self._good[ids] = b.state[ids]

    def _reset_part(self, name: str, value: np.ndarray | None, size: int,
                    count: int) -> np.ndarray:
        """Return a reset array (count, size): checked, or the rest pose's value."""
        if value is None:
            default = np.zeros(size)
            if name == 'root_pos':
                default[2] = self.config.height_scale * smpl.REST_PELVIS_HEIGHT
            elif name == 'root_quat':
                default[0] = 1.0
            return np.tile(default, (count, 1))
        out = np.asarray(value, dtype=np.float64)
        if out.shape != (count, size):
            raise ResetError(f'{name} must have shape ({count}, {size}) for {count} env_ids, '
                             f'got {out.shape}')
        if not np.isfinite(out).all():
            raise ResetError(f'{name} has NaN or Inf entries; pass finite values')
        return out

    def step(self, targets: np.ndarray, env_ids: np.ndarray | None = None) -> np.ndarray:
        """
        Run one control tick for all environments; return the (N,) diverged flags.

        With ``env_ids`` only those environments tick (the others' rows of ``targets`` are
        ignored and their state stays); each one's tick is the same either way.
        ``last_reasons`` maps the diverged environments to their reasons afterwards.
        Targets beyond a joint's range are clamped to it (``ctrlrange``).
        """
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (self.num_envs, smpl.NUM_DOF):
            raise TargetError(f'targets must have shape ({self.num_envs}, {smpl.NUM_DOF}), '
                              f'got {targets.shape}')
        ticking = np.ones(self.num_envs, dtype=bool)
        if env_ids is not None:
            ticking[:] = False
            ticking[np.asarray(env_ids, dtype=np.int64)] = True
        b = self._batch
        reasons: dict[int, str] = {}
        finite = np.isfinite(targets).all(axis=1)
        for i in np.flatnonzero(ticking & ~finite):
            reasons[int(i)] = 'non-finite PD targets'
        run = np.flatnonzero(ticking & finite)
        warnings = b.warning[:, _BAD_STATE_WARNINGS, _NUMBER].copy()
        self._ctrl[np.ix_(run, self._named.actuator_ids)] = targets[run]
        try:
            if len(run):
                b.step(None if len(run) == self.num_envs else run,
                       nstep=self.config.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        except mjbatch.SimulationError as exc:  # those kept their state before the call
            for i in exc.ids:
                reasons[int(i)] = f'MuJoCo error: {b.error(int(i))}'
        reasons.update(self._check(run, warnings))
        bad = np.zeros(self.num_envs, dtype=bool)
        bad[list(reasons)] = True
        self._good[~bad] = b.state[~bad]
        if bad.any():
            self._restore(np.flatnonzero(bad))
        self.last_reasons = reasons
        if reasons and self.config.raise_on_divergence:
            i = min(reasons)
            raise DivergenceError(
                f'simulation {i} diverged at t = {self._time[i]:.4f} s: {reasons[i]}; the '
                'state was restored. Lower physics_dt or the gains, or set '
                'raise_on_divergence=False to get a flag instead')
        return bad

    def _check(self, run: np.ndarray, warnings_before: np.ndarray) -> dict[int, str]:
        """Reasons of the environments ``run`` that diverged in the last tick."""
        b, limit = self._batch, self.config.divergence_speed_limit
        warned = (b.warning[:, _BAD_STATE_WARNINGS, _NUMBER] != warnings_before).any(axis=1)
        # A sum is finite only if every entry is (and nothing is absurdly large).
        nonfinite = ~(np.isfinite(self._qpos.sum(axis=1)) &
                      np.isfinite(self._out['qacc'].sum(axis=1)))
        speed = np.abs(self._qvel).max(axis=1)
        fast = ~(speed <= limit)
        reasons = {}
        for i in run[(warned | nonfinite | fast)[run]]:
            if warned[i]:
                reasons[int(i)] = ('MuJoCo reported a bad qpos/qvel/qacc/ctrl (it reset the '
                                   'data itself)')
            elif nonfinite[i]:
                reasons[int(i)] = 'NaN or Inf in qpos/qacc'
            else:
                reasons[int(i)] = (f'|qvel| = {speed[i]:.3g} above divergence_speed_limit '
                                   f'{limit:g} (or NaN)')
        return reasons

    def snapshot(self, env_id: int) -> np.ndarray:
        """
        Return a copy of one environment's whole state, for :meth:`restore`.

        The copy holds the integration state and the solver's warm start: the same targets
        from a restored snapshot give the same ticks, bit for bit (tested).
        """
        return np.concatenate([self._batch.state[env_id], self._warmstart[env_id]])

    def restore(self, env_ids: np.ndarray, snapshot: np.ndarray) -> None:
        """Put the environments ``env_ids`` into the state of ``snapshot``."""
        ids = np.asarray(env_ids, dtype=np.int64).reshape(-1)
        b, width = self._batch, self._batch.state.shape[1]
        if snapshot.shape != (width + self._warmstart.shape[1],):
            raise ResetError(f'a snapshot of this batch has {width + self._warmstart.shape[1]} '
                             f'values, got shape {snapshot.shape}; take it with snapshot()')
        b.state[ids] = snapshot[:width]
        self._warmstart[ids] = snapshot[width:]
        b.forward(ids)
        self._good[ids] = b.state[ids]

    def _restore(self, ids: np.ndarray) -> None:
        """Put ``ids`` back to their last good state with zero velocities."""
        b = self._batch
        self.divergence_count[ids] += 1
        b.state[ids] = self._good[ids]
        self._qvel[ids] = 0.0
        self._warmstart[ids] = 0.0
        b.forward(ids)
        self._good[ids] = b.state[ids]

    def read_state(self) -> HumanoidStateArrays:
        """Stacked states (copies): every field gains a leading (N,) axis (``time`` too)."""
        n, out = self._named, self._out
        xpos = out['xpos'][:, n.body_ids]
        lin, ang = origin_velocities(out['cvel'][:, n.body_ids], xpos,
                                     out['subtree_com'][:, n.com_ids])
        return HumanoidStateArrays(
            time=self._time.copy(), body_pos=xpos, body_quat=out['xquat'][:, n.body_ids],
            body_lin_vel=lin, body_ang_vel=ang, joint_pos=self._qpos[:, n.hinge_qpos_adr],
            joint_vel=self._qvel[:, n.hinge_dof_adr],
            floor_contact=out['sensordata'][:, self._floor_adr] > 0.0,
            joint_torque=out['actuator_force'][:, n.actuator_ids],
            body_mat=out['xmat'][:, n.body_ids].reshape(-1, smpl.NUM_BODIES, 3, 3))
