"""Foot contact, skating and penetration statistics, and retargeting errors."""

from __future__ import annotations

import dataclasses

import numpy as np

from .motion import fk, foot_sole_heights, Motion
from ..humanoid import smpl

FOOT_SIDES = ('L', 'R')
# Columns of foot_sole_heights per side: (ankle, toe).
_SIDE_COLS = {'L': (0, 2), 'R': (1, 3)}


@dataclasses.dataclass(frozen=True)
class FootStats:
    """
    Per-foot contact and skating of a motion.

    Fields:
        contact_fraction: side -> fraction of frames with the ankle or toe box in contact.
        skate_cm_per_frame: side -> mean horizontal slide of a contacting foot box between
            consecutive frames (both in contact), cm per frame.
        penetration_mm_mean: mean over frames of the depth of the lowest foot point below
            z = 0 (0 when above), mm.
        penetration_mm_max: the deepest penetration, mm.
        float_mm_median: median height of the lowest foot point, mm (positive: floating).

    """

    contact_fraction: dict[str, float]
    skate_cm_per_frame: dict[str, float]
    penetration_mm_mean: float
    penetration_mm_max: float
    float_mm_median: float

    @property
    def skate_cm_per_frame_mean(self) -> float:
        """Skating averaged over both feet."""
        return float(np.mean(list(self.skate_cm_per_frame.values())))


def foot_contacts(motion: Motion, contact_height: float = 0.03,
                  pos_rot: tuple[np.ndarray, np.ndarray] | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Sole heights (T, 4) and contact flags (T, 4) of the foot boxes (FOOT_BODIES order)."""
    pos, rot = pos_rot if pos_rot is not None else fk(motion)
    h = foot_sole_heights(pos, rot, motion.height_scale)
    return h, h < contact_height


def foot_stats(motion: Motion, contact_height: float = 0.03) -> FootStats:
    """Contact fraction, skating (cm/frame), penetration (mm) of the feet."""
    pos, rot = fk(motion)
    h, contact = foot_contacts(motion, contact_height, (pos, rot))
    idx = [smpl.body_index(n) for n in smpl.FOOT_BODIES]
    xy = pos[:, idx, :2]
    slide = np.linalg.norm(np.diff(xy, axis=0), axis=-1)  # (T-1, 4)
    both = contact[1:] & contact[:-1]
    frac, skate = {}, {}
    for side in FOOT_SIDES:
        cols = list(_SIDE_COLS[side])
        frac[side] = float(np.mean(np.any(contact[:, cols], axis=1)))
        sel = both[:, cols]
        skate[side] = float(100.0 * slide[:, cols][sel].mean()) if sel.any() else 0.0
    low = h.min(axis=1)
    pen = np.maximum(0.0, -low) * 1000.0
    return FootStats(frac, skate, float(pen.mean()), float(pen.max()),
                     float(np.median(low) * 1000.0))


def bone_direction_errors(motion: Motion, target_positions: np.ndarray,
                          pairs: list[tuple[int, int]]) -> np.ndarray:
    """Angles (T, len(pairs)) in degrees between motion bones and target bones (a -> b)."""
    pos, _ = fk(motion)
    a, b = np.array(pairs).T
    u = pos[:, b] - pos[:, a]
    v = target_positions[:, b] - target_positions[:, a]
    cos = np.sum(u * v, -1) / np.maximum(
        np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-12)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def root_relative_position_errors(motion: Motion, target_positions: np.ndarray,
                                  bodies: list[int], origin: str = 'root') -> np.ndarray:
    """
    Distances (T, len(bodies)) in metres between body positions relative to an origin.

    ``origin``: 'root' (the pelvis body) or 'hips' (the midpoint of the two hip joints, the
    same anatomical point on rigs whose root joint sits elsewhere).
    """
    pos, _ = fk(motion)
    if origin == 'root':
        o_p, o_q = pos[:, :1], target_positions[:, :1]
    elif origin == 'hips':
        hips = [smpl.body_index('L_Hip'), smpl.body_index('R_Hip')]
        o_p = pos[:, hips].mean(axis=1, keepdims=True)
        o_q = target_positions[:, hips].mean(axis=1, keepdims=True)
    else:
        raise ValueError(f'origin must be "root" or "hips", got {origin!r}')
    return np.linalg.norm((pos[:, bodies] - o_p) - (target_positions[:, bodies] - o_q), axis=-1)
