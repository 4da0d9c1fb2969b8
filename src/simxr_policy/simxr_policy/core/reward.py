"""
The PHC imitation reward as named terms, batched over environments.

``r = w_pos exp(-k_pos mean_b |dp|^2) + w_rot exp(-k_rot mean_b dtheta^2)
+ w_vel exp(-k_vel mean_b |dv|^2) + w_ang exp(-k_ang mean_b |dw|^2)
+ w_root exp(-k_root |dp_root|^2) - w_power sum |tau qdot|``

with the differences taken in the world frame between the simulated humanoid after a tick
and the reference frame of that tick (PHC's defaults below; figures in
``shared/notes/humanoid-rigs-metrics.md``). ``dtheta`` is the angle of ``R_ref R^T``.

The root term is DeepMimic's centre-of-mass term (Peng et al. 2018, ``k`` = 10) on the
pelvis, off by default as in PHC. Why it exists: PHC's position kernel (``k_pos`` = 100) is
flat past ~0.15 m of mean body error (``exp(-100 0.2^2)`` = 0.02) and its velocity kernel is
flat everywhere (a 1 m/s error costs 10%), so an avatar that has drifted 0.2 m off a walk
earns almost the same reward for coming back as for drifting further, until it is
terminated.
``exp(-10 d^2)`` still has a slope at 0.5 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_policy.core.observations import BodyFrame
from simxr_policy.errors import PolicyConfigError

TERMS = ('pos', 'rot', 'vel', 'ang_vel', 'root', 'power')


@dataclass(frozen=True)
class RewardConfig:
    """
    Weights and scales of the reward terms (PHC's values by default).

    Fields:
        w_pos, k_pos: body position term: weight and scale (1/m^2).
        w_rot, k_rot: body rotation term (1/rad^2).
        w_vel, k_vel: body linear velocity term (s^2/m^2).
        w_ang_vel, k_ang_vel: body angular velocity term (s^2/rad^2).
        w_root, k_root: root (pelvis) position term (1/m^2), a broad kernel; 0 weight: off.
        w_power: weight of the power penalty sum |tau * qdot| (1/W).
        power_clip: the penalty is clipped to this value so one violent tick cannot swamp
            the imitation terms.

    """

    w_pos: float = 0.5
    k_pos: float = 100.0
    w_rot: float = 0.3
    k_rot: float = 10.0
    w_vel: float = 0.1
    k_vel: float = 0.1
    w_ang_vel: float = 0.1
    k_ang_vel: float = 0.1
    w_root: float = 0.0
    k_root: float = 10.0
    w_power: float = 0.0005
    power_clip: float = 0.5

    def __post_init__(self) -> None:
        """Check that every weight and scale is finite and >= 0."""
        for name, value in self.__dict__.items():
            if not (np.isfinite(value) and value >= 0.0):
                raise PolicyConfigError(f'RewardConfig.{name} = {value!r} must be a finite '
                                        'number >= 0')


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) of ``a b^T`` for rotation matrices (..., 3, 3)."""
    trace = np.einsum('...ij,...ij->...', a, b)  # tr(a b^T)
    return np.arccos(np.clip(0.5 * (trace - 1.0), -1.0, 1.0))


def reward_terms(sim: BodyFrame, ref: BodyFrame, joint_torque: np.ndarray,
                 joint_vel: np.ndarray, config: RewardConfig = RewardConfig()
                 ) -> dict[str, np.ndarray]:
    """
    Weighted terms (N,) by name (``TERMS``); the reward is their sum (power is negative).

    ``joint_torque`` and ``joint_vel`` are (N, 69) in N m and rad/s.
    """
    c = config
    dp = np.mean(np.sum((ref.pos - sim.pos) ** 2, axis=-1), axis=-1)
    dr = np.mean(rotation_angle(ref.rot, sim.rot) ** 2, axis=-1)
    dv = np.mean(np.sum((ref.lin_vel - sim.lin_vel) ** 2, axis=-1), axis=-1)
    dw = np.mean(np.sum((ref.ang_vel - sim.ang_vel) ** 2, axis=-1), axis=-1)
    d_root = np.sum((ref.pos[:, 0] - sim.pos[:, 0]) ** 2, axis=-1)
    power = np.minimum(c.w_power * np.sum(np.abs(joint_torque * joint_vel), axis=-1),
                       c.power_clip)
    return {
        'pos': c.w_pos * np.exp(-c.k_pos * dp),
        'rot': c.w_rot * np.exp(-c.k_rot * dr),
        'vel': c.w_vel * np.exp(-c.k_vel * dv),
        'ang_vel': c.w_ang_vel * np.exp(-c.k_ang_vel * dw),
        'root': c.w_root * np.exp(-c.k_root * d_root),
        'power': -power,
    }


def total_reward(terms: dict[str, np.ndarray]) -> np.ndarray:
    """Sum (N,) of the weighted terms."""
    return np.sum([terms[name] for name in TERMS], axis=0)
