"""Analytic two-bone leg IK for the SMPL humanoid (knee as a hinge about its local y)."""

from __future__ import annotations

import numpy as np

from .rotations import frame_from_vectors, rot_y
from ..humanoid import smpl

_FORWARD = np.array([1.0, 0.0, 0.0])


def leg_indices(side: str) -> tuple[int, int, int, int]:
    """SMPL indices (hip, knee, ankle, toe) of the left ('L') or right ('R') leg."""
    if side not in ('L', 'R'):
        raise ValueError(f'side must be "L" or "R", got {side!r}')
    return tuple(smpl.body_index(f'{side}_{n}') for n in ('Hip', 'Knee', 'Ankle', 'Toe'))


def solve_leg(pelvis_pos: np.ndarray, pelvis_rot: np.ndarray, side: str,
              ankle_target: np.ndarray, pole: np.ndarray, ankle_rot: np.ndarray,
              height_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Local rotations (T, 3, 3) of hip, knee and ankle reaching ``ankle_target`` (T, 3).

    The knee bends only about its local y (flexion >= 0); ``pole`` (T, 3) is the world
    direction the thigh's forward axis should face; ``ankle_rot`` (T, 3, 3) is the wanted world
    rotation of the ankle. Targets out of reach leave the leg straight, pointing at them.
    """
    hip, knee, ankle, _ = leg_indices(side)
    off = smpl.OFFSETS * height_scale
    a, b = off[knee], off[ankle]
    hip_pos = pelvis_pos + np.einsum('tij,j->ti', pelvis_rot, off[hip])
    d_vec = ankle_target - hip_pos
    d = np.linalg.norm(d_vec, axis=-1)
    p = a[0] * b[0] + a[2] * b[2]
    q = a[0] * b[2] - a[2] * b[0]
    rho = np.hypot(p, q)
    phi = np.arctan2(q, p)
    k = (d ** 2 - a @ a - b @ b) / 2.0 - a[1] * b[1]
    theta = phi + np.arccos(np.clip(k / rho, -1.0, 1.0))
    theta = np.clip(theta, 0.0, np.radians(160.0))
    knee_local = rot_y(theta)
    w = a + np.einsum('tij,j->ti', knee_local, b)
    src = frame_from_vectors(w, np.broadcast_to(_FORWARD, w.shape))
    dst = frame_from_vectors(d_vec, pole)
    hip_world = dst @ np.swapaxes(src, -1, -2)
    hip_local = np.swapaxes(pelvis_rot, -1, -2) @ hip_world
    knee_world = hip_world @ knee_local
    ankle_local = np.swapaxes(knee_world, -1, -2) @ ankle_rot
    return hip_local, knee_local, ankle_local
