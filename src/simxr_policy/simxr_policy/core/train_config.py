"""
What a training run of the imitator is: its config, its result and its schedules.

``TrainConfig`` is shared by both algorithms (``core/train.py``: PPO,
``core/train_supertrack.py``: SuperTrack); the termination curriculum and the evaluation
settings derived from it live here, beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

from simxr_policy.core.env import EnvConfig
from simxr_policy.core.networks import NetworkConfig
from simxr_policy.core.ppo import PPOConfig
from simxr_policy.core.sampler import SamplerConfig
from simxr_policy.core.supertrack import SuperTrackConfig
from simxr_policy.core.termination import EVAL_DISTANCE
from simxr_policy.errors import PolicyConfigError
import torch

DEFAULT_MOTIONS = tuple(f'procedural:{k}:10:{s}' for k in
                        ('stand', 'walk', 'turn', 'wave', 'squat', 'step') for s in (0, 1))
LAST, FINAL = 'last.safetensors', 'final.safetensors'
DEVICES = ('cpu', 'cuda', 'auto')
ALGOS = ('ppo', 'supertrack')


@dataclass(frozen=True)
class TrainConfig:
    """
    A training run.

    Fields:
        seed: seeds numpy (episode starts) and torch (init, actions, minibatches).
        motions: motion specs of the training set (.npz paths, procedural:..., @list.txt).
        val_motions: motion specs of a validation set that training never samples: evaluated
            beside the training set at every hard-negative evaluation (the learning curve's
            held-out figures); empty: none.
        total_iterations: PPO iterations of the run (the LR decays over them).
        max_wall_minutes: stop (with a checkpoint) after this wall time; None: no limit.
        checkpoint_every: iterations between checkpoints.
        torch_threads: torch CPU threads of the PPO update (rollouts use one).
        device: where the networks run: 'cpu', 'cuda' (refused without one) or 'auto'
            (cuda when present). Physics always runs on the CPU; runs repeat bit for bit
            (and resume exactly) on the CPU.
        init_from: warm start: the observation normalizer, actor and log-std of this
            checkpoint (a training or an exported one; the critic, optimizer and counters
            start fresh). Must match the humanoid and the network. '': none.
        max_distance_start: termination curriculum: the training termination distance (m)
            starts here and is annealed linearly to ``env.max_distance`` over
            ``curriculum_iterations`` (longer episodes teach balance before precision);
            None: ``env.max_distance`` from the start.
        curriculum_iterations: iterations of that annealing.
        critic_warmup_iterations: the first iterations of a warm-started run fit only the
            fresh critic (the actor and its log-std stay as loaded): a PPO step on the
            advantages of an untrained critic undoes a trained actor (measured: KL 1.5 and
            85% clipped at the first update of stage 2 without it). Ignored without
            ``init_from`` and on resume past them.
        demos: folders of the sampling-based tracker's demonstrations (``simxr train track``):
            PPO adds ``ppo.bc_coef`` times a behaviour-cloning loss on them (each path up
            to its first failure). Both or neither. Empty: none.
        bc_pretrain_steps: a new run with demos first fits its actor to them alone for this
            many Adam steps (batch ``bc_pretrain_batch``, rate ``bc_pretrain_lr``), after the
            warm start and before PPO (DAPG's first stage).
        algo: 'ppo' (``core/train.py``) or 'supertrack' (a learned world model and the
            policy optimized through it, ``core/train_supertrack.py``).
        env, ppo, network, sampler, supertrack: the components' settings (``ppo`` is read
            by PPO only, ``supertrack`` by SuperTrack only).

    """

    seed: int = 0
    motions: tuple[str, ...] = DEFAULT_MOTIONS
    val_motions: tuple[str, ...] = ()
    total_iterations: int = 1000
    max_wall_minutes: float | None = None
    checkpoint_every: int = 25
    torch_threads: int = 1
    device: str = 'cpu'
    init_from: str = ''
    max_distance_start: float | None = None
    curriculum_iterations: int = 1000
    critic_warmup_iterations: int = 0
    demos: tuple[str, ...] = ()
    bc_pretrain_steps: int = 0
    bc_pretrain_batch: int = 1024
    bc_pretrain_lr: float = 1e-4
    algo: str = 'ppo'
    env: EnvConfig = field(default_factory=EnvConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    supertrack: SuperTrackConfig = field(default_factory=SuperTrackConfig)

    def __post_init__(self) -> None:
        """Check counts."""
        if self.total_iterations < 1 or self.checkpoint_every < 1 or not self.motions:
            raise PolicyConfigError('TrainConfig.total_iterations and checkpoint_every must be '
                                    '>= 1 and motions non-empty')
        if bool(self.demos) != (self.ppo.bc_coef > 0.0):
            raise PolicyConfigError(f'TrainConfig.demos ({len(self.demos)} folders) and '
                                    f'ppo.bc_coef ({self.ppo.bc_coef}) go together: set both '
                                    'or neither')
        if self.max_distance_start is not None and not (
                self.max_distance_start > 0.0 and self.curriculum_iterations >= 1):
            raise PolicyConfigError('TrainConfig.max_distance_start must be > 0 (m) and '
                                    'curriculum_iterations >= 1')
        if self.algo not in ALGOS:
            raise PolicyConfigError(f'TrainConfig.algo = {self.algo!r}: use one of '
                                    f'{", ".join(ALGOS)}')
        if self.algo == 'supertrack' and (self.env.future_ticks or self.env.target_lead_s):
            raise PolicyConfigError('TrainConfig.env.future_ticks and target_lead_s are not '
                                    'supported by supertrack (its world model rolls out one '
                                    'reference pose a tick); use algo ppo or drop them')
        if self.device not in DEVICES:
            raise PolicyConfigError(f'TrainConfig.device = {self.device!r}: use one of '
                                    f'{", ".join(DEVICES)}')


@dataclass
class TrainResult:
    """What a run reached."""

    iteration: int
    global_ticks: int
    wall_s: float
    last_eval: dict | None
    checkpoint: Path


def eval_env_config(config: EnvConfig, num_motions: int) -> EnvConfig:
    """Return evaluation settings: one env per motion (up to 32), 0.5 m, from frame 0, no limit."""
    return replace(config, num_envs=min(num_motions, 32), max_distance=EVAL_DISTANCE,
                   max_episode_ticks=None, random_start=False)


def resolve_device(name: str) -> torch.device:
    """Return the torch device of a ``TrainConfig.device`` setting."""
    if name == 'auto':
        name = 'cuda' if torch.cuda.is_available() else 'cpu'
    if name == 'cuda' and not torch.cuda.is_available():
        raise PolicyConfigError('device cuda was asked for but torch sees no CUDA device (the '
                                'CPU build of torch has none); use device=cpu or auto')
    return torch.device(name)


def termination_distance(config: TrainConfig, iteration: int) -> float:
    """Return the training termination distance (m) of ``iteration`` (the curriculum)."""
    end = config.env.max_distance
    if config.max_distance_start is None:
        return end
    frac = min(iteration / config.curriculum_iterations, 1.0)
    return config.max_distance_start + frac * (end - config.max_distance_start)
