"""Cleanup of imported motions: foot-skate and floor-penetration reduction by leg IK."""

from __future__ import annotations

import dataclasses

import numpy as np

from .ik import leg_indices, solve_leg
from .motion import fk, foot_sole_heights, Motion
from .rotations import mat_to_quat, quat_slerp


@dataclasses.dataclass(frozen=True)
class FootSkateConfig:
    """
    Options of :func:`reduce_foot_skate`.

    Fields:
        contact_height: a foot is planted while its lowest point is below this (m) ...
        contact_speed: ... and its ankle moves slower than this horizontally (m/s).
        min_frames: shorter contact runs are ignored.
        blend_frames: frames over which the correction fades in and out around a run.
        fix_penetration: also lift feet that go below z = 0, in every frame.

    """

    contact_height: float = 0.05
    contact_speed: float = 0.35
    min_frames: int = 3
    blend_frames: int = 4
    fix_penetration: bool = True


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of consecutive True values."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    return list(zip(edges[::2], edges[1::2]))


def _ramp(mask: np.ndarray, width: int) -> np.ndarray:
    """1 on ``mask``, falling linearly to 0 ``width + 1`` frames away."""
    out = mask.astype(np.float64)
    step = 1.0 / (width + 1.0)
    for k in range(1, len(out)):  # forward then backward pass: distance to the mask
        out[k] = max(out[k], out[k - 1] - step)
    for k in range(len(out) - 2, -1, -1):
        out[k] = max(out[k], out[k + 1] - step)
    return out


def reduce_foot_skate(motion: Motion, config: FootSkateConfig = FootSkateConfig()) -> Motion:
    """
    Pin planted ankles in place (and lift penetrating feet) by re-solving the legs.

    During each contact run the ankle's horizontal position is held at the run's mean; its
    height is raised where the foot would go below the floor; hip, knee and ankle rotations are
    re-solved by analytic IK (ankle world orientation kept) and blended back over
    ``blend_frames``. Root and upper body are untouched.
    """
    if motion.num_frames < 2:
        return motion
    pos, rot = fk(motion)
    heights = foot_sole_heights(pos, rot, motion.height_scale)
    quats = motion.local_quats.copy()
    for col, side in enumerate(('L', 'R')):
        hip, knee, ankle, _ = leg_indices(side)
        low = np.minimum(heights[:, col], heights[:, col + 2])
        target = pos[:, ankle].copy()
        speed = np.linalg.norm(np.gradient(target[:, :2], motion.dt, axis=0), axis=-1)
        contact = (low < config.contact_height) & (speed < config.contact_speed)
        planted = np.zeros(motion.num_frames, dtype=bool)
        for a, b in _runs(contact):
            if b - a < config.min_frames:
                continue
            planted[a:b] = True
            target[a:b, :2] = target[a:b, :2].mean(axis=0)
        weight = _ramp(planted, config.blend_frames)
        # Fade the pinned target in and out so the correction is continuous.
        target[:, :2] = (weight[:, None] * target[:, :2]
                         + (1 - weight[:, None]) * pos[:, ankle, :2])
        active = weight > 0
        if config.fix_penetration:
            lift = np.maximum(0.0, -low)
            target[:, 2] += lift
            active |= lift > 0
            weight = np.maximum(weight, _ramp(lift > 0, config.blend_frames))
        if not active.any():
            continue
        sel = np.flatnonzero(weight > 0)
        pole = rot[sel, hip] @ np.array([1.0, 0.0, 0.0])
        h_loc, k_loc, a_loc = solve_leg(
            pos[sel, 0], rot[sel, 0], side, target[sel], pole, rot[sel, ankle],
            motion.height_scale)
        w = weight[sel][:, None]
        for body, loc in ((hip, h_loc), (knee, k_loc), (ankle, a_loc)):
            quats[sel, body] = quat_slerp(quats[sel, body], mat_to_quat(loc), w)
    return dataclasses.replace(motion, local_quats=quats)
