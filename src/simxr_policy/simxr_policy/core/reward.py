"""
The PHC imitation reward as named terms, batched over environments.

``r = w_pos exp(-k_pos mean_b |dp|^2) + w_rot exp(-k_rot mean_b dtheta^2)
+ w_vel exp(-k_vel mean_b |dv|^2) + w_ang exp(-k_ang mean_b |dw|^2) - w_power sum |tau qdot|
- w_action_rate sum_j (d residual_j)^2``

with the differences taken in the world frame between the simulated humanoid after a tick
and the reference frame of that tick (PHC's defaults below; figures in
``shared/notes/humanoid-rigs-metrics.md``). ``dtheta`` is the angle of ``R_ref R^T``.

The action-rate term is not PHC's (its weight is 0 by default): ``d residual`` is the tick's
change of the PD targets *beyond the reference's own change* (targets minus the reference
hinge angles they were set for), so following the motion costs nothing. It is there because
the trained imitators vibrate: their residuals change by ~0.04 rad per hinge per tick and
their feet slide ~20x faster in contact than the reference's (issue 10).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_policy.core.observations import BodyFrame
from simxr_policy.errors import PolicyConfigError

TERMS = ('pos', 'rot', 'vel', 'ang_vel', 'power', 'action_rate')


@dataclass(frozen=True)
class RewardConfig:
    """
    Weights and scales of the reward terms (PHC's values by default).

    Fields:
        w_pos, k_pos: body position term: weight and scale (1/m^2).
        w_rot, k_rot: body rotation term (1/rad^2).
        w_vel, k_vel: body linear velocity term (s^2/m^2).
        w_ang_vel, k_ang_vel: body angular velocity term (s^2/rad^2).
        w_power: weight of the power penalty sum |tau * qdot| (1/W).
        power_clip: the penalty is clipped to this value so one violent tick cannot swamp
            the imitation terms.
        w_action_rate: weight of the action-rate penalty sum_j (d residual_j)^2 (1/rad^2);
            0 (PHC) turns it off.
        action_rate_clip: the action-rate penalty is clipped to this value.

    """

    w_pos: float = 0.5
    k_pos: float = 100.0
    w_rot: float = 0.3
    k_rot: float = 10.0
    w_vel: float = 0.1
    k_vel: float = 0.1
    w_ang_vel: float = 0.1
    k_ang_vel: float = 0.1
    w_power: float = 0.0005
    power_clip: float = 0.5
    w_action_rate: float = 0.0
    action_rate_clip: float = 0.5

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
                 joint_vel: np.ndarray, config: RewardConfig = RewardConfig(),
                 residual_change: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """
    Weighted terms (N,) by name (``TERMS``); the reward is their sum (penalties are negative).

    ``joint_torque`` and ``joint_vel`` are (N, 69) in N m and rad/s. ``residual_change``
    (N, 69) rad is the tick's change of the residual (see the module); rows of NaN (an
    episode's first tick, which has no previous action) and ``None`` cost nothing.
    """
    c = config
    dp = np.mean(np.sum((ref.pos - sim.pos) ** 2, axis=-1), axis=-1)
    dr = np.mean(rotation_angle(ref.rot, sim.rot) ** 2, axis=-1)
    dv = np.mean(np.sum((ref.lin_vel - sim.lin_vel) ** 2, axis=-1), axis=-1)
    dw = np.mean(np.sum((ref.ang_vel - sim.ang_vel) ** 2, axis=-1), axis=-1)
    power = np.minimum(c.w_power * np.sum(np.abs(joint_torque * joint_vel), axis=-1),
                       c.power_clip)
    return {
        'pos': c.w_pos * np.exp(-c.k_pos * dp),
        'rot': c.w_rot * np.exp(-c.k_rot * dr),
        'vel': c.w_vel * np.exp(-c.k_vel * dv),
        'ang_vel': c.w_ang_vel * np.exp(-c.k_ang_vel * dw),
        'power': -power,
        'action_rate': -action_rate_penalty(residual_change, len(dp), c),
    }


def action_rate_penalty(residual_change: np.ndarray | None, n: int,
                        config: RewardConfig) -> np.ndarray:
    """Return the action-rate penalty (N,) >= 0: clipped weighted sum of squares, NaN rows 0."""
    if residual_change is None or config.w_action_rate == 0.0:
        return np.zeros(n)
    squares = np.sum(np.asarray(residual_change) ** 2, axis=-1)
    return np.minimum(config.w_action_rate * np.nan_to_num(squares, nan=0.0),
                      config.action_rate_clip)


def total_reward(terms: dict[str, np.ndarray]) -> np.ndarray:
    """Sum (N,) of the weighted terms."""
    return np.sum([terms[name] for name in TERMS], axis=0)
