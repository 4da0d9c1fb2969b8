"""
PHC-style observations of the motion imitator: proprioception and the imitation goal.

Every function here is pure and batched over a leading ``(N,)`` axis of environments; all
quantities are float64 numpy arrays in SI units (m, m/s, rad/s), world frame Z up on input.

*Heading frame*: the world frame rotated about Z by the yaw of the pelvis (the direction of
the pelvis' x axis projected on the floor). Expressing everything in it makes the
observation invariant to where the humanoid faces and stands (tested).

Layout (24 bodies, all tracked, float32 at the network):

- proprioception (358): root height (1), body positions relative to the root (23 x 3, root
  dropped), 6-D rotations (24 x 6), linear velocities (24 x 3), angular velocities (24 x 3).
- goal per tracked body (24): position difference to the next reference frame (3), rotation
  difference (6), linear and angular velocity differences (3 + 3), the reference position
  relative to the humanoid's root (3) and the reference rotation (6). 24 bodies: 576.

6-D rotation: the first two columns of the rotation matrix (Zhou et al. 2019), flattened
column-major, i.e. ``(R[:, 0], R[:, 1])``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_sim.core.humanoid import smpl

PROPRIO_SIZE = 1 + 3 * (smpl.NUM_BODIES - 1) + 6 * smpl.NUM_BODIES + 6 * smpl.NUM_BODIES
GOAL_SIZE_PER_BODY = 24


@dataclass(frozen=True)
class BodyFrame:
    """
    Batched kinematic state of N humanoids (or N reference frames), world frame.

    Fields:
        pos: (N, 24, 3) body origins (m).
        rot: (N, 24, 3, 3) body-to-world rotation matrices.
        lin_vel: (N, 24, 3) linear velocities of the origins (m/s).
        ang_vel: (N, 24, 3) angular velocities (rad/s).

    """

    pos: np.ndarray
    rot: np.ndarray
    lin_vel: np.ndarray
    ang_vel: np.ndarray


def goal_size(num_tracked: int) -> int:
    """Size of the goal part for ``num_tracked`` bodies."""
    return GOAL_SIZE_PER_BODY * num_tracked


def observation_size(num_tracked: int = smpl.NUM_BODIES) -> int:
    """Size of a full observation (proprioception + goal)."""
    return PROPRIO_SIZE + goal_size(num_tracked)


def heading_yaw(root_rot: np.ndarray) -> np.ndarray:
    """Yaw (N,) in rad of the root's x axis projected on the floor, from (N, 3, 3)."""
    return np.arctan2(root_rot[..., 1, 0], root_rot[..., 0, 0])


def heading_inverse(root_rot: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) taking world vectors into the heading frame."""
    yaw = heading_yaw(root_rot)
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.zeros(yaw.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, s
    out[..., 1, 0], out[..., 1, 1] = -s, c
    out[..., 2, 2] = 1.0
    return out


def rot6d(rot: np.ndarray) -> np.ndarray:
    """6-D representation (..., 6) of rotation matrices (..., 3, 3): the first two columns."""
    return np.concatenate([rot[..., :, 0], rot[..., :, 1]], axis=-1)


def _vec(h: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (N, B, 3) vectors by the per-environment (N, 3, 3) rotation ``h``."""
    return v @ np.swapaxes(h, -1, -2)


def _mat(h: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Left-multiply (N, B, 3, 3) matrices by the per-environment (N, 3, 3) ``h``."""
    return h[:, None] @ r


def proprioception(sim: BodyFrame) -> np.ndarray:
    """Self observation (N, 358) in the heading frame; see the module docstring."""
    h = heading_inverse(sim.rot[:, 0])
    n = sim.pos.shape[0]
    root = sim.pos[:, :1]
    rel = _vec(h, sim.pos[:, 1:] - root).reshape(n, -1)
    rots = rot6d(_mat(h, sim.rot)).reshape(n, -1)
    lin = _vec(h, sim.lin_vel).reshape(n, -1)
    ang = _vec(h, sim.ang_vel).reshape(n, -1)
    return np.concatenate([sim.pos[:, 0, 2:3], rel, rots, lin, ang], axis=1)


def imitation_goal(sim: BodyFrame, ref: BodyFrame,
                   bodies: np.ndarray | None = None) -> np.ndarray:
    """
    Goal observation (N, 24 * B) for the tracked ``bodies`` (indices; None: all 24).

    ``ref`` is the *next* reference frame. Per body, in the humanoid's heading frame:
    ``R_h (p_ref - p)``, 6-D of ``R_h R_ref R^T R_h^T``, ``R_h (v_ref - v)``,
    ``R_h (w_ref - w)``, ``R_h (p_ref - p_root)``, 6-D of ``R_h R_ref``.
    """
    idx = np.arange(smpl.NUM_BODIES) if bodies is None else np.asarray(bodies)
    h = heading_inverse(sim.rot[:, 0])
    n = sim.pos.shape[0]
    sp, sr, sv, sw = sim.pos[:, idx], sim.rot[:, idx], sim.lin_vel[:, idx], sim.ang_vel[:, idx]
    rp, rr, rv, rw = ref.pos[:, idx], ref.rot[:, idx], ref.lin_vel[:, idx], ref.ang_vel[:, idx]
    hb = h[:, None]
    diff_rot = hb @ rr @ np.swapaxes(sr, -1, -2) @ np.swapaxes(hb, -1, -2)
    parts = [
        _vec(h, rp - sp), rot6d(diff_rot), _vec(h, rv - sv), _vec(h, rw - sw),
        _vec(h, rp - sim.pos[:, :1]), rot6d(_mat(h, rr)),
    ]
    return np.concatenate(parts, axis=-1).reshape(n, -1)


def observation(sim: BodyFrame, ref: BodyFrame, bodies: np.ndarray | None = None) -> np.ndarray:
    """Concatenate proprioception and goal: (N, 358 + 24 B)."""
    return np.concatenate([proprioception(sim), imitation_goal(sim, ref, bodies)], axis=1)
