"""
One simulated humanoid: reset, PD targets, one control tick, state, divergence recovery.

A control tick sets the position actuators' targets once and runs ``config.substeps``
physics steps. The tick is split as ``mj_step2`` + ``mj_step(n - 1)`` + ``mj_step1`` (the
dm_control pattern) so that positions, velocities and contacts read after the tick belong to
the *new* state, at the cost of exactly ``n`` steps.

Divergence (non-finite targets, NaN/Inf in qpos/qvel/qacc, MuJoCo's bad-state warnings, or
any speed above ``divergence_speed_limit``) never raises unless
``config.raise_on_divergence``: the tick returns ``StepResult(diverged=True, reason=...)``,
and the humanoid is put back to the last good tick's state *with zero velocities* (the
velocities are the usual culprit, so restoring them would diverge again). The caller should
end the episode (``Task`` reports ``TerminationReason.DIVERGED``) and reset.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import mujoco
import numpy as np

from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidAccessor, HumanoidStateArrays
from simxr_sim.core.humanoid.model import build_model, fingerprint, HumanoidConfig
from simxr_sim.errors import DivergenceError, ResetError, TargetError

_BAD_STATE_WARNINGS = np.array([
    mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL,
], dtype=int)
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True)
class StepResult:
    """Outcome of one control tick; ``reason`` is empty unless ``diverged``."""

    diverged: bool = False
    reason: str = ''


def _vector(name: str, value: np.ndarray | None, size: int, default: np.ndarray) -> np.ndarray:
    if value is None:
        return default
    out = np.asarray(value, dtype=np.float64)
    if out.shape != (size,):
        raise ResetError(f'{name} must have shape ({size},), got {out.shape}')
    if not np.isfinite(out).all():
        raise ResetError(f'{name} has NaN or Inf entries; pass finite values')
    return out


class Physics:
    """Owns one MjModel/MjData pair of the humanoid scene."""

    def __init__(self, config: HumanoidConfig = HumanoidConfig(),
                 model: mujoco.MjModel | None = None) -> None:
        """Build the model (or share ``model``, which must come from the same config)."""
        self.config = config
        self.model = build_model(config) if model is None else model
        self.data = mujoco.MjData(self.model)
        self.named = HumanoidAccessor(self.model, self.data)
        self.fingerprint = fingerprint(config)
        self.divergence_count = 0
        self._good_state = np.zeros(mujoco.mj_stateSize(self.model, _STATE_SPEC))
        self.reset()

    @property
    def time(self) -> float:
        """Return the simulated time in seconds."""
        return float(self.data.time)

    def reset(self, root_pos: np.ndarray | None = None, root_quat: np.ndarray | None = None,
              joint_pos: np.ndarray | None = None, root_lin_vel: np.ndarray | None = None,
              root_ang_vel: np.ndarray | None = None,
              joint_vel: np.ndarray | None = None) -> HumanoidStateArrays:
        """
        Put the humanoid in a pose with velocities; omitted parts take the rest pose.

        Units: m, wxyz, rad; velocities m/s and rad/s in world axes (hinges: rad/s). The PD
        targets are set to ``joint_pos`` so that a tick without new targets holds the pose.
        Raises ResetError on wrong shapes or non-finite values.
        """
        rest_root = np.array([0.0, 0.0, self.config.height_scale * smpl.REST_PELVIS_HEIGHT])
        zeros3, zeros_dof = np.zeros(3), np.zeros(smpl.NUM_DOF)
        root_pos = _vector('root_pos', root_pos, 3, rest_root)
        root_quat = _vector('root_quat', root_quat, 4, np.array([1.0, 0.0, 0.0, 0.0]))
        if np.linalg.norm(root_quat) < 1e-9:
            raise ResetError('root_quat has zero norm; pass a unit quaternion (w, x, y, z)')
        joint_pos = _vector('joint_pos', joint_pos, smpl.NUM_DOF, zeros_dof)
        root_lin_vel = _vector('root_lin_vel', root_lin_vel, 3, zeros3)
        root_ang_vel = _vector('root_ang_vel', root_ang_vel, 3, zeros3)
        joint_vel = _vector('joint_vel', joint_vel, smpl.NUM_DOF, zeros_dof)
        mujoco.mj_resetData(self.model, self.data)
        self.named.set_pose(root_pos, root_quat, joint_pos)
        self.named.set_velocity(root_lin_vel, root_ang_vel, joint_vel)
        self.named.set_targets(joint_pos)
        mujoco.mj_forward(self.model, self.data)
        self._save_good_state()
        return self.read_state()

    def step(self, targets: np.ndarray) -> StepResult:
        """
        Run one control tick towards PD targets (69,) in HINGE_NAMES order (rad).

        Targets beyond a joint's range are clamped to it. Raises TargetError on a wrong shape;
        see the module docstring for divergence.
        """
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (smpl.NUM_DOF,):
            raise TargetError(f'targets must have shape ({smpl.NUM_DOF},), got {targets.shape}')
        if not np.isfinite(targets).all():
            return self._diverged('non-finite PD targets')
        warnings = self._warning_counts()
        self.named.set_targets(targets)
        m, d = self.model, self.data
        mujoco.mj_step2(m, d)
        if self.config.substeps > 1:
            mujoco.mj_step(m, d, nstep=self.config.substeps - 1)
        mujoco.mj_step1(m, d)
        reason = self._check(warnings)
        if reason:
            return self._diverged(reason)
        self._save_good_state()
        return StepResult()

    def read_state(self) -> HumanoidStateArrays:
        """State after the last reset or tick, in SMPL order."""
        return self.named.read_state()

    # --- divergence -----------------------------------------------------------------------
    def _warning_counts(self) -> np.ndarray:
        return self.data.warning.number[_BAD_STATE_WARNINGS]

    def _check(self, warnings_before: np.ndarray) -> str:
        d = self.data
        if (self._warning_counts() != warnings_before).any():
            return 'MuJoCo reported a bad qpos/qvel/qacc/ctrl (it reset the data itself)'
        # A sum is finite only if every entry is (and nothing is absurdly large).
        if not (math.isfinite(d.qpos.sum()) and math.isfinite(d.qacc.sum())):
            return 'NaN or Inf in qpos/qacc'
        speed = float(np.abs(d.qvel).max())
        if not speed <= self.config.divergence_speed_limit:
            return (f'|qvel| = {speed:.3g} above divergence_speed_limit '
                    f'{self.config.divergence_speed_limit:g} (or NaN)')
        return ''

    def _save_good_state(self) -> None:
        mujoco.mj_getState(self.model, self.data, self._good_state, _STATE_SPEC)

    def _diverged(self, reason: str) -> StepResult:
        self.divergence_count += 1
        mujoco.mj_setState(self.model, self.data, self._good_state, _STATE_SPEC)
        self.data.qvel[:] = 0.0
        self.data.qacc_warmstart[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._save_good_state()
        if self.config.raise_on_divergence:
            raise DivergenceError(
                f'simulation diverged at t = {self.time:.4f} s: {reason}; the state was '
                'restored. Lower physics_dt or the gains, or set raise_on_divergence=False '
                'to get a flag instead')
        return StepResult(diverged=True, reason=reason)
