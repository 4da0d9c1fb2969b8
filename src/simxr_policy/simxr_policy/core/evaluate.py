"""
Evaluation of a policy on a motion set, scored by ``simxr_eval`` (the one metrics owner).

Every motion is played once from frame 0 with the policy's *deterministic* action, no
exploration noise and no force other than the PD actuators, and scored by
``simxr_eval.core.episode.evaluate_episode``: success under the paper's head rule (the
headline), PHC's mean-body rule and the strict any-body rule (``simxr_eval.core.criteria``,
all at 0.5 m), and the errors (E_g-mpjpe, E_mpjpe, E_pa-mpjpe, E_vel, E_acc over the paper's
11 joints), per-joint figures and plausibility over the frames before the head-rule
failure. A motion is played until its last frame, until the physics diverged (every rule
fails there), or until every rule has failed (nothing left to judge). Summaries pool frames
over motions (``simxr_eval.core.aggregate``).

Results split by collection (the name's prefix, Bandai's ``dataset-1``/``dataset-2``) and by
kind: *locomotion* where the reference's pelvis moves at ``LOCOMOTION_SPEED_MPS`` or more on
average over the floor (walks, runs, turns), *in place* otherwise. The split shows what the
headline hides: on the flat Bandai val clips the stage-2 imitator keeps 78% of the in-place
clips and none of the 28 locomotion clips (issue 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Collection, Mapping

import numpy as np
from simxr_eval.core import criteria
from simxr_eval.core.aggregate import aggregate, failed as failed_episodes
from simxr_eval.core.episode import EpisodeResult, evaluate_episode, MetricsConfig
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.eval_play import play_motions, PlayedMotion, Policy
from simxr_sim.core.reference import ReferenceTrack
#: mean horizontal pelvis speed of a reference (m/s) from which its motion counts as locomotion
LOCOMOTION_SPEED_MPS = 0.3


@dataclass(frozen=True)
class MotionResult:
    """One evaluated motion: its duration and its scored episode (``simxr_eval``)."""

    name: str
    duration_s: float
    episode: EpisodeResult
    #: the reference's mean horizontal pelvis speed (m/s): locomotion or in place
    reference_speed_mps: float = float('nan')

    @property
    def success(self) -> bool:
        """Return whether the head rule held to the last frame."""
        return self.episode.success

    @property
    def time_up_s(self) -> float:
        """Time before the head-rule failure (s); the whole motion when it succeeded."""
        return self.episode.time_up_s

    def as_dict(self) -> dict:
        """Return the episode's figures with the motion's duration (JSON-serializable)."""
        return {**self.episode.as_dict(), 'duration_s': self.duration_s,
                'reference_speed_mps': self.reference_speed_mps}


@dataclass(frozen=True)
class Trajectory:
    """The simulated humanoid of one evaluated motion, per tick as played (m, wxyz, rad)."""

    root_pos: np.ndarray    # (T, 3) pelvis position, world
    root_quat: np.ndarray   # (T, 4) pelvis orientation, world, MuJoCo wxyz
    hinges: np.ndarray      # (T, 69) hinge angles
    frames: np.ndarray      # (T,) reference frame of each tick


@dataclass(frozen=True)
class EvalResult:
    """Evaluation of a motion set (and the trajectories of the motions asked to record)."""

    motions: tuple[MotionResult, ...]
    trajectories: Mapping[str, Trajectory] = field(default_factory=dict)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the motions that broke the head rule (the headline)."""
        return self.failed_by(criteria.HEAD)

    def failed_by(self, criterion: str) -> tuple[str, ...]:
        """Names of the motions that broke ``criterion`` (``simxr_eval.core.criteria``)."""
        return failed_episodes([m.episode for m in self.motions], criterion)

    @property
    def success_rate(self) -> float:
        """Fraction of motions that met the head rule."""
        return self.summary()['success_rate']

    @property
    def time_up_fraction(self) -> float:
        """Fraction of the motions' total time before their head-rule failures."""
        total = sum(m.duration_s for m in self.motions)
        return sum(min(m.time_up_s, m.duration_s) for m in self.motions) / total \
            if total > 0 else float('nan')

    def summary(self) -> dict[str, float]:
        """Headline figures (``simxr_eval``'s summary) and the fraction of time up."""
        return {**aggregate([m.episode for m in self.motions]).summary(),
                'time_up_fraction': self.time_up_fraction}

    def as_dict(self) -> dict:
        """Summary, per-joint and per-motion results (JSON-serializable)."""
        pooled = aggregate([m.episode for m in self.motions])
        return {'summary': self.summary(), 'per_joint': pooled.per_joint_dict(),
                'motions': [m.as_dict() for m in self.motions]}


def reference_speed(track: ReferenceTrack) -> float:
    """Return the mean horizontal speed (m/s) of ``track``'s pelvis."""
    return float(np.linalg.norm(track.body_lin_vel[:, 0, :2], axis=-1).mean())


def by_collection(result: EvalResult) -> dict[str, EvalResult]:
    """Split ``result`` by the collection a motion's name starts with (``dataset-1_...``)."""
    parts: dict[str, list] = {}
    for m in result.motions:
        parts.setdefault(m.name.split('_', 1)[0] if '_' in m.name else '', []).append(m)
    return {c: EvalResult(tuple(ms)) for c, ms in sorted(parts.items())}


def by_kind(result: EvalResult) -> dict[str, EvalResult]:
    """Split ``result`` into 'in place' and 'locomotion' motions (the module docstring)."""
    parts: dict[str, list] = {}
    for m in result.motions:
        kind = 'locomotion' if m.reference_speed_mps >= LOCOMOTION_SPEED_MPS else 'in place'
        parts.setdefault(kind, []).append(m)
    return {k: EvalResult(tuple(ms)) for k, ms in sorted(parts.items())}


def metrics_config(env: ImitationEnv) -> MetricsConfig:
    """Return the scoring settings of ``env``'s humanoid (rate, height scale)."""
    h = env.config.humanoid
    return MetricsConfig(rate_hz=h.control_rate_hz, height_scale=h.height_scale)


def evaluate(policy: Policy, env: ImitationEnv, names: tuple[str, ...] | None = None,
             record: Collection[str] = (),
             progress: Callable[[int, int], None] | None = None) -> EvalResult:
    """
    Play every motion of ``names`` (default: the env's library) once; see the module.

    ``env`` must be built with ``auto_reset=False``; its ``num_envs`` environments play the
    motions as slots (``core/eval_play.py``). ``policy`` maps observations (N, D) to actions
    (N, 69). The motions named in ``record`` keep their simulated trajectory (for videos).
    ``progress(done, total)`` hears each motion that ends. Results keep the order of
    ``names``.
    """
    names = env.names if names is None else tuple(names)
    index = {n: i for i, n in enumerate(env.names)}
    config = metrics_config(env)
    results: dict[int, MotionResult] = {}
    trajectories: dict[str, Trajectory] = {}

    def finish(played: PlayedMotion) -> None:
        name, ticks = env.names[played.motion], played.ticks
        episode = evaluate_episode(
            played.sim_pos[:ticks], played.ref_pos[:ticks], sim_quat=played.sim_quat[:ticks],
            contact=played.contact[:ticks],
            failed_at=None if played.diverged_at < 0 else played.diverged_at, name=name,
            config=config)
        results[played.motion] = MotionResult(
            name, played.last / config.rate_hz, episode,
            reference_speed(env.tracks[played.motion].track))
        if played.poses:
            trajectories[name] = Trajectory(*(np.array(p) for p in zip(*played.poses)))
        if progress is not None:
            progress(len(results), len(names))

    motions = [index[n] for n in names]
    play_motions(policy, env, motions, {index[n] for n in record if n in index}, finish)
    return EvalResult(tuple(results[m] for m in motions), trajectories)
