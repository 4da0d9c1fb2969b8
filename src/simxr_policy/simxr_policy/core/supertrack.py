"""
SuperTrack's pieces (Fussell et al. 2021): the replay of real ticks, and the two losses.

The loop (``core/train_supertrack.py``) alternates three things, all on the same batched
``ImitationEnv`` and ``ActorCritic`` as PPO, so its policy is an imitator checkpoint like
any other:

1. ``collect``: the policy (its mean plus Gaussian noise of the actor's own std) drives the
   real simulator; every tick's state, PD targets, reference (motion, frame) and episode
   number go into the ``Replay``.
2. The world model (``core/world_model.py``) learns from windows of those real ticks.
3. ``policy_loss``: from real states of the replay, the policy acts for ``policy_window_ticks``
   ticks *inside the world model*, and the distance of the predicted bodies to the reference
   frames is back-propagated through the model into the actor. No reward, no critic: the
   tracking error itself is differentiated, which is why SuperTrack needs fewer ticks of the
   (expensive, here CPU) simulator than a policy gradient.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from simxr_policy.core import observations as obs_lib
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.networks import ActorCritic
from simxr_policy.core.reward import TERMS
from simxr_policy.core.world_model import SimState, state_error, WorldModel, WorldModelConfig
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import quat_to_mat
import torch


@dataclass(frozen=True)
class SuperTrackConfig:
    """
    Settings of SuperTrack training (``TrainConfig.algo = 'supertrack'``).

    Fields:
        world_model: the world model's network, window and loss weights.
        replay_ticks: ticks per environment the replay keeps (the oldest are overwritten);
            its memory is about 2.6 kB x num_envs x replay_ticks.
        collect_ticks: ticks per environment collected per iteration.
        warmup_iterations: first iterations that only collect and fit the world model (the
            policy is not trained through a model that knows nothing yet).
        world_model_updates: world model gradient steps per iteration.
        policy_updates: policy gradient steps per iteration.
        policy_window_ticks: ticks of a policy rollout inside the world model (SuperTrack: 32).
        policy_batch_windows: rollouts per policy gradient step.
        policy_lr: Adam learning rate of the actor.
        w_pos, w_rot, w_vel, w_ang_vel: weights of the tracking loss, as the world model's
            (per m, unitless 6-D, per m/s, per rad/s).
        w_action: weight of the mean squared action (keeps the residual small).
        rollout_noise: the policy's rollouts in the model add noise of the actor's std
            (SuperTrack does, so the policy learns to correct its own perturbations).

    """

    world_model: WorldModelConfig = field(default_factory=WorldModelConfig)
    replay_ticks: int = 1024
    collect_ticks: int = 32
    warmup_iterations: int = 20
    world_model_updates: int = 8
    policy_updates: int = 4
    policy_window_ticks: int = 32
    policy_batch_windows: int = 64
    policy_lr: float = 3e-5
    w_pos: float = 10.0
    w_rot: float = 1.0
    w_vel: float = 0.5
    w_ang_vel: float = 0.05
    w_action: float = 0.01
    rollout_noise: bool = True

    def __post_init__(self) -> None:
        """Check that the windows fit the replay and every count is positive."""
        counts = (self.replay_ticks, self.collect_ticks, self.policy_window_ticks,
                  self.policy_batch_windows)
        if min(counts) < 1 or self.warmup_iterations < 0 or not self.policy_lr > 0.0 or \
                self.world_model_updates < 0 or self.policy_updates < 0:
            raise PolicyConfigError('SuperTrackConfig counts must be >= 1 (updates, warm-up '
                                    '>= 0) and policy_lr > 0')
        longest = max(self.policy_window_ticks, self.world_model.window_ticks)
        if self.replay_ticks < 2 * longest:
            raise PolicyConfigError(f'SuperTrackConfig.replay_ticks = {self.replay_ticks} must '
                                    f'be >= twice the longest window ({longest} ticks)')

    @property
    def tracking_weights(self) -> WorldModelConfig:
        """Return the policy loss' weights in the shape ``state_error`` takes."""
        return WorldModelConfig(w_pos=self.w_pos, w_rot=self.w_rot, w_vel=self.w_vel,
                                w_ang_vel=self.w_ang_vel, w_hinge=0.0, w_hinge_vel=0.0)


_BODY_FIELDS = {'pos': (smpl.NUM_BODIES, 3), 'rot': (smpl.NUM_BODIES, 3, 3),
                'lin_vel': (smpl.NUM_BODIES, 3), 'ang_vel': (smpl.NUM_BODIES, 3),
                'hinge': (smpl.NUM_DOF,), 'hinge_vel': (smpl.NUM_DOF,)}


class Replay:
    """
    The last ``capacity`` ticks of every environment, as a ring of (tick, env) slots.

    Slot (t, e) holds the state environment e was in *before* tick t, the PD targets applied
    in it, the reference (motion, frame) of that state and its episode number. A window of
    L ticks starting at t is usable when the state L ticks later belongs to the same episode.
    """

    def __init__(self, capacity: int, num_envs: int) -> None:
        """Allocate the ring (float32 states)."""
        self.capacity, self.num_envs = capacity, num_envs
        shape = (capacity, num_envs)
        self.fields = {k: np.zeros(shape + s, np.float32) for k, s in _BODY_FIELDS.items()}
        self.targets = np.zeros(shape + (smpl.NUM_DOF,), np.float32)
        self.motion = np.zeros(shape, np.int64)
        self.frame = np.zeros(shape, np.int64)
        self.episode = np.zeros(shape, np.int64)
        self.size = 0   # ticks held
        self.head = 0   # slot of the next tick

    def add(self, env: ImitationEnv, targets: np.ndarray, episode: np.ndarray) -> None:
        """Store the environments' current state with the ``targets`` about to be applied."""
        s, t = env.state, self.head
        rot = quat_to_mat(s.body_quat) if s.body_mat is None else s.body_mat
        self.fields['pos'][t], self.fields['rot'][t] = s.body_pos, rot
        self.fields['lin_vel'][t], self.fields['ang_vel'][t] = s.body_lin_vel, s.body_ang_vel
        self.fields['hinge'][t], self.fields['hinge_vel'][t] = s.joint_pos, s.joint_vel
        self.targets[t], self.episode[t] = targets, episode
        self.motion[t], self.frame[t] = env.motion, env.frame
        self.head = (self.head + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng: np.random.Generator, length: int, batch: int
               ) -> tuple[np.ndarray, np.ndarray] | None:
        """
        Draw ``batch`` windows of ``length`` ticks; return (slots (L+1, B), envs (B,)).

        None when the replay holds no usable window yet.
        """
        span = self.size - length  # chronological starts 0..span-1 have their end stored
        if span < 1:
            return None
        oldest = (self.head - self.size) % self.capacity
        starts, envs = [], []
        for _ in range(8):  # rejection sampling; most windows are usable
            t0 = rng.integers(0, span, size=4 * batch)
            e = rng.integers(0, self.num_envs, size=4 * batch)
            first, last = (oldest + t0) % self.capacity, (oldest + t0 + length) % self.capacity
            ok = self.episode[first, e] == self.episode[last, e]
            starts.append(t0[ok])
            envs.append(e[ok])
            if sum(len(s) for s in starts) >= batch:
                break
        t0, e = np.concatenate(starts)[:batch], np.concatenate(envs)[:batch]
        if len(t0) == 0:
            return None
        slots = (oldest + t0[None, :] + np.arange(length + 1)[:, None]) % self.capacity
        return slots, e

    def latest(self, ticks: int) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the transitions that end in the last ``ticks`` stored: slots (2, K), envs (K,).

        Each stored transition ends in exactly one collection, so folding these into the
        world model's statistics after every collection counts each real tick once.
        """
        n = max(min(ticks, self.size - 1), 0)
        ends = np.repeat((self.head - 1 - np.arange(n)) % self.capacity, self.num_envs)
        envs = np.tile(np.arange(self.num_envs), n)
        starts = (ends - 1) % self.capacity
        same = self.episode[starts, envs] == self.episode[ends, envs]
        return np.stack([starts[same], ends[same]]), envs[same]

    def states(self, slots: np.ndarray, envs: np.ndarray) -> list[SimState]:
        """Return the stored states of (L+1, B) slots as L + 1 batches."""
        return [SimState(**{k: torch.from_numpy(v[row, envs]) for k, v in self.fields.items()})
                for row in slots]


@dataclass
class CollectStats:
    """What one collection did (the learning curve's rollout figures) and where it ended."""

    obs: np.ndarray
    term_means: dict[str, float]
    reward_mean: float
    episode_lengths: list[float]
    falls: int
    ticks: int
    wall_s: float


def collect(model: ActorCritic, env: ImitationEnv, replay: Replay, episode: np.ndarray,
            rng: np.random.Generator, ticks: int, obs: np.ndarray) -> CollectStats:
    """
    Drive ``env`` for ``ticks`` ticks with the noisy policy into ``replay``.

    ``obs``: the environment's current observations (``reset_all``'s, or the last
    collection's ``CollectStats.obs``): each tick's step returns the next ones.
    """
    t_start = time.perf_counter()
    sums, reward_sum, falls, lengths = dict.fromkeys(TERMS, 0.0), 0.0, 0, []
    std = model.log_std.detach().exp()
    for _ in range(ticks):
        obs_t = torch.as_tensor(obs, dtype=torch.float32)
        model.obs_norm.update(obs_t)
        with torch.no_grad():
            action = model.actor(model.obs_norm(obs_t))
            action = action + std * torch.randn_like(action)
        targets = env.targets(action.numpy().astype(np.float64))
        replay.add(env, targets, episode)
        result = env.step_targets(targets, rng)
        obs = result.obs
        done = result.terminated | result.truncated
        episode += done
        lengths += result.episode_ticks[done].tolist()
        for k in TERMS:
            sums[k] += float(result.terms[k].mean())
        reward_sum += float(result.reward.mean())
        falls += int(result.terminated.sum())
    return CollectStats(obs, {k: v / ticks for k, v in sums.items()}, reward_sum / ticks,
                        lengths, falls, ticks * env.num_envs, time.perf_counter() - t_start)


class ReferenceWindows:
    """The reference frames a policy rollout of the replay is scored against, as tensors."""

    def __init__(self, env: ImitationEnv) -> None:
        """Take the environment's frame table (every track's frames back to back)."""
        self._env = env

    def frames(self, motion: np.ndarray, first_frame: np.ndarray, length: int
               ) -> tuple[list[obs_lib.BodyFrame], torch.Tensor]:
        """Return the reference kinematics of frames first+1 .. first+L and their hinges."""
        out, hinges = [], []
        for k in range(1, length + 1):
            ref = self._env.reference(first_frame + k, motion)
            out.append(obs_lib.BodyFrame(
                **{f: torch.as_tensor(getattr(ref, f), dtype=torch.float32)
                   for f in ('pos', 'rot', 'lin_vel', 'ang_vel')}))
            hinges.append(torch.as_tensor(self._env.reference_hinges(first_frame + k, motion),
                                          dtype=torch.float32))
        return out, torch.stack(hinges)


def policy_loss(model: ActorCritic, world: WorldModel, start: SimState,
                refs: list[obs_lib.BodyFrame], ref_hinges: torch.Tensor, residual_scale: float,
                config: SuperTrackConfig) -> tuple[torch.Tensor, dict[str, float]]:
    """
    Return the tracking loss of the policy rolled out in the world model from ``start``.

    Each tick: observe (the imitator's observation against the next reference frame),
    act (mean, plus the actor's noise when ``rollout_noise``), PD targets = reference hinges
    + ``residual_scale`` x action (the residual action mode), predict the next state, score it
    against the reference frame.
    """
    weights, std = config.tracking_weights, model.log_std.detach().exp()
    state, track, act_sq = start, start.pos.new_zeros(()), start.pos.new_zeros(())
    for k, ref in enumerate(refs):
        obs = obs_lib.observation(state.bodies(), ref)
        action = model.actor(model.obs_norm(obs))
        act_sq = act_sq + (action ** 2).mean()
        if config.rollout_noise:
            action = action + std * torch.randn_like(action)
        state = world(state, ref_hinges[k] + residual_scale * action)
        ref_state = SimState(pos=ref.pos, rot=ref.rot, lin_vel=ref.lin_vel,
                             ang_vel=ref.ang_vel, hinge=state.hinge, hinge_vel=state.hinge_vel)
        track = track + state_error(state, ref_state, weights, hinges=False)
    track, act_sq = track / len(refs), act_sq / len(refs)
    loss = track + config.w_action * act_sq
    return loss, {'policy_track': float(track.detach()),
                  'policy_action_sq': float(act_sq.detach())}
