"""
Sampling-based tracking of a reference motion, with a policy as the proposal.

The imitator trained by PPO lags behind walking references and falls within about a second
and a half; PPO on these 2 cores gathers a few million ticks an hour, far from the billions a
GPU gives PHC. A sampling-based controller turns compute into tracking without learning
(SAMCON, Liu et al., SIGGRAPH 2010; MPC by predictive sampling): from the current state,
``num_samples`` copies of the humanoid each play the policy's actions plus Gaussian noise
for ``window_ticks`` ticks, then the policy alone for ``lookahead_ticks`` more; the copy with
the highest tracking reward over both (and the fewest ticks beyond ``fail_distance_m``) is
kept, only its window is committed, and the search starts again from the end of that window.
Candidate 0 is always the policy itself, so the tracker never does worse than its proposal
over a window's horizon.

The committed (observation, action) pairs are demonstrations: the actions that kept *this*
physics on the reference, in states next to the policy's own, to learn from by supervision
(``core/demos.py``). Only the PD actuators act on the humanoid: no force is added.

Cost: ``num_samples * (window + lookahead) / window`` physics ticks per committed tick
(64 x 15 / 3 = 320 with the defaults); one walk of 6.6 s takes about 60 k ticks.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.termination import EVAL_DISTANCE
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl

Policy = Callable[[np.ndarray], np.ndarray]
SELECTIONS = ('best', 'average')


@dataclass(frozen=True)
class TrackerConfig:
    """
    Settings of the sampling-based tracker.

    Fields:
        num_samples: candidate action sequences per window (the environments of the batch;
            candidate 0 is the policy's own actions).
        window_ticks: control ticks committed per window.
        lookahead_ticks: ticks of the policy alone after each window, scored, not committed
            (a candidate that looks good now but falls soon after loses).
        noise_std: standard deviation of the Gaussian added to the policy's actions (action
            units: ``residual_scale`` rad each in residual mode).
        fail_distance_m: a tick with any body farther than this from the reference costs
            ``fail_penalty``; the committed path succeeds if it never gets that far.
        fail_penalty: that cost, in reward units (a tick's tracking reward is at most 1).
        backtrack_windows: windows gone back after a failure.
        max_retries: searches again after failures, per motion.
        retry_noise_gain: the noise grows by this factor at each retry.
        max_ticks: track at most this many ticks of a motion (None: to its last frame).
        selection: 'best' (SAMCON: the candidate with the highest return is committed) or
            'average' (MPPI: the candidates' noise averaged with weights
            ``exp(return / (temperature * std of the returns))``, played and committed: far
            less of the search's noise in the committed actions).
        temperature: the averaging's temperature, in standard deviations of the returns.
        seed: seeds the noise.

    """

    num_samples: int = 64
    window_ticks: int = 3
    lookahead_ticks: int = 12
    noise_std: float = 0.3
    fail_distance_m: float = EVAL_DISTANCE
    fail_penalty: float = 5.0
    backtrack_windows: int = 3
    max_retries: int = 12
    retry_noise_gain: float = 1.15
    max_ticks: int | None = None
    selection: str = 'best'
    temperature: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        """Check counts and scales."""
        if self.num_samples < 2 or self.window_ticks < 1 or self.lookahead_ticks < 0:
            raise PolicyConfigError('TrackerConfig: num_samples >= 2, window_ticks >= 1 and '
                                    'lookahead_ticks >= 0')
        if self.selection not in SELECTIONS or not self.temperature > 0.0:
            raise PolicyConfigError(f'TrackerConfig.selection must be one of {SELECTIONS} and '
                                    f'temperature > 0, got {self.selection!r}, '
                                    f'{self.temperature}')
        if self.max_ticks is not None and self.max_ticks < 1:
            raise PolicyConfigError('TrackerConfig.max_ticks must be >= 1 or None')
        if self.backtrack_windows < 1 or self.max_retries < 0 or \
                not self.retry_noise_gain >= 1.0:
            raise PolicyConfigError('TrackerConfig: backtrack_windows >= 1, max_retries >= 0, '
                                    'retry_noise_gain >= 1')
        if not (self.noise_std > 0.0 and self.fail_distance_m > 0.0 and
                self.fail_penalty >= 0.0):
            raise PolicyConfigError('TrackerConfig: noise_std and fail_distance_m must be > 0, '
                                    'fail_penalty >= 0')


@dataclass(frozen=True)
class TrackedMotion:
    """
    The committed path of one motion.

    Fields:
        name: the motion's name.
        observations: (T, D) float32 observations along the path (before each action).
        actions: (T, 69) float32 actions taken (the policy's plus the kept noise).
        distances: (T,) largest body distance from the reference after each tick (m).
        sim_ticks: physics ticks spent (every candidate's, retries included).
        retries: windows searched again after a failure (see :func:`track`).

    """

    name: str
    observations: np.ndarray
    actions: np.ndarray
    distances: np.ndarray
    sim_ticks: int
    retries: int = 0

    def first_failure(self, distance_m: float = EVAL_DISTANCE) -> int:
        """Index of the first tick ``distance_m`` or farther away (the length if none)."""
        far = np.flatnonzero(self.distances >= distance_m)
        return int(far[0]) if len(far) else len(self.distances)

    def success(self, distance_m: float = EVAL_DISTANCE) -> bool:
        """Whether no body got ``distance_m`` or farther from the reference."""
        return bool(len(self.distances)) and \
            self.first_failure(distance_m) == len(self.distances)


def tracker_env_config(env: EnvConfig, config: TrackerConfig) -> EnvConfig:
    """Return the environment a tracker needs: one per candidate, no termination."""
    return replace(env, num_envs=config.num_samples, max_distance=1e3,
                   max_episode_ticks=None, random_start=False)


def _play(env: ImitationEnv, policy: Policy, obs: np.ndarray, ticks: int,
          noise: np.ndarray | None, config: TrackerConfig
          ) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray], np.ndarray]:
    """
    Play ``ticks`` ticks; return (obs, [obs], [actions], distances (ticks, N)), costs added.

    A candidate whose physics diverged was put back with zero velocities by the batch, a
    state no actuator can reach: its return becomes -inf and its distance inf, so it is
    never kept (a search where every candidate diverged counts as a failure).
    """
    seen, taken, dist = [], [], np.zeros((ticks, env.num_envs))
    for t in range(ticks):
        action = policy(obs) + (0.0 if noise is None else noise[t])
        seen.append(obs)
        taken.append(action)
        out = env.step(action, None)
        obs, dist[t] = out.obs, np.where(out.terminated, np.inf, out.distance)
        env.returns -= config.fail_penalty * (out.distance >= config.fail_distance_m)
        env.returns[out.terminated] = -np.inf
    return obs, seen, taken, dist


@dataclass(frozen=True)
class _Window:
    """One committed window: where it started and what the kept candidate did."""

    snapshot: np.ndarray
    frame: int
    observations: list[np.ndarray]
    actions: list[np.ndarray]
    distances: np.ndarray


@dataclass(frozen=True)
class Candidates:
    """
    One search's candidates, all started from the same state.

    Fields:
        noise: (ticks, K, 69) the noise each candidate added in the window (candidate 0's
            is zero).
        returns: (K,) tracking reward over the window and the look-ahead, fail costs
            included; -inf for a candidate whose physics diverged.
        observations: per window tick, (K, D) observations before the action.
        actions: per window tick, (K, 69) actions played.
        distances: (ticks, K) largest body distance after each window tick (m; inf after a
            divergence).
        ends: each candidate's physics snapshot at the end of the window.
        spent: physics ticks spent.

    """

    noise: np.ndarray
    returns: np.ndarray
    observations: list[np.ndarray]
    actions: list[np.ndarray]
    distances: np.ndarray
    ends: list[np.ndarray]
    spent: int


def draw_candidates(env: ImitationEnv, policy: Policy, motion: int, snapshot: np.ndarray,
                    frame: int, ticks: int, last: int, noise_std: float,
                    rng: np.random.Generator, config: TrackerConfig) -> Candidates:
    """
    Play every candidate from ``snapshot`` on ``frame``: a window of ``ticks``, then look ahead.

    Candidate k plays the policy's actions plus Gaussian noise of ``noise_std`` (none for
    k = 0) for the window, then the policy alone for ``lookahead_ticks`` (fewer near the
    motion's last frame ``last``); ``env.returns`` then holds what :attr:`returns` holds.
    """
    obs = env.branch(snapshot, motion, frame)
    noise = rng.normal(0.0, noise_std, (ticks, env.num_envs, smpl.NUM_DOF))
    noise[:, 0] = 0.0
    obs, seen, taken, dist = _play(env, policy, obs, ticks, noise, config)
    ends = [env.physics.snapshot(i) for i in range(env.num_envs)]
    ahead = min(config.lookahead_ticks, last - frame - ticks)
    _play(env, policy, obs, ahead, None, config)
    return Candidates(noise, env.returns.copy(), seen, taken, dist, ends,
                      env.num_envs * (ticks + ahead))


def _search(env: ImitationEnv, policy: Policy, motion: int, start: _Window, ticks: int,
            last: int, noise_std: float, rng: np.random.Generator, config: TrackerConfig
            ) -> tuple[_Window, np.ndarray, int]:
    """
    Search one window from ``start`` (``last``: the final frame).

    Return the kept candidate, its end snapshot and the ticks spent.
    """
    drawn = draw_candidates(env, policy, motion, start.snapshot, start.frame, ticks, last,
                            noise_std, rng, config)
    seen, taken, dist, ends, spent = (drawn.observations, drawn.actions, drawn.distances,
                                      drawn.ends, drawn.spent)
    if config.selection == 'average':
        # MPPI: the candidates' noise weighted by exp(return / temperature), then played.
        returns = drawn.returns
        finite = np.isfinite(returns)
        spread = float(returns[finite].std()) if finite.any() else 0.0
        scaled = (returns - returns.max()) / (config.temperature * max(spread, 1e-9))
        weights = np.exp(np.where(finite, scaled, -np.inf)) if finite.any() else \
            np.eye(env.num_envs)[0]
        weights = weights / weights.sum()
        mean = np.einsum('k,tkd->td', weights, drawn.noise)
        obs = env.branch(start.snapshot, motion, start.frame)
        obs, seen, taken, dist = _play(env, policy, obs, ticks,
                                       np.broadcast_to(mean[:, None], drawn.noise.shape),
                                       config)
        ends, best, spent = [env.physics.snapshot(0)], 0, spent + env.num_envs * ticks
    else:
        best = int(np.argmax(drawn.returns))
    kept = _Window(start.snapshot, start.frame, [o[best] for o in seen],
                   [a[best] for a in taken], dist[:, best])
    return kept, ends[best], spent


def track(env: ImitationEnv, policy: Policy, motion: int,
          config: TrackerConfig = TrackerConfig(),
          progress: Callable[[int, int], None] | None = None) -> TrackedMotion:
    """
    Track motion ``motion`` (an index of ``env``'s library) from its first frame to its last.

    ``env`` must come from :func:`tracker_env_config` (``num_samples`` environments, no
    auto-reset); ``policy`` maps observations (N, D) to actions (N, 69). When even the kept
    candidate of a window gets ``fail_distance_m`` away, the search goes back
    ``backtrack_windows`` windows and draws again with ``retry_noise_gain`` times the noise,
    at most ``max_retries`` times a motion (SAMCON's restarts); then it goes on regardless.
    """
    if env.num_envs != config.num_samples or env.auto_reset:
        raise PolicyConfigError(f'the tracker needs {config.num_samples} environments without '
                                'auto-reset (tracker_env_config)')
    rng = np.random.default_rng(config.seed)
    last = int(env.tracks[motion].num_frames) - 1
    if config.max_ticks is not None:
        last = min(last, config.max_ticks)
    env.reset(np.arange(env.num_envs), np.full(env.num_envs, motion),
              np.zeros(env.num_envs, dtype=np.int64))
    committed: list[_Window] = []
    start = _Window(env.physics.snapshot(0), 0, [], [], np.zeros(0))
    spent = retries = 0
    while start.frame < last:
        noise_std = config.noise_std * config.retry_noise_gain ** retries
        kept, end, ticks = _search(env, policy, motion, start,
                                   min(config.window_ticks, last - start.frame), last,
                                   noise_std, rng, config)
        spent += ticks
        if kept.distances.max() >= config.fail_distance_m and retries < config.max_retries \
                and committed:
            retries += 1
            back = min(config.backtrack_windows, len(committed))
            start = committed[-back]
            del committed[-back:]
            continue
        committed.append(kept)
        start = _Window(end, kept.frame + len(kept.actions), [], [], np.zeros(0))
        if progress is not None:
            progress(start.frame, last)
    return TrackedMotion(
        env.tracks[motion].track.name,
        np.asarray([o for w in committed for o in w.observations], np.float32),
        np.asarray([a for w in committed for a in w.actions], np.float32),
        np.concatenate([w.distances for w in committed]) if committed else np.zeros(0),
        spent, retries)
