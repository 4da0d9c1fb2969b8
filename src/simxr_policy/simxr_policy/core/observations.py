"""
PHC-style observations of the motion imitator: proprioception and the imitation goal.

Every function here is pure and batched over a leading ``(N,)`` axis of environments; all
quantities are in SI units (m, m/s, rad/s), world frame Z up on input. They take float64
numpy arrays (the environments) or torch tensors (a world model's differentiable rollout,
``core/world_model.py``): the same code, one layout.

*Heading frame*: the world frame rotated about Z by the yaw of the pelvis (the direction of
the pelvis' x axis projected on the floor). Expressing everything in it makes the
observation invariant to where the humanoid faces and stands (tested).

Layout (24 bodies, all tracked, float32 at the network):

- proprioception (358): root height (1), body positions relative to the root (23 x 3, root
  dropped), 6-D rotations (24 x 6), linear velocities (24 x 3), angular velocities (24 x 3).
- goal per tracked body (24): position difference to the next reference frame (3), rotation
  difference (6), linear and angular velocity differences (3 + 3), the reference position
  relative to the humanoid's root (3) and the reference rotation (6). 24 bodies: 576.
- future goal (optional), per further reference frame and tracked body: the reference
  position relative to the humanoid's root (3) and the reference rotation (6), the last two
  terms of the goal again for a frame further ahead (``EnvConfig.future_ticks``). 24 bodies:
  216 a frame. What a sampling-based tracker gets by looking ahead, a policy gets here.

6-D rotation: the first two columns of the rotation matrix (Zhou et al. 2019), flattened
column-major, i.e. ``(R[:, 0], R[:, 1])``.
"""

from __future__ import annotations

from dataclasses import dataclass

from types import ModuleType
from typing import Any

import numpy as np
from simxr_policy.errors import PolicyInputError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import heading_yaw

PROPRIO_SIZE = 1 + 3 * (smpl.NUM_BODIES - 1) + 6 * smpl.NUM_BODIES + 6 * smpl.NUM_BODIES
GOAL_SIZE_PER_BODY = 24
FUTURE_SIZE_PER_BODY = 9
_GOAL_VECTORS, _FUTURE_VECTORS = GOAL_SIZE_PER_BODY // 3, FUTURE_SIZE_PER_BODY // 3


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


def _xp(a: Any) -> ModuleType:
    """Return the array module of ``a``: numpy, or torch for a tensor (imported then)."""
    if isinstance(a, np.ndarray):
        return np
    import torch
    return torch


def _new(like: Any, shape: tuple[int, ...], zeros: bool = False) -> Any:
    """Return a new (uninitialized or zero) array like ``like`` (kind, dtype, device)."""
    if isinstance(like, np.ndarray):
        return (np.zeros if zeros else np.empty)(shape)
    import torch
    make = torch.zeros if zeros else torch.empty
    return make(shape, dtype=like.dtype, device=like.device)


def goal_size(num_tracked: int) -> int:
    """Size of the goal part for ``num_tracked`` bodies."""
    return GOAL_SIZE_PER_BODY * num_tracked


def observation_size(num_tracked: int = smpl.NUM_BODIES, num_future: int = 0) -> int:
    """Size of a full observation (proprioception + goal + ``num_future`` future goals)."""
    return PROPRIO_SIZE + goal_size(num_tracked) + \
        num_future * FUTURE_SIZE_PER_BODY * num_tracked


def future_feature_sources(num_tracked: int, num_future: int) -> np.ndarray:
    """
    Return where (F * 9 * B,) the next frame's goal features the future ones repeat sit.

    Entry ``k`` is where in the observation the feature that future-goal entry ``k`` repeats
    for a later frame sits (root-relative position and rotation of the same body): a warm
    start from a policy without future frames starts their statistics from these.
    """
    first_goal = PROPRIO_SIZE + np.arange(num_tracked)[:, None] * GOAL_SIZE_PER_BODY
    # goal vectors 5 (position from the root), 6 and 7 (rotation columns), 3 entries each
    per_body = first_goal + 3 * (_GOAL_VECTORS - _FUTURE_VECTORS) + np.arange(
        FUTURE_SIZE_PER_BODY)[None]
    return np.tile(per_body.reshape(-1), num_future)


def heading_inverse(root_rot: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) taking world vectors into the heading frame."""
    yaw = heading_yaw(root_rot)
    xp = _xp(yaw)
    c, s = xp.cos(yaw), xp.sin(yaw)
    out = _new(yaw, tuple(yaw.shape) + (3, 3), zeros=True)
    out[..., 0, 0], out[..., 0, 1] = c, s
    out[..., 1, 0], out[..., 1, 1] = -s, c
    out[..., 2, 2] = 1.0
    return out


def rot6d(rot: np.ndarray) -> np.ndarray:
    """6-D representation (..., 6) of rotation matrices (..., 3, 3): the first two columns."""
    xp = _xp(rot)
    join = np.concatenate if xp is np else xp.cat
    return join([rot[..., :, 0], rot[..., :, 1]], -1)


# Every vector of an observation is turned into the heading frame in one batched product
# with contiguous operands (NumPy's stacked matmul of broadcast or transposed 3 x 3
# operands, and elementwise arithmetic on strided components, were the largest costs of a
# training tick after the physics).
def _heading_cos_sin(root_rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the cosine and sine (N, 1) of the heading yaw of root rotations (N, 3, 3)."""
    yaw = heading_yaw(root_rot)[:, None]
    xp = _xp(yaw)
    return xp.cos(yaw), xp.sin(yaw)


def _yaw(c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Heading-frame vectors (N, K, 3) of world vectors ``v``; ``c``, ``s`` are (N, 1)."""
    # the transpose of heading_inverse, row vectors on the left
    h_t = _new(c, (len(c), 3, 3), zeros=True)
    h_t[:, 0, 0], h_t[:, 0, 1] = c[:, 0], -s[:, 0]
    h_t[:, 1, 0], h_t[:, 1, 1] = s[:, 0], c[:, 0]
    h_t[:, 2, 2] = 1.0
    return v @ h_t


def _mat_vec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``m @ v`` for stacks of 3 x 3 matrices (..., 3, 3) and vectors (..., 3)."""
    return m[..., 0] * v[..., 0:1] + m[..., 1] * v[..., 1:2] + m[..., 2] * v[..., 2:3]


def _columns(rot: np.ndarray) -> np.ndarray:
    """Return the first two columns (N, 2 B, 3) of rotations (N, B, 3, 3), body by body."""
    return _xp(rot).swapaxes(rot[..., :, :2], -1, -2).reshape(rot.shape[0], -1, 3)


_PROPRIO_VECTORS = (PROPRIO_SIZE - 1) // 3


def _proprio_vectors(sim: BodyFrame, out: np.ndarray) -> None:
    """Write the world vectors (N, 119, 3) that become proprioception into ``out``."""
    nb = smpl.NUM_BODIES
    out[:, :nb - 1] = sim.pos[:, 1:] - sim.pos[:, :1]
    out[:, nb - 1:3 * nb - 1] = _columns(sim.rot)
    out[:, 3 * nb - 1:4 * nb - 1] = sim.lin_vel
    out[:, 4 * nb - 1:] = sim.ang_vel


def _goal_vectors(sim: BodyFrame, ref: BodyFrame, bodies: np.ndarray | None,
                  c: np.ndarray, s: np.ndarray, out: np.ndarray) -> None:
    """Write the world vectors (N, B, 8, 3) that become the goal, body by body, into ``out``."""
    idx = slice(None) if bodies is None else np.asarray(bodies)
    sp, sr, sv, sw = sim.pos[:, idx], sim.rot[:, idx], sim.lin_vel[:, idx], sim.ang_vel[:, idx]
    rp, rr, rv, rw = ref.pos[:, idx], ref.rot[:, idx], ref.lin_vel[:, idx], ref.ang_vel[:, idx]
    # Column k of R_h R_ref R^T R_h^T is R_h R_ref R^T (R_h^T e_k), R_h^T e_0 = (c, s, 0) and
    # R_h^T e_1 = (-s, c, 0); R^T x is the x-weighted sum of the rows of R.
    cb, sb = c[:, :, None], s[:, :, None]
    out[:, :, 0] = rp - sp
    out[:, :, 1] = _mat_vec(rr, cb * sr[..., 0, :] + sb * sr[..., 1, :])
    out[:, :, 2] = _mat_vec(rr, cb * sr[..., 1, :] - sb * sr[..., 0, :])
    out[:, :, 3] = rv - sv
    out[:, :, 4] = rw - sw
    out[:, :, 5] = rp - sim.pos[:, :1]
    out[:, :, 6:] = _xp(rr).swapaxes(rr[..., :, :2], -1, -2)


def _future_vectors(sim: BodyFrame, future: tuple[BodyFrame, ...], bodies: np.ndarray | None,
                    out: np.ndarray) -> None:
    """Write the world vectors (N, F, B, 3, 3) of the future goals into ``out``."""
    idx = slice(None) if bodies is None else np.asarray(bodies)
    for f, ref in enumerate(future):
        rp, rr = ref.pos[:, idx], ref.rot[:, idx]
        out[:, f, :, 0] = rp - sim.pos[:, :1]
        out[:, f, :, 1:] = _xp(rr).swapaxes(rr[..., :, :2], -1, -2)


def _num_tracked(bodies: np.ndarray | None) -> int:
    return smpl.NUM_BODIES if bodies is None else len(bodies)


def proprioception(sim: BodyFrame) -> np.ndarray:
    """Self observation (N, 358) in the heading frame; see the module docstring."""
    return observation(sim, None)


def imitation_goal(sim: BodyFrame, ref: BodyFrame,
                   bodies: np.ndarray | None = None) -> np.ndarray:
    """
    Goal observation (N, 24 * B) for the tracked ``bodies`` (indices; None: all 24).

    ``ref`` is the *next* reference frame. Per body, in the humanoid's heading frame:
    ``R_h (p_ref - p)``, 6-D of ``R_h R_ref R^T R_h^T``, ``R_h (v_ref - v)``,
    ``R_h (w_ref - w)``, ``R_h (p_ref - p_root)``, 6-D of ``R_h R_ref``.
    """
    return observation(sim, ref, bodies)[:, PROPRIO_SIZE:]


def observation(sim: BodyFrame, ref: BodyFrame | None,
                bodies: np.ndarray | None = None,
                future: tuple[BodyFrame, ...] = ()) -> np.ndarray:
    """
    Concatenate proprioception, goal and future goals: (N, 358 + 24 B + 9 B F).

    ``ref`` is the next reference frame (None: proprioception only), ``future`` the F
    frames further ahead. All vectors are gathered in world axes and turned into the
    heading frame in one pass.
    """
    if ref is None and future:
        raise PolicyInputError('future goals need the next reference frame too')
    c, s = _heading_cos_sin(sim.rot[:, 0])
    n, k, b = sim.pos.shape[0], _PROPRIO_VECTORS, _num_tracked(bodies)
    goal = 0 if ref is None else _GOAL_VECTORS * b
    vectors = _new(sim.pos, (n, k + goal + _FUTURE_VECTORS * b * len(future), 3))
    _proprio_vectors(sim, vectors[:, :k])
    if ref is not None:
        _goal_vectors(sim, ref, bodies, c, s,
                      vectors[:, k:k + goal].reshape(n, -1, _GOAL_VECTORS, 3))
    if future:
        _future_vectors(sim, future, bodies, vectors[:, k + goal:].reshape(
            n, len(future), b, _FUTURE_VECTORS, 3))
    out = _new(sim.pos, (n, 1 + 3 * vectors.shape[1]))
    out[:, 0] = sim.pos[:, 0, 2]
    out[:, 1:] = _yaw(c, s, vectors).reshape(n, -1)
    return out
