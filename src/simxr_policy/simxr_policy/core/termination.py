"""
Batched episode ends of the imitator: reference distance, divergence, time limits.

Same rule as ``simxr_sim.core.task.Task`` with ``reference_reduce='max'`` (tested against
it): an episode *terminates* when any body's origin is farther than a distance from the
reference (PHC: 0.25 m in training, 0.5 m in evaluation) or the physics diverged; it is
*truncated* (the value is bootstrapped, not zeroed) at the end of the motion or of the
episode's tick budget.
"""

from __future__ import annotations

import numpy as np

TRAIN_DISTANCE = 0.25
EVAL_DISTANCE = 0.5


def max_body_distance(sim_pos: np.ndarray, ref_pos: np.ndarray) -> np.ndarray:
    """Largest body distance (N,) in m between (N, 24, 3) positions."""
    return np.linalg.norm(sim_pos - ref_pos, axis=-1).max(axis=-1)


def terminated(sim_pos: np.ndarray, ref_pos: np.ndarray, max_distance: float,
               diverged: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool: a body strayed more than ``max_distance`` (m), or the physics diverged."""
    out = max_body_distance(sim_pos, ref_pos) > max_distance
    if diverged is not None:
        out |= np.asarray(diverged, dtype=bool)
    return out


def truncated(frame: np.ndarray, num_frames: np.ndarray, ticks: np.ndarray,
              max_ticks: int | None) -> np.ndarray:
    """(N,) bool: the reference has no next frame, or the episode used its tick budget."""
    out = frame >= num_frames - 1
    if max_ticks is not None:
        out |= ticks >= max_ticks
    return out
