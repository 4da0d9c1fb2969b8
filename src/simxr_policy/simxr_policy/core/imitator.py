"""
A trained imitator at inference: checkpoint -> (state, reference frame) -> PD targets.

``Imitator.load`` reads a checkpoint (``core/checkpoint.py``), refuses one trained on
another humanoid or by other code, rebuilds the actor and its observation statistics and
answers one humanoid state at a time like the PD-only baseline does, with the deterministic
(mean) action. ``export_inference`` writes a small checkpoint without the critic and the
optimizer state, for shipping.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Collection, Optional

import numpy as np
from simxr_policy.core import checkpoint as ckpt, observations as obs_lib
from simxr_policy.core.config_io import from_dict
from simxr_policy.core.env import body_frame, EnvConfig, ImitationEnv, pd_targets
from simxr_policy.core.evaluate import EvalResult, evaluate
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.errors import CheckpointError, PolicyConfigError, PolicyInputError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.humanoid.model import fingerprint, HumanoidConfig
from simxr_sim.core.motion.rotations import quat_to_mat
from simxr_sim.core.reference import MotionLibrary, ReferenceTrack
import torch


def _configs(meta: dict) -> tuple[EnvConfig, NetworkConfig]:
    try:
        env = from_dict(EnvConfig, meta['config']['env'])
        net = from_dict(NetworkConfig, meta['config']['network'])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f'checkpoint config is unreadable ({exc}); retrain') from None
    return env, net


class Imitator:
    """The deterministic policy of a checkpoint."""

    name = 'imitator'

    def __init__(self, model: ActorCritic, env_config: EnvConfig, meta: dict) -> None:
        """Wrap a model; prefer ``Imitator.load``."""
        self.model = model.eval()
        self.env_config = env_config
        self.meta = meta
        self._bodies = env_config.tracked_indices

    @classmethod
    def load(cls, path: str | Path, humanoid: HumanoidConfig | None = None) -> 'Imitator':
        """
        Load a checkpoint for ``humanoid`` (default: the one it was trained on).

        Raises CheckpointError if the file is corrupt, from other code, or trained on a
        humanoid with another fingerprint.
        """
        state = ckpt.load(path)
        env_config, net_config = _configs(state.meta)
        state.check_humanoid(fingerprint(humanoid or env_config.humanoid))
        model = ActorCritic(env_config.obs_size, smpl.NUM_DOF, net_config)
        weights = state.model_state()
        missing = model.load_state_dict(weights, strict=False)
        needed = [k for k in missing.missing_keys if not k.startswith('critic.')]
        if needed or missing.unexpected_keys:
            raise CheckpointError(f'checkpoint {path} does not fit the network (missing '
                                  f'{needed}, unexpected {missing.unexpected_keys}); retrain')
        return cls(model, env_config, state.meta)

    def act(self, state: HumanoidStateArrays, track: ReferenceTrack, frame: int) -> np.ndarray:
        """PD targets (69,) in rad for a state (unbatched) at ``frame`` of ``track``."""
        if state.body_pos.shape != (smpl.NUM_BODIES, 3):
            raise PolicyInputError(f'expected one humanoid state with body_pos (24, 3), got '
                                   f'{state.body_pos.shape}')
        nxt = min(max(frame + 1, 0), track.num_frames - 1)
        sim = body_frame(HumanoidStateArrays(**{
            k: np.asarray(getattr(state, k))[None] for k in
            ('time', 'body_pos', 'body_quat', 'body_lin_vel', 'body_ang_vel', 'joint_pos',
             'joint_vel', 'floor_contact', 'joint_torque')}))
        ref, future = _track_frame(track, nxt), tuple(
            _track_frame(track, frame + k) for k in self.env_config.future_ticks)
        obs = obs_lib.observation(sim, ref, self._bodies, future)
        if not np.isfinite(obs).all():
            raise PolicyInputError('the humanoid state has NaN or Inf entries')
        action = self.model.act_deterministic(torch.as_tensor(obs, dtype=torch.float32))
        action = action.numpy()[0].astype(np.float64)
        return pd_targets(self.env_config, action, track.hinge_pos[nxt], track.hinge_vel[nxt])

    def act_batch(self, sim: obs_lib.BodyFrame, ref: obs_lib.BodyFrame,
                  ref_hinges: np.ndarray) -> np.ndarray:
        """
        PD targets (N, 69) in rad of N humanoids tracking any reference frame (N, 24, ...).

        ``ref_hinges`` (N, 69): the hinge angles of that reference frame, which the residual
        action is added to (KinPoly-v gives a predicted pose instead of a motion's frame).
        An imitator that also reads frames further ahead, or leads its targets by the
        reference's hinge velocities, cannot: one frame's pose is all there is.
        """
        if self.env_config.future_ticks or self.env_config.target_lead_s:
            raise PolicyConfigError(
                'this imitator reads reference frames ahead or leads its PD targets '
                f'(future_ticks {self.env_config.future_ticks}, target_lead_s '
                f'{self.env_config.target_lead_s}); a predicted next pose alone cannot drive '
                'it (use an imitator trained without them)')
        obs = obs_lib.observation(sim, ref, self._bodies)
        if not np.isfinite(obs).all():
            raise PolicyInputError('the humanoid state or the reference has NaN or Inf')
        action = self.model.act_deterministic(torch.as_tensor(obs, dtype=torch.float32))
        return pd_targets(self.env_config, action.numpy().astype(np.float64), ref_hinges)


def _track_frame(track: ReferenceTrack, frame: int) -> obs_lib.BodyFrame:
    """One frame (clamped to the track) as a batch of one reference."""
    i = min(max(frame, 0), track.num_frames - 1)
    return obs_lib.BodyFrame(pos=track.body_pos[i][None],
                             rot=quat_to_mat(track.body_quat[i])[None],
                             lin_vel=track.body_lin_vel[i][None],
                             ang_vel=track.body_ang_vel[i][None])


def evaluate_imitator(imitator: Imitator, library: MotionLibrary, record: Collection[str] = (),
                      pd_baseline: bool = False,
                      progress: Optional[Callable[[int, int], None]] = None) -> EvalResult:
    """
    Play every motion of ``library`` once (PHC's evaluation rule, see ``core/evaluate.py``).

    With ``pd_baseline`` the action is zero in residual mode: the reference pose is the PD
    target, the PD-only baseline on the same humanoid and motions. ``progress(done, total)``
    hears each motion that ends.
    """
    from simxr_policy.core.train_config import eval_env_config
    from simxr_policy.core.train_run import deterministic_policy
    config = eval_env_config(imitator.env_config, len(library.names))
    if pd_baseline:
        config = replace(config, action_mode='residual')

        def policy(obs: np.ndarray) -> np.ndarray:
            return np.zeros((len(obs), smpl.NUM_DOF))
    else:
        policy = deterministic_policy(imitator.model)
    with ImitationEnv(config, library, auto_reset=False) as env:
        return evaluate(policy, env, record=record, progress=progress)


def export_inference(src: str | Path, dst: str | Path, extra_meta: dict | None = None) -> Path:
    """Write ``src`` without optimizer, RNG, critic and sampler state (for shipping)."""
    state = ckpt.load(src)
    env_config, net_config = _configs(state.meta)
    model = ActorCritic(env_config.obs_size, smpl.NUM_DOF, net_config)
    model.load_state_dict(state.model_state())
    meta = {k: v for k, v in state.meta.items()
            if k not in ('numpy_rng', 'sampler', 'tensor_sha256')}
    meta.update(extra_meta or {}, inference_only=True)
    return ckpt.save(dst, _ActorOnly(model), meta)


class _ActorOnly(torch.nn.Module):
    """The inference part of an ActorCritic: normalizer, actor, log std."""

    def __init__(self, model: ActorCritic) -> None:
        super().__init__()
        self.obs_norm, self.actor, self.log_std = model.obs_norm, model.actor, model.log_std


@dataclass(frozen=True)
class ImitatorNodeConfig:
    """
    Settings of the imitator policy node (ROS parameters of the same names).

    Fields:
        checkpoint: a checkpoint written by ``simxr train imitator``; empty: the shipped one.
        motions: the motion specs the sim node plays (the node looks frames up by name).
        control_rate_hz: the sim's control rate (Hz); must be the checkpoint's.
        height_scale: the humanoid's height scale (the checkpoint must fit it).
        threads: torch CPU threads of the network. One, as the student node: a batch of one
            gains nothing from more, and on a loaded 2-core machine two threads took 56 ms
            a call (median) against 8 ms for one, beyond the real-time sim's one tick.

    """

    checkpoint: str = ''
    motions: tuple[str, ...] = ('procedural:walk',)
    control_rate_hz: float = 30.0
    height_scale: float = 1.0
    threads: int = 1

    def __post_init__(self) -> None:
        """Check the motions and the rate."""
        if not self.motions:
            raise PolicyInputError('ImitatorNodeConfig.motions is empty: list the motions the '
                                   'sim node plays')
        if not self.control_rate_hz > 0.0 or not self.height_scale > 0.0:
            raise PolicyInputError('control_rate_hz and height_scale must be > 0')
        if self.threads < 1:
            raise PolicyInputError('threads must be >= 1')
