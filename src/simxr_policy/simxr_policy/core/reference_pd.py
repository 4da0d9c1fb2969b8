"""
The PD-only baseline: targets are the reference's next frame, with no learning at all.

Driving the PD controllers straight to the next reference pose shows what the physics does
without a policy: the floor that a trained imitator must beat (the humanoid usually falls
within a few seconds, since nothing corrects balance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_policy.errors import PolicyInputError
from simxr_sim.core.reference import MotionLibrary
from simxr_sim.errors import ResetError


@dataclass(frozen=True)
class ReferencePDConfig:
    """
    Settings of the PD-only baseline.

    Fields:
        lookahead_frames: how many control frames ahead of the state's frame the target
            pose is taken from (1: the next frame, PHC's convention).

    """

    lookahead_frames: int = 1

    def __post_init__(self) -> None:
        """Check the lookahead."""
        if self.lookahead_frames < 0:
            raise PolicyInputError('lookahead_frames must be >= 0')


class ReferencePDPolicy:
    """Map (motion, frame) to the reference hinge angles ``lookahead_frames`` later."""

    name = 'reference_pd'

    def __init__(self, library: MotionLibrary,
                 config: ReferencePDConfig = ReferencePDConfig()) -> None:
        self.library = library
        self.config = config

    def act(self, motion_name: str, frame: int) -> np.ndarray:
        """Return the PD targets (69,) in rad for the state at ``frame`` of ``motion_name``."""
        try:
            track = self.library[motion_name]
        except ResetError as exc:
            raise PolicyInputError(str(exc)) from None
        return track.pd_targets((frame + self.config.lookahead_frames) % track.num_frames)
