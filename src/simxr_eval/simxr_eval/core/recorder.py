"""
Episodes of a running graph, recorded frame by frame and scored when they end.

The evaluation node feeds ``EpisodeRecorder`` three streams and it aligns them by motion
frame: the simulated humanoid (each state names its motion and frame), the ground truth
(``/reference_pose`` of a bag names its frame too) and the headset pose (matched to a frame
by its stamp: a bag's headset pose and reference pose of one frame share the stamp; without
ground truth, poses are matched to states in arrival order). An episode ends when the
state's motion changes or its frame goes back (a reset, a loop), or when the graph ends
(``finish``); it is then scored by ``episode.evaluate_episode``, with the head rule judged
against the headset when there is one. Pure: no ROS, no clock.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from simxr_eval.core.episode import EpisodeResult, evaluate_episode, MetricsConfig


@dataclass
class _Episode:
    motion: str
    frames: list[int] = field(default_factory=list)
    sim_pos: list[np.ndarray] = field(default_factory=list)
    sim_quat: list[np.ndarray] = field(default_factory=list)
    sim_head: list[Optional[np.ndarray]] = field(default_factory=list)
    hinges: list[np.ndarray] = field(default_factory=list)
    diverged_at: Optional[int] = None


class EpisodeRecorder:
    """Align and score episodes (see the module docstring)."""

    def __init__(self, config: MetricsConfig = MetricsConfig()) -> None:
        """Start with no episode."""
        self.config = config
        self._episode: Optional[_Episode] = None
        self._ref: dict[int, np.ndarray] = {}
        self._ref_stamp_frame: dict[int, int] = {}
        self._headset_by_frame: dict[int, np.ndarray] = {}
        # Headset positions no reference frame has claimed, by stamp, in arrival order: a
        # dict, so that a reference finds its pose at once (a scan of this queue per
        # reference grew with the episode, quadratic over a live session).
        self._unclaimed: dict[int, np.ndarray] = {}
        self.results: list[EpisodeResult] = []
        #: per scored episode: frames, body positions and orientations, hinges (for videos)
        self.trajectories: list[dict[str, np.ndarray]] = []
        #: one line per episode that could not be scored (what was missing), in order
        self.unscored: list[str] = []

    def add_reference(self, frame: int, stamp_ns: int, body_pos: np.ndarray) -> None:
        """Add a ground-truth pose (24, 3) of ``frame``, stamped ``stamp_ns``."""
        self._ref[int(frame)] = np.asarray(body_pos, dtype=np.float64)
        self._ref_stamp_frame[int(stamp_ns)] = int(frame)
        pos = self._unclaimed.pop(int(stamp_ns), None)
        if pos is not None:
            self._headset_by_frame[int(frame)] = pos

    @property
    def headset_waiting(self) -> int:
        """Headset positions received that no reference frame has claimed yet."""
        return len(self._unclaimed)

    def add_headset(self, stamp_ns: int, pos: np.ndarray) -> None:
        """Add a headset position (3,) stamped ``stamp_ns``."""
        pos = np.asarray(pos, dtype=np.float64)
        frame = self._ref_stamp_frame.get(int(stamp_ns))
        if frame is not None:
            self._headset_by_frame[frame] = pos
        else:
            self._unclaimed[int(stamp_ns)] = pos

    def add_state(self, motion: str, frame: int, body_pos: np.ndarray,
                  body_quat: np.ndarray, sim_head: Optional[np.ndarray] = None,
                  diverged: bool = False, hinges: Optional[np.ndarray] = None
                  ) -> Optional[EpisodeResult]:
        """
        Add a simulated state.

        Return the result of the previous episode if this one starts a new episode (another
        motion, or a frame that went back), else None.
        """
        finished = None
        ep = self._episode
        if ep is not None and (motion != ep.motion or (ep.frames and frame <= ep.frames[-1])):
            finished = self._close()
        if self._episode is None:
            self._episode = _Episode(motion)
        ep = self._episode
        ep.frames.append(int(frame))
        ep.sim_pos.append(np.asarray(body_pos, dtype=np.float64))
        ep.sim_quat.append(np.asarray(body_quat, dtype=np.float64))
        ep.sim_head.append(None if sim_head is None else np.asarray(sim_head, np.float64))
        ep.hinges.append(np.zeros(0) if hinges is None else np.asarray(hinges, np.float64))
        if diverged and ep.diverged_at is None:
            ep.diverged_at = len(ep.frames) - 1
        return finished

    def finish(self) -> Optional[EpisodeResult]:
        """End the running episode (the graph ends); return its result, if any."""
        return self._close()

    @property
    def frames_recorded(self) -> int:
        """Frames of the running episode."""
        return len(self._episode.frames) if self._episode is not None else 0

    def _close(self) -> Optional[EpisodeResult]:
        ep, self._episode = self._episode, None
        if ep is None or not ep.frames:
            return None
        frames = ep.frames
        ref = None
        if all(f in self._ref for f in frames):
            ref = np.stack([self._ref[f] for f in frames])
        headset = None
        if all(f in self._headset_by_frame for f in frames):
            headset = np.stack([self._headset_by_frame[f] for f in frames])
        elif ref is None and len(self._unclaimed) >= len(frames):
            # No ground truth and no stamps to align by: arrival order (lockstep graphs).
            headset = np.stack(list(self._unclaimed.values())[:len(frames)])
        if ref is None and headset is None:
            missing = sum(f not in self._ref for f in frames)
            self.unscored.append(
                f'episode {ep.motion} ({len(frames)} frames) not scored: {missing} frames have '
                'no ground truth (/reference_pose) and no headset pose matched them; were '
                'they published before the evaluation subscribed?')
            return None
        sim_head = None
        if headset is not None and all(h is not None for h in ep.sim_head):
            sim_head = np.stack(ep.sim_head)
        result = evaluate_episode(np.stack(ep.sim_pos), ref, headset=headset,
                                  sim_head=sim_head, sim_quat=np.stack(ep.sim_quat),
                                  failed_at=ep.diverged_at, name=ep.motion,
                                  config=self.config)
        self.results.append(result)
        self.trajectories.append({'frames': np.asarray(frames), 'sim_pos': np.stack(ep.sim_pos),
                                  'sim_quat': np.stack(ep.sim_quat),
                                  'hinges': np.stack(ep.hinges)})
        self._unclaimed.clear()
        return result
