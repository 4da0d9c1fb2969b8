"""
Evaluation of a policy on a motion set: success, time up, E_g-mpjpe, E_mpjpe, E_acc, E_vel.

Every motion is played once from frame 0 to its end with the policy's *deterministic*
action, no exploration noise and no force other than the PD actuators. A motion fails at the
first tick where any body is farther than ``max_distance`` (0.5 m, PHC's evaluation rule)
from the reference; it succeeds if it reaches the last frame. Errors use the paper's 11
joints (``smpl.METRIC_BODIES``) over the frames before a failure:

- E_g-mpjpe: mean global joint position error (mm);
- E_mpjpe: the same with positions relative to the head (the paper's device-relative one);
- E_vel (mm/frame) and E_acc (mm/frame^2): errors of x[t+1]-x[t] and x[t-1]-2x[t]+x[t+1].

Averages over motions weight each motion by its evaluated frames (PHC concatenates).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Callable, Collection, Mapping

import numpy as np

from simxr_policy.core.env import ImitationEnv
from simxr_sim.core.humanoid import smpl

Policy = Callable[[np.ndarray], np.ndarray]
_METRIC = np.array([smpl.body_index(n) for n in smpl.METRIC_BODIES])
_HEAD = smpl.METRIC_BODIES.index(smpl.HEAD_BODY)


@dataclass(frozen=True)
class MotionResult:
    """Evaluation of one motion (errors in mm, mm/frame, mm/frame^2)."""

    name: str
    success: bool
    time_up_s: float
    duration_s: float
    frames: int
    g_mpjpe: float
    mpjpe: float
    vel: float
    acc: float


@dataclass(frozen=True)
class Trajectory:
    """The simulated humanoid of one evaluated motion, per tick until it failed (m, wxyz, rad)."""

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
        """Names of the motions that failed."""
        return tuple(m.name for m in self.motions if not m.success)

    @property
    def success_rate(self) -> float:
        """Fraction of motions played to the end."""
        return float(np.mean([m.success for m in self.motions]))

    @property
    def mean_time_up_s(self) -> float:
        """Mean time before failure (s); a success counts its full duration."""
        return float(np.mean([m.time_up_s for m in self.motions]))

    def _weighted(self, key: str) -> float:
        w = np.array([m.frames for m in self.motions], dtype=np.float64)
        v = np.array([getattr(m, key) for m in self.motions])
        ok = np.isfinite(v) & (w > 0)
        return float(np.sum(v[ok] * w[ok]) / np.sum(w[ok])) if ok.any() else float('nan')

    def summary(self) -> dict[str, float]:
        """Headline figures."""
        return {'success_rate': self.success_rate, 'mean_time_up_s': self.mean_time_up_s,
                'g_mpjpe_mm': self._weighted('g_mpjpe'), 'mpjpe_mm': self._weighted('mpjpe'),
                'vel_mm': self._weighted('vel'), 'acc_mm': self._weighted('acc'),
                'num_motions': len(self.motions), 'num_failed': len(self.failed)}

    def as_dict(self) -> dict:
        """Summary and per-motion results (JSON-serializable)."""
        return {'summary': self.summary(), 'motions': [asdict(m) for m in self.motions]}


def _errors(sim: np.ndarray, ref: np.ndarray) -> tuple[float, float, float, float]:
    """(g-mpjpe, head-relative mpjpe, vel, acc) in mm for (T, 11, 3) positions in m."""
    if len(sim) == 0:
        return (float('nan'),) * 4
    g = np.linalg.norm(sim - ref, axis=-1).mean()
    rel = np.linalg.norm((sim - sim[:, _HEAD:_HEAD + 1]) - (ref - ref[:, _HEAD:_HEAD + 1]),
                         axis=-1).mean()
    vel = np.linalg.norm(np.diff(sim, axis=0) - np.diff(ref, axis=0), axis=-1).mean() \
        if len(sim) > 1 else float('nan')
    acc = np.linalg.norm(np.diff(sim, 2, axis=0) - np.diff(ref, 2, axis=0), axis=-1).mean() \
        if len(sim) > 2 else float('nan')
    return tuple(1000.0 * float(x) for x in (g, rel, vel, acc))


def evaluate(policy: Policy, env: ImitationEnv, names: tuple[str, ...] | None = None,
             record: Collection[str] = ()) -> EvalResult:
    """
    Play every motion of ``names`` (default: the env's library) once; see the module.

    ``env`` must be built with ``auto_reset=False``; it runs ``env.num_envs`` motions at a
    time. ``policy`` maps observations (N, D) to actions (N, 69). The motions named in
    ``record`` keep their simulated trajectory (for videos).
    """
    names = env.names if names is None else names
    trajectories: dict[str, Trajectory] = {}
    index = {n: i for i, n in enumerate(env.names)}
    rate = env.config.humanoid.control_rate_hz
    results = []
    for start in range(0, len(names), env.num_envs):
        chunk = [index[n] for n in names[start:start + env.num_envs]]
        k = len(chunk)
        motion = np.array(chunk + [chunk[0]] * (env.num_envs - k))
        env.reset(np.arange(env.num_envs), motion, np.zeros(env.num_envs, dtype=np.int64))
        env.state = env.physics.read_state()
        obs = env.observe()
        last = np.array([env.tracks[m].num_frames - 1 for m in motion])
        alive = np.ones(env.num_envs, dtype=bool)
        alive[k:] = False
        ticks_up = np.zeros(env.num_envs, dtype=np.int64)
        sims, refs = [], []
        kept = [j for j, m in enumerate(chunk) if env.names[m] in record]
        poses: list[tuple[np.ndarray, ...]] = []
        for _ in range(int(last[:k].max())):
            out = env.step(policy(obs), rng=None)
            obs = out.obs
            alive &= ~out.terminated & (env.frame <= last)
            ticks_up += alive
            ref = env.reference(env.frame)
            sims.append(np.where(alive[:, None, None], env.state.body_pos[:, _METRIC], np.nan))
            refs.append(ref.pos[:, _METRIC])
            if kept:
                st = env.state
                poses.append((st.body_pos[kept, 0].copy(), st.body_quat[kept, 0].copy(),
                              st.joint_pos[kept].copy(), env.frame[kept].copy()))
            if not alive.any():
                break
        sim_arr, ref_arr = np.array(sims), np.array(refs)  # (T, N, 11, 3)
        for j, m in enumerate(chunk):
            up = int(ticks_up[j])
            errs = _errors(sim_arr[:up, j], ref_arr[:up, j])
            results.append(MotionResult(
                name=env.names[m], success=bool(up >= last[j]), time_up_s=up / rate,
                duration_s=last[j] / rate, frames=up, g_mpjpe=errs[0], mpjpe=errs[1],
                vel=errs[2], acc=errs[3]))
        for i, j in enumerate(kept):
            up = max(int(ticks_up[j]), 1)
            trajectories[env.names[chunk[j]]] = Trajectory(
                *(np.array([p[q][i] for p in poses[:up]]) for q in range(4)))
    return EvalResult(tuple(results), trajectories)
