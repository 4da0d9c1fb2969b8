"""
The imitation training environment: N humanoids in batch following reference motions.

Each environment follows one reference track of a ``MotionLibrary``. A tick:

1. the action (N, 69) becomes PD targets: ``residual``: reference hinge angles of the next
   frame + ``residual_scale * a`` (a = 0 is the PD-only baseline); ``absolute``: PHC's
   ``scale * a`` with ``scale = min(1.2 * max |limit|, pi)`` per 3-DoF joint;
2. ``BatchPhysics`` runs one control tick for every environment;
3. reward terms and termination are computed against the reference frame of the new tick;
4. finished environments are reset (``auto_reset``) at a random frame of a motion drawn from
   the sampler, with the reference pose *and velocities*, and the observation for the next
   frame of the reference is returned.

Episodes terminate on reference distance or divergence and are truncated at the motion's
last frame or after ``max_episode_ticks``; for truncated environments ``final_obs`` holds
the observation before the reset, to bootstrap the value from.

No force other than the PD actuators acts on the humanoid: this environment has no
non-physical training aid (no root support, no residual force).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from simxr_policy.core import observations as obs_lib, reward as reward_lib, termination
from simxr_policy.core.sampler import HardNegativeSampler
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.batch import BatchPhysics
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.motion.rotations import quat_to_mat
from simxr_sim.core.reference import MotionLibrary, ReferenceTrack
from simxr_sim.errors import ResetError

ACTION_MODES = ('residual', 'absolute')


@dataclass(frozen=True)
class EnvConfig:
    """
    Settings of the imitation environment.

    Fields:
        num_envs: environments stepped in batch.
        num_workers: physics threads of MuJoCo's batch pool, the caller's included (0: the
            CPU count; 1: no pool).
        max_distance: termination distance of any body from the reference (m).
        max_episode_ticks: tick budget of an episode (None: until the motion ends).
        action_mode: 'residual' (over the reference pose) or 'absolute' (PHC).
        residual_scale: rad per unit action in residual mode.
        target_lead_s: in residual mode, the PD target leads the reference by this many
            seconds of its hinge velocity (``q_ref + lead * dq_ref``). A position actuator's
            damping ``kv dq`` makes it lag a moving target by ``kv / kp`` (0.1 s for every
            joint here); the lead pays that back (a target velocity, in the only form the
            actuator takes). 0: the reference pose alone, PHC's target.
        tracked_bodies: bodies in the goal (empty: all 24).
        future_ticks: further reference frames in the observation, as ticks ahead of the
            current one (the goal is 1 tick ahead; e.g. (5, 15): a sixth and a half second
            ahead), each increasing and above 1; clamped to the motion's last frame.
        random_start: start episodes at a uniformly random frame (else frame 0).
        humanoid: the model and integration settings.
        reward: the reward terms.

    """

    num_envs: int = 64
    num_workers: int = 0
    max_distance: float = termination.TRAIN_DISTANCE
    max_episode_ticks: int | None = 300
    action_mode: str = 'residual'
    residual_scale: float = 0.5
    target_lead_s: float = 0.0
    tracked_bodies: tuple[str, ...] = ()
    future_ticks: tuple[int, ...] = ()
    random_start: bool = True
    humanoid: HumanoidConfig = field(default_factory=HumanoidConfig)
    reward: reward_lib.RewardConfig = field(default_factory=reward_lib.RewardConfig)

    def __post_init__(self) -> None:
        """Check sizes, the action mode and the body names."""
        if self.num_envs < 1 or self.num_workers < 0:
            raise PolicyConfigError(f'EnvConfig.num_envs = {self.num_envs} must be >= 1 and '
                                    f'num_workers = {self.num_workers} >= 0')
        if self.action_mode not in ACTION_MODES:
            raise PolicyConfigError(f'EnvConfig.action_mode = {self.action_mode!r}; use one of '
                                    f'{", ".join(ACTION_MODES)}')
        if not self.max_distance > 0.0 or not self.residual_scale > 0.0:
            raise PolicyConfigError('EnvConfig.max_distance and residual_scale must be > 0')
        if not 0.0 <= self.target_lead_s <= 0.2 or (
                self.target_lead_s and self.action_mode != 'residual'):
            raise PolicyConfigError(f'EnvConfig.target_lead_s = {self.target_lead_s} must be '
                                    'in [0, 0.2] s, and 0 unless action_mode is residual')
        if self.max_episode_ticks is not None and self.max_episode_ticks < 1:
            raise PolicyConfigError('EnvConfig.max_episode_ticks must be >= 1 or None')
        ahead = [int(k) for k in self.future_ticks]
        if any(k <= 1 for k in ahead) or ahead != sorted(set(ahead)):
            raise PolicyConfigError(f'EnvConfig.future_ticks = {self.future_ticks!r} must be '
                                    'increasing tick counts above 1, e.g. [5, 15]')
        unknown = [b for b in self.tracked_bodies if b not in smpl.BODY_NAMES]
        if unknown:
            raise PolicyConfigError(f'EnvConfig.tracked_bodies has unknown bodies {unknown}; '
                                    f'valid: {", ".join(smpl.BODY_NAMES)}')

    @property
    def tracked_indices(self) -> np.ndarray:
        """SMPL indices of the tracked bodies."""
        names = self.tracked_bodies or smpl.BODY_NAMES
        return np.array([smpl.body_index(n) for n in names])

    @property
    def obs_size(self) -> int:
        """Size of one observation."""
        return obs_lib.observation_size(len(self.tracked_indices), len(self.future_ticks))


def absolute_action_scale() -> np.ndarray:
    """Return PHC's per-hinge action scale (69,): min(1.2 * max |limit| of the joint, pi)."""
    per_joint = np.minimum(1.2 * smpl.JOINT_RANGES.max(axis=1), np.pi)
    return np.repeat(per_joint, smpl.HINGES_PER_BODY)


_ABSOLUTE_SCALE = absolute_action_scale()


def pd_targets(config: EnvConfig, action: np.ndarray, ref_hinges: np.ndarray,
               ref_hinge_vel: np.ndarray | None = None) -> np.ndarray:
    """
    Return the PD targets (N, 69) in rad of actions (N, 69) for the frame they track.

    ``ref_hinges`` and ``ref_hinge_vel`` (N, 69) are that frame's hinge angles and velocities
    (the velocities only matter with ``config.target_lead_s``).
    """
    if config.action_mode == 'absolute':
        return _ABSOLUTE_SCALE * action
    targets = ref_hinges + config.residual_scale * action
    if config.target_lead_s:
        targets = targets + config.target_lead_s * ref_hinge_vel
    return targets


class _TrackArrays:
    """A reference track and its length (its per-frame arrays live in ``_FrameTable``)."""

    def __init__(self, track: ReferenceTrack) -> None:
        self.track = track
        self.num_frames = track.num_frames


class _FrameTable:
    """
    Every track's per-frame arrays back to back, rotation matrices precomputed.

    A batch of (motion, frame) pairs is then one gather per array, with no loop over
    motions. The reset arrays are those of ``ReferenceTrack.reset_state`` (tested).
    """

    def __init__(self, tracks: list[ReferenceTrack]) -> None:
        self.num_frames = np.array([t.num_frames for t in tracks], dtype=np.int64)
        self.start = np.concatenate([[0], np.cumsum(self.num_frames)[:-1]]).astype(np.int64)

        def cat(get: Callable[[ReferenceTrack], np.ndarray]) -> np.ndarray:
            return np.concatenate([get(t) for t in tracks])
        self.pos, self.lin_vel = cat(lambda t: t.body_pos), cat(lambda t: t.body_lin_vel)
        self.ang_vel, self.hinge = cat(lambda t: t.body_ang_vel), cat(lambda t: t.hinge_pos)
        self.rot = quat_to_mat(cat(lambda t: t.body_quat))
        self.root_trans = cat(lambda t: t.motion.root_trans)
        self.root_quat = cat(lambda t: t.motion.local_quats[:, 0])
        self.hinge_vel = cat(lambda t: t.hinge_vel)

    def rows(self, motion: np.ndarray, frames: np.ndarray) -> np.ndarray:
        """Table rows of ``frames`` of ``motion`` (clamped to each motion's last frame)."""
        return self.start[motion] + np.minimum(frames, self.num_frames[motion] - 1)

    def reset_arrays(self, motion: np.ndarray, frames: np.ndarray) -> dict[str, np.ndarray]:
        """``BatchPhysics.reset`` arrays of ``frames`` of ``motion``; ResetError if absent."""
        bad = (frames < 0) | (frames >= self.num_frames[motion])
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ResetError(f'motion {int(motion[k])} has frames 0..'
                             f'{self.num_frames[motion[k]] - 1}; frame {int(frames[k])} does '
                             'not exist')
        r = self.start[motion] + frames
        return {'root_pos': self.root_trans[r], 'root_quat': self.root_quat[r],
                'joint_pos': self.hinge[r], 'root_lin_vel': self.lin_vel[r, 0],
                'root_ang_vel': self.ang_vel[r, 0], 'joint_vel': self.hinge_vel[r]}


@dataclass
class StepOutput:
    """
    Result of one batched tick (arrays with a leading (N,) axis).

    Fields:
        obs: observations for the next action (after resets, if any).
        reward: total reward of the tick.
        terms: reward terms by name.
        terminated: the episode failed (reference distance or divergence).
        truncated: the episode ended without failing (motion end or tick budget).
        final_obs: observations before the reset, for truncated environments (else zeros).
        distance: largest body distance from the reference after the tick (m).
        motion: motion index the tick was taken on.
        episode_ticks, episode_return: ticks and summed reward of each environment's
            episode up to this tick, before any reset (the figures of a finished episode,
            whatever rollout or iteration it started in).

    """

    obs: np.ndarray
    reward: np.ndarray
    terms: dict[str, np.ndarray]
    terminated: np.ndarray
    truncated: np.ndarray
    final_obs: np.ndarray
    distance: np.ndarray
    motion: np.ndarray
    episode_ticks: np.ndarray
    episode_return: np.ndarray


def body_frame(state: HumanoidStateArrays) -> obs_lib.BodyFrame:
    """Batched kinematics of a stacked ``BatchPhysics`` state."""
    rot = quat_to_mat(state.body_quat) if state.body_mat is None else state.body_mat
    return obs_lib.BodyFrame(pos=state.body_pos, rot=rot, lin_vel=state.body_lin_vel,
                             ang_vel=state.body_ang_vel)


class ImitationEnv:
    """Batched imitation environment over a motion library (see the module docstring)."""

    def __init__(self, config: EnvConfig, library: MotionLibrary,
                 sampler: HardNegativeSampler | None = None, auto_reset: bool = True) -> None:
        """Build the physics batch; call ``reset_all`` (or ``reset``) before stepping."""
        self.config = config
        self.library = library
        self.names = library.names
        self.tracks = [_TrackArrays(library[n]) for n in self.names]
        self._table = _FrameTable([t.track for t in self.tracks])
        self.sampler = sampler or HardNegativeSampler(self.names)
        if self.sampler.names != self.names:
            raise PolicyConfigError('the sampler and the library list different motions')
        self.auto_reset = auto_reset
        n = config.num_envs
        self.physics = BatchPhysics(n, config.humanoid, num_workers=config.num_workers or None)
        self.motion = np.zeros(n, dtype=np.int64)
        self.frame = np.zeros(n, dtype=np.int64)
        self.ticks = np.zeros(n, dtype=np.int64)
        self.returns = np.zeros(n)  # summed reward of each running episode
        self._bodies = config.tracked_indices
        #: termination distance (m) of the next ticks: a trainer's curriculum may change it
        self.max_distance = config.max_distance
        self.state = self.physics.read_state()

    def close(self) -> None:
        """Free the physics batch and its threads."""
        self.physics.close()

    def __enter__(self) -> 'ImitationEnv':
        """Use as a context manager that frees the physics."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Free the physics."""
        self.close()

    @property
    def num_envs(self) -> int:
        """Return the number of environments."""
        return self.config.num_envs

    # --- references -----------------------------------------------------------------------
    def reference(self, frames: np.ndarray, motion: np.ndarray | None = None
                  ) -> obs_lib.BodyFrame:
        """Return the reference kinematics (N, ...) at ``frames`` (clamped to the last frame)."""
        t = self._table
        rows = t.rows(self.motion if motion is None else motion, frames)
        return obs_lib.BodyFrame(pos=t.pos[rows], rot=t.rot[rows], lin_vel=t.lin_vel[rows],
                                 ang_vel=t.ang_vel[rows])

    def reference_hinges(self, frames: np.ndarray, motion: np.ndarray | None = None
                         ) -> np.ndarray:
        """Return the reference hinge angles (N, 69) at ``frames`` (clamped)."""
        rows = self._table.rows(self.motion if motion is None else motion, frames)
        return self._table.hinge[rows]

    # --- episodes -------------------------------------------------------------------------
    def reset(self, env_ids: np.ndarray, motion: np.ndarray, frames: np.ndarray) -> None:
        """Put environments ``env_ids`` on ``frames`` of motions ``motion`` (indices)."""
        env_ids = np.asarray(env_ids, dtype=np.int64)
        if len(env_ids) == 0:
            return
        motion = np.asarray(motion, dtype=np.int64)
        frames = np.asarray(frames, dtype=np.int64)
        self.physics.reset(env_ids, **self._table.reset_arrays(motion, frames))
        self.motion[env_ids], self.frame[env_ids], self.ticks[env_ids] = motion, frames, 0
        self.returns[env_ids] = 0.0

    def branch(self, snapshot: np.ndarray, motion: int, frame: int) -> np.ndarray:
        """
        Put every environment into one physics ``snapshot`` on ``frame`` of ``motion``.

        The environments then diverge by the actions they are given (a sampling-based
        tracker's candidates); returns the observations (N, D).
        """
        everyone = np.arange(self.num_envs)
        self.physics.restore(everyone, snapshot)
        self.motion[:], self.frame[:], self.ticks[:], self.returns[:] = motion, frame, 0, 0.0
        self.state = self.physics.read_state()
        return self.observe()

    def sample_starts(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Draw ``n`` (motion, start frame) pairs from the sampler."""
        motion = self.sampler.sample(rng, n)
        if not self.config.random_start:
            return motion, np.zeros(n, dtype=np.int64)
        last = self._table.num_frames[motion] - 1
        frames = np.floor(rng.random(n) * np.maximum(last, 1)).astype(np.int64)
        return motion, frames

    def reset_all(self, rng: np.random.Generator) -> np.ndarray:
        """Reset every environment at sampled starts; return the observations."""
        motion, frames = self.sample_starts(rng, self.num_envs)
        self.reset(np.arange(self.num_envs), motion, frames)
        self.state = self.physics.read_state()
        return self.observe()

    def observe(self, env_ids: np.ndarray | None = None) -> np.ndarray:
        """
        Observations (N, D) of the current state against the next reference frame.

        With ``env_ids`` (K,), only those environments' rows (K, D), the same values.
        """
        sim, frame, motion = body_frame(self.state), self.frame, self.motion
        if env_ids is not None:
            sim = obs_lib.BodyFrame(pos=sim.pos[env_ids], rot=sim.rot[env_ids],
                                    lin_vel=sim.lin_vel[env_ids], ang_vel=sim.ang_vel[env_ids])
            frame, motion = frame[env_ids], motion[env_ids]
        future = tuple(self.reference(frame + k, motion) for k in self.config.future_ticks)
        return obs_lib.observation(sim, self.reference(frame + 1, motion), self._bodies, future)

    # --- ticks ----------------------------------------------------------------------------
    def targets(self, action: np.ndarray) -> np.ndarray:
        """Map actions (N, 69) to PD targets in rad (N, 69) for the next reference frame."""
        rows = self._table.rows(self.motion, self.frame + 1)
        return pd_targets(self.config, action, self._table.hinge[rows],
                          self._table.hinge_vel[rows])

    def step(self, action: np.ndarray, rng: np.random.Generator,
             env_ids: np.ndarray | None = None) -> StepOutput:
        """Run one tick for every environment, or for ``env_ids`` (see ``step_targets``)."""
        return self.step_targets(self.targets(np.asarray(action, dtype=np.float64)), rng,
                                 env_ids)

    def step_targets(self, targets: np.ndarray, rng: np.random.Generator,
                     env_ids: np.ndarray | None = None) -> StepOutput:
        """
        Run one tick from PD targets (N, 69) in rad (a policy that outputs targets).

        With ``env_ids`` only those environments tick (physics, frame, tick count, return,
        end and reset); the others keep their state, and their rows of the output describe it.
        """
        ticking = np.ones(self.num_envs, dtype=bool)
        if env_ids is None:
            diverged = self.physics.step(np.asarray(targets, dtype=np.float64))
        else:
            ticking[:] = False
            ticking[np.asarray(env_ids, dtype=np.int64)] = True
            diverged = self.physics.step(np.asarray(targets, dtype=np.float64), env_ids)
        self.frame += ticking
        self.ticks += ticking
        self.state = state = self.physics.read_state()
        sim = body_frame(state)
        ref = self.reference(self.frame)
        terms = reward_lib.reward_terms(sim, ref, state.joint_torque, state.joint_vel,
                                        self.config.reward)
        distance = termination.max_body_distance(sim.pos, ref.pos)
        failed = (distance > self.max_distance) | diverged
        num_frames = self._table.num_frames[self.motion]
        trunc = termination.truncated(self.frame, num_frames, self.ticks,
                                      self.config.max_episode_ticks) & ~failed
        obs = self.observe()
        final_obs = np.where(trunc[:, None], obs, 0.0)
        motion = self.motion.copy()
        reward = reward_lib.total_reward(terms)
        self.returns += np.where(ticking, reward, 0.0)
        episode_ticks, episode_return = self.ticks.copy(), self.returns.copy()
        done = np.flatnonzero((failed | trunc) & ticking)
        if self.auto_reset and len(done):
            m, f = self.sample_starts(rng, len(done))
            self.reset(done, m, f)
            self.state = self.physics.read_state()
            obs[done] = self.observe(done)
        return StepOutput(obs=obs, reward=reward, terms=terms, terminated=failed,
                          truncated=trunc, final_obs=final_obs, distance=distance,
                          motion=motion, episode_ticks=episode_ticks,
                          episode_return=episode_return)
