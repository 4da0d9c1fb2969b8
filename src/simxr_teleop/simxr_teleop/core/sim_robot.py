"""
The simulated robot: a description's MuJoCo model with its own joint PD controllers.

Stands in for the real robot and its ``joint_trajectory_controller``: it takes trajectories
(waypoints with times from their start), interpolates a setpoint between them, and tracks it
with per-joint PD control plus gravity compensation, torques clipped to each joint's effort
limit. The base (pelvis) is kinematic: fixed on a stand, or moved to a commanded pose, so the
robot needs no balance controller. Geoms do not collide.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import mujoco
import numpy as np

from simxr_teleop.core.robot import RobotDescription
from simxr_teleop.core.robot_model import build_model, joint_index, ModelOptions
from simxr_teleop.errors import TeleopError


@dataclass(frozen=True)
class SimRobotConfig:
    """Physics and controller settings of the simulated robot."""

    timestep: float = 0.002            # s (500 Hz physics and PD)
    gravity_compensation: bool = True  # add the model's gravity and Coriolis torques
    kp_scale: float = 1.0              # multiplies each joint's description kp
    kd_scale: float = 1.0


class SimRobot:
    """One simulated robot; ``step(duration)`` advances it, the setpoint interpolates."""

    def __init__(self, desc: RobotDescription, config: SimRobotConfig = SimRobotConfig(),
                 initial: Optional[np.ndarray] = None) -> None:
        self.desc = desc
        self.config = config
        self.model = build_model(desc, ModelOptions(base='mocap', actuators=True, floor=True,
                                                    timestep=config.timestep))
        self.data = mujoco.MjData(self.model)
        self.joints = joint_index(self.model, desc.joints)
        self.names = self.joints.names
        self.kp = self.joints.kp * config.kp_scale
        self.kd = self.joints.kd * config.kd_scale
        q0 = np.zeros(len(self.names)) if initial is None else np.asarray(initial, float)
        if q0.shape != (len(self.names),):
            raise TeleopError(f'the initial pose needs {len(self.names)} angles')
        self.data.qpos[self.joints.qpos] = q0
        mujoco.mj_forward(self.model, self.data)
        self.time = 0.0
        # Waypoints (absolute times, positions, velocities); the first is where it starts.
        self._times = np.array([0.0])
        self._pos = q0[None, :].copy()
        self._vel = np.zeros((1, len(self.names)))
        self.trajectories = 0

    # --- commands -------------------------------------------------------------------------
    def command(self, names: Sequence[str], times: Sequence[float],
                positions: Sequence[Sequence[float]],
                velocities: Optional[Sequence[Sequence[float]]] = None) -> None:
        """Replace the trajectory from now: waypoints at ``times`` s from now (increasing)."""
        index = {n: i for i, n in enumerate(names)}
        unknown = sorted(set(names) - set(self.names))
        if unknown:
            raise TeleopError(f'the trajectory names unknown joints {unknown[:3]}')
        times = np.asarray(times, dtype=float)
        if len(times) == 0 or np.any(np.diff(times) <= 0) or times[0] < 0:
            raise TeleopError('trajectory point times must be >= 0 and increasing')
        start_pos, start_vel = self.setpoint(self.time)
        pos = np.repeat(start_pos[None, :], len(times), axis=0)
        vel = np.zeros_like(pos)
        cols = [self.names.index(n) for n in names]
        pos[:, cols] = np.asarray(positions, dtype=float)[:, [index[n] for n in names]]
        if velocities is not None and len(velocities) == len(times):
            vel[:, cols] = np.asarray(velocities, dtype=float)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise TeleopError('the trajectory holds NaN or Inf values')
        if times[0] > 0:
            self._times = np.concatenate([[self.time], self.time + times])
            self._pos = np.vstack([start_pos, pos])
            self._vel = np.vstack([start_vel, vel])
        else:
            self._times, self._pos, self._vel = self.time + times, pos, vel
        self.trajectories += 1

    def setpoint(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the interpolated (linear) setpoint position and velocity at time ``t``."""
        times = self._times
        if t <= times[0]:
            return self._pos[0].copy(), np.zeros(len(self.names))
        if t >= times[-1]:
            return self._pos[-1].copy(), np.zeros(len(self.names))
        k = int(np.searchsorted(times, t)) - 1
        span = times[k + 1] - times[k]
        s = (t - times[k]) / span
        pos = (1 - s) * self._pos[k] + s * self._pos[k + 1]
        return pos, (self._pos[k + 1] - self._pos[k]) / span

    def set_base(self, pos: np.ndarray, quat_wxyz: np.ndarray) -> None:
        """Move the kinematic base (pelvis) to a pose."""
        self.data.mocap_pos[0] = pos
        self.data.mocap_quat[0] = quat_wxyz

    # --- physics --------------------------------------------------------------------------
    def step(self, duration: float) -> None:
        """Advance the physics by ``duration`` s under PD control of the setpoint."""
        m, d = self.model, self.data
        n = max(1, int(round(duration / m.opt.timestep)))
        qadr, dadr = self.joints.qpos, self.joints.dof
        for _ in range(n):
            q_des, v_des = self.setpoint(self.time)
            tau = self.kp * (q_des - d.qpos[qadr]) + self.kd * (v_des - d.qvel[dadr])
            if self.config.gravity_compensation:
                tau = tau + d.qfrc_bias[dadr]
            d.ctrl[:] = np.clip(tau, -self.joints.effort, self.joints.effort)
            mujoco.mj_step(m, d)
            self.time += m.opt.timestep

    @property
    def positions(self) -> np.ndarray:
        """Return the measured joint angles (rad), description order."""
        return self.data.qpos[self.joints.qpos].copy()

    @property
    def velocities(self) -> np.ndarray:
        """Return the measured joint speeds (rad/s)."""
        return self.data.qvel[self.joints.dof].copy()

    @property
    def efforts(self) -> np.ndarray:
        """Return the applied joint torques (N m)."""
        return self.data.ctrl.copy()
