"""
Stance grounding: put the planted foot on the floor in every frame, not once per clip.

``motion.ground_align`` shifts a whole clip by one height, so that its lowest foot point
touches z = 0 once. Retargeted walking does not stay there: the source's knee bends on the
humanoid's shorter or longer segments, so the stance foot of a Bandai walk floats 10-50 mm
above the floor for most of the clip (measured, 98% of the frames of one walk more than
5 mm up) while in-place clips stand on it. A physics avatar cannot stand on air: it stands
lower than its reference, its swing foot then scuffs the floor, and the drag makes it lag.

``ground_stance`` shifts each frame by its own height instead:

1. a foot is *planted* in a frame when it moves slower than ``planted_speed_mps`` (up and
   down included: a foot taking off for a jump is not planted) and its sole is within
   ``planted_height_m`` of the lowest foot point nearby (within ``window_s``), so a foot at
   the apex of a jump is not planted;
2. where a foot is planted, the shift is the lowest planted sole; between planted frames it
   is interpolated (flight phases keep their height relative to the take-off and landing),
   then smoothed over ``smooth_s``;
3. the shift never exceeds a frame's lowest foot point, so no foot goes below the floor.

A clip with no planted frame falls back to ``ground_align``. Only the root's height changes:
joint rotations and the horizontal path are kept.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from simxr_sim.errors import MotionError

from .filters import moving_average, rolling_min
from .motion import fk, foot_sole_heights, ground_align, Motion
from ..humanoid import smpl

# Columns of foot_sole_heights (smpl.FOOT_BODIES order) that belong to each foot.
_FEET = tuple(tuple(i for i, b in enumerate(smpl.FOOT_BODIES) if b.startswith(side))
              for side in ('L_', 'R_'))


@dataclasses.dataclass(frozen=True)
class StanceGroundingConfig:
    """
    Settings of :func:`ground_stance`.

    Fields:
        planted_speed_mps: a foot slower than this (m/s, the mean velocity of its boxes'
            origins, vertical included) may be planted.
        planted_height_m: ... and its sole within this of the lowest foot point nearby (m).
        window_s: the span (s) centred on a frame in which "nearby" is looked for.
        smooth_s: the moving average (s) applied to the shift.

    """

    planted_speed_mps: float = 0.25
    planted_height_m: float = 0.05
    window_s: float = 1.0
    smooth_s: float = 0.2

    def __post_init__(self) -> None:
        """Check that every field is positive."""
        for name in ('planted_speed_mps', 'planted_height_m', 'window_s', 'smooth_s'):
            if not getattr(self, name) > 0.0:
                raise MotionError(f'StanceGroundingConfig.{name} = {getattr(self, name)} '
                                  'must be > 0')


def planted_feet(motion: Motion, config: StanceGroundingConfig = StanceGroundingConfig()
                 ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(planted, sole)``: (T, 2) flags and sole heights (m) of the left and right foot.

    See the module docstring for the rule.
    """
    pos, rot = fk(motion)
    soles = foot_sole_heights(pos, rot, motion.height_scale)          # (T, 4)
    sole = np.stack([soles[:, list(cols)].min(axis=1) for cols in _FEET], axis=1)
    idx = [[smpl.body_index(smpl.FOOT_BODIES[c]) for c in cols] for cols in _FEET]
    centre = np.stack([pos[:, cols].mean(axis=1) for cols in idx], axis=1)  # (T, 2, 3)
    if motion.num_frames > 1:
        speed = np.linalg.norm(np.gradient(centre, motion.dt, axis=0), axis=-1)
    else:
        speed = np.zeros((motion.num_frames, 2))
    half = max(1, int(round(0.5 * config.window_s * motion.fps)))
    nearby_low = rolling_min(sole.min(axis=1), 2 * half + 1)
    planted = (speed < config.planted_speed_mps) & \
        (sole - nearby_low[:, None] < config.planted_height_m)
    return planted, sole


def stance_shift(motion: Motion, config: StanceGroundingConfig = StanceGroundingConfig()
                 ) -> np.ndarray | None:
    """Return the per-frame height (T,) to take off the root, or None without a planted foot."""
    planted, sole = planted_feet(motion, config)
    any_planted = planted.any(axis=1)
    if not any_planted.any():
        return None
    on_floor = np.where(planted, sole, np.inf).min(axis=1)
    frames = np.arange(motion.num_frames)
    shift = np.interp(frames, frames[any_planted], on_floor[any_planted])
    shift = moving_average(shift, 2 * int(round(0.5 * config.smooth_s * motion.fps)) + 1)
    return np.minimum(shift, sole.min(axis=1))


def ground_stance(motion: Motion, config: StanceGroundingConfig = StanceGroundingConfig()
                  ) -> Motion:
    """Return ``motion`` with its planted foot on z = 0 in every frame (module docstring)."""
    shift = stance_shift(motion, config)
    if shift is None:
        return ground_align(motion)
    trans = motion.root_trans.copy()
    trans[:, 2] -= shift
    return dataclasses.replace(motion, root_trans=trans)
