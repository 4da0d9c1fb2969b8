"""
PPO training of the motion imitator, written to read top to bottom (cleanrl style).

``train(config, out_dir)`` runs iterations of: collect a rollout from the batched
environment -> GAE -> PPO update -> log -> (every ``sampler.eval_every``) evaluate on the
training motions and reweight the failing ones -> (every ``checkpoint_every``) checkpoint.

Exact resume: checkpoints are written at the end of an iteration and every environment is
then reset from the (saved) random generator, so a run resumed from a checkpoint repeats
what the uninterrupted run does after it, bit for bit on CPU (tested). Nothing of a killed
run is lost but the iterations after its last checkpoint.

Outputs in ``out_dir``: ``last.safetensors`` (+ ``.json``; resumable), ``final.safetensors``
at the end, ``scalars.jsonl`` (one JSON row of scalars per iteration: TensorBoard-style tags
such as ``reward/pos``; the ``tensorboard`` package is not installed here), ``evals.jsonl``
(hard-negative evaluations: success rate and failure set), ``config.yaml`` and
``learning_curve.png``.
"""

from __future__ import annotations

from contextlib import contextmanager, ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path
import time
from typing import Callable, Iterator

import numpy as np
from simxr_eval.core.criteria import ANY_BODY
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.evaluate import EvalResult, evaluate
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.core.ppo import (adapt_learning_rate, compute_gae, learning_rate, ppo_update,
                                   PPOConfig, RolloutBuffer)
from simxr_policy.core.ppo_rollout import collect_rollout, RolloutStats
from simxr_policy.core.sampler import HardNegativeSampler, SamplerConfig
from simxr_policy.core.supertrack import SuperTrackConfig
from simxr_policy.core.termination import EVAL_DISTANCE
from simxr_policy.core.train_log import progress_line, ScalarLog
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import fingerprint
from simxr_sim.core.reference import build_library, MotionLibrary
import torch
import yaml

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
        algo: 'ppo' (this module's loop) or 'supertrack' (a learned world model and the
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
        if self.max_distance_start is not None and not (
                self.max_distance_start > 0.0 and self.curriculum_iterations >= 1):
            raise PolicyConfigError('TrainConfig.max_distance_start must be > 0 (m) and '
                                    'curriculum_iterations >= 1')
        if self.algo not in ALGOS:
            raise PolicyConfigError(f'TrainConfig.algo = {self.algo!r}: use one of '
                                    f'{", ".join(ALGOS)}')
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


def load_library(config: TrainConfig, specs: tuple[str, ...] | None = None) -> MotionLibrary:
    """Load the training motions (or ``specs``) at the control rate."""
    h = config.env.humanoid
    return build_library(config.motions if specs is None else specs, h.control_rate_hz,
                         h.height_scale)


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


def warm_start(model: ActorCritic, path: str | Path) -> None:
    """
    Load the normalizer, actor and log-std of checkpoint ``path`` into ``model``.

    The humanoid may differ from the checkpoint's (e.g. another physics step): a warm start
    is where a policy adapts to it; the network sizes must match.
    """
    state = ckpt.load(path)
    weights = {k: v for k, v in state.model_state().items()
               if k.startswith(('obs_norm.', 'actor.', 'log_std'))}
    missing = [k for k in model.state_dict() if k.startswith(('obs_norm.', 'actor.', 'log_std'))
               and k not in weights]
    if missing:
        raise PolicyConfigError(f'{path} has no {missing[:3]}: it is not an imitator '
                                'checkpoint of this network; check init_from')
    try:
        model.load_state_dict(weights, strict=False)
    except RuntimeError as exc:
        raise PolicyConfigError(f'{path} does not fit this network ({str(exc)[:120]}); use '
                                'the network settings it was trained with') from None


def deterministic_policy(model: ActorCritic) -> Callable[[np.ndarray], np.ndarray]:
    """Mean-action policy of ``model`` on numpy observations."""
    device = next(model.parameters()).device

    def act(obs: np.ndarray) -> np.ndarray:
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=device)
        return model.act_deterministic(obs_t).cpu().numpy()
    return act


@dataclass
class _Run:
    """What a run carries from one iteration to the next: what a checkpoint saves."""

    config: TrainConfig
    out: Path
    model: ActorCritic
    optimizer: torch.optim.Optimizer
    rng: np.random.Generator
    sampler: HardNegativeSampler
    fingerprints: tuple[str, str]
    start_iteration: int = 0
    global_ticks: int = 0
    wall_before: float = 0.0
    last_eval: dict | None = None
    lr: float = 0.0
    t_start: float = field(default_factory=time.perf_counter)

    def wall_s(self) -> float:
        """Return the run's wall time so far, over every resumed part (s)."""
        return self.wall_before + time.perf_counter() - self.t_start

    def save(self, iteration: int, name: str = LAST) -> Path:
        """Checkpoint the run as it stands at the end of ``iteration - 1`` (atomic)."""
        meta = {'config': to_dict(self.config), 'humanoid_fingerprint': self.fingerprints[0],
                'motion_fingerprint': self.fingerprints[1], 'git_revision': ckpt.git_revision(),
                'iteration': iteration, 'global_ticks': self.global_ticks,
                'wall_s': self.wall_s(), 'numpy_rng': self.rng.bit_generator.state,
                'sampler': self.sampler.state_dict(), 'metrics': {'eval': self.last_eval},
                'training_aids': 'none', 'lr': self.lr}
        return ckpt.save(self.out / name, self.model, meta, self.optimizer,
                         torch.get_rng_state())


def _set_up(config: TrainConfig, out: Path, library: MotionLibrary, resume: bool,
            progress: Callable[[str], None]) -> _Run:
    """Seed, build the networks, then resume from ``last`` or warm-start from ``init_from``."""
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    fingerprints = fingerprint(config.env.humanoid), ckpt.motion_fingerprint(library)
    sampler = HardNegativeSampler(library.names, config.sampler)
    model = ActorCritic(config.env.obs_size, smpl.NUM_DOF, config.network).to(
        resolve_device(config.device))
    optimizer = torch.optim.Adam(model.parameters(), lr=config.ppo.lr, eps=1e-5)
    run = _Run(config, out, model, optimizer, rng, sampler, fingerprints, lr=config.ppo.lr)
    if resume and (out / LAST).is_file():
        _resume(run, out / LAST)
        progress(f'resumed {out / LAST} at iteration {run.start_iteration}')
    elif config.init_from:
        warm_start(model, config.init_from)
        progress(f'warm start from {config.init_from} (critic and optimizer fresh)')
    return run


def _resume(run: _Run, path: Path) -> None:
    """Load every part of ``run`` from checkpoint ``path``; refuse another config's."""
    state = ckpt.load(path)
    state.check_humanoid(run.fingerprints[0])
    state.check_motions(run.fingerprints[1])
    # A field added since the checkpoint was written counts as its default.
    stored = _with_defaults(state.meta['config'], to_dict(TrainConfig()))
    if _resumable(stored) != _resumable(to_dict(run.config)):
        raise PolicyConfigError(f'{path} was written with another config; resume with the '
                                'same config (see its .json) or use a new folder')
    run.model.load_state_dict(state.model_state())
    ckpt.load_optimizer_tensors(run.optimizer, state.tensors)
    torch.set_rng_state(state.tensors['rng/torch'])
    run.rng.bit_generator.state = state.meta['numpy_rng']
    run.sampler.load_state_dict(state.meta['sampler'])
    run.start_iteration, run.global_ticks = state.meta['iteration'], state.meta['global_ticks']
    run.wall_before, run.last_eval = state.meta['wall_s'], state.meta['metrics'].get('eval')
    run.lr = state.meta['lr']


def _update(run: _Run, buffer: RolloutBuffer, last_obs: np.ndarray, iteration: int
            ) -> tuple[dict[str, float], float]:
    """GAE, then the PPO update (the critic alone while it warms up); return stats and s."""
    config, model = run.config, run.model
    with torch.no_grad():
        last_obs_t = torch.as_tensor(last_obs, dtype=torch.float32, device=buffer.obs.device)
        last_value = model.value(model.obs_norm(last_obs_t))
    adv, ret = compute_gae(buffer.rewards, buffer.values, buffer.dones, last_value,
                           config.ppo.gamma, config.ppo.gae_lambda)
    # The physics workers are idle during the update: use every torch thread.
    torch.set_num_threads(config.torch_threads)
    t_update = time.perf_counter()
    train_actor = not config.init_from or iteration >= config.critic_warmup_iterations
    stats = ppo_update(model, run.optimizer, buffer.flat(adv, ret), config.ppo, train_actor)
    if config.ppo.lr_schedule == 'adaptive' and train_actor:
        run.lr = adapt_learning_rate(config.ppo, run.lr, stats['approx_kl'])
    return stats, time.perf_counter() - t_update


def _scalars(run: _Run, iteration: int, env: ImitationEnv, buffer: RolloutBuffer,
             rollout: RolloutStats, stats: dict[str, float], update_s: float) -> dict:
    """Return the iteration's row of ``scalars.jsonl``."""
    def mean(values: list[float]) -> float:
        return float(np.mean(values)) if values else float('nan')
    return {'iteration': iteration, 'ticks': run.global_ticks, 'wall_s': run.wall_s(),
            'lr': run.optimizer.param_groups[0]['lr'], 'max_distance_m': env.max_distance,
            'reward/total': float(buffer.rewards.mean()),
            **{f'reward/{k}': v for k, v in rollout.term_means.items()},
            'episode/return': mean(rollout.episode_returns),
            'episode/length': mean(rollout.episode_lengths),
            'episode/falls_per_1k_ticks': 1000.0 * rollout.falls / rollout.ticks,
            'perf/ticks_per_s': rollout.ticks / rollout.wall_s, 'perf/update_s': update_s,
            'policy/std': float(run.model.log_std.detach().exp().mean()),
            **{f'loss/{k}': v for k, v in stats.items()}}


def _evaluate(run: _Run, iteration: int, eval_env: ImitationEnv,
              val_env: ImitationEnv | None) -> dict:
    """
    Evaluate on the training motions, reweight the failures; return the row's eval tags.

    The sampler mines the strictest rule's failures (any body beyond 0.5 m); the held-out
    motions, when given, are scored beside them and never sampled.
    """
    result: EvalResult = evaluate(deterministic_policy(run.model), eval_env)
    mined = result.failed_by(ANY_BODY)
    run.sampler.update(mined, iteration)
    run.last_eval = {**result.summary(), 'iteration': iteration, 'failed': list(mined)}
    tags = {f'eval/{k}': v for k, v in result.summary().items()}
    if val_env is not None:
        val_summary = evaluate(deterministic_policy(run.model), val_env).summary()
        run.last_eval['val'] = val_summary
        tags.update({f'val/{k}': v for k, v in val_summary.items()})
    return tags


def load_libraries(config: TrainConfig) -> tuple[MotionLibrary, MotionLibrary | None]:
    """Load the training and (if any) validation motions; refuse a val set that is not held out."""
    library = load_library(config)
    val_library = load_library(config, config.val_motions) if config.val_motions else None
    if val_library is not None and set(val_library.names) & set(library.names):
        shared = sorted(set(val_library.names) & set(library.names))[:3]
        raise PolicyConfigError(f'val_motions and motions share motions {shared}; a '
                                'validation set must be held out')
    return library, val_library


@contextmanager
def environments(config: TrainConfig, library: MotionLibrary, val_library: MotionLibrary | None,
                 sampler: HardNegativeSampler
                 ) -> Iterator[tuple[ImitationEnv, ImitationEnv, ImitationEnv | None]]:
    """Yield the training env and the train / val evaluation envs; close them all on exit."""
    with ExitStack() as stack:
        env = stack.enter_context(ImitationEnv(config.env, library, sampler))
        eval_env = stack.enter_context(ImitationEnv(
            eval_env_config(config.env, len(library.names)), library, auto_reset=False))
        val_env = None if val_library is None else stack.enter_context(ImitationEnv(
            eval_env_config(config.env, len(val_library.names)), val_library,
            auto_reset=False))
        yield env, eval_env, val_env


def stop_reason(config: TrainConfig, run: _Run, iteration: int, stop_at: int | None,
                asked: bool) -> str | None:
    """Return why the run stops after ``iteration`` (a line for the console), or None."""
    if asked:
        return (f'stopped as asked after iteration {iteration + 1}, checkpointed; resume with '
                '--resume')
    if config.max_wall_minutes is not None and run.wall_s() / 60.0 >= config.max_wall_minutes:
        return f'wall-time limit {config.max_wall_minutes} min reached; resume with --resume'
    if iteration + 1 == stop_at:
        return f'stopped at iteration {stop_at} as asked (stop_at)'
    return None


def checkpoint_due(config: TrainConfig, iteration: int, stopping: bool) -> bool:
    """Whether the end of ``iteration`` is checkpointed."""
    return stopping or (iteration + 1) % config.checkpoint_every == 0 or \
        iteration + 1 == config.total_iterations


def finish(run: _Run, iteration: int) -> TrainResult:
    """Write ``final`` if the run did all its iterations; return what it reached."""
    done_all = iteration + 1 >= run.config.total_iterations
    path = run.save(iteration + 1, FINAL) if done_all else run.out / LAST
    return TrainResult(iteration + 1, run.global_ticks, run.wall_s(), run.last_eval, path)


def train(config: TrainConfig, out_dir: str | Path, resume: bool = False,
          progress: Callable[[str], None] = print, stop_at: int | None = None,
          stop_requested: Callable[[], bool] = lambda: False) -> TrainResult:
    """
    Run (or resume) a training run; see the module docstring.

    ``stop_at``: stop after the checkpoint that ends iteration ``stop_at`` (as if killed
    there; for tests of resuming). ``stop_requested``: asked after each iteration; True
    checkpoints that iteration and stops (a Ctrl-C loses no finished iteration).
    ``config.algo = 'supertrack'`` runs ``train_supertrack`` with the same arguments.
    """
    if config.algo == 'supertrack':
        from simxr_policy.core.train_supertrack import train_supertrack
        return train_supertrack(config, out_dir, resume, progress, stop_at, stop_requested)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    library, val_library = load_libraries(config)
    run = _set_up(config, out, library, resume, progress)
    (out / 'config.yaml').write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
    scalars = ScalarLog(out / 'scalars.jsonl', run.start_iteration)
    evals = ScalarLog(out / 'evals.jsonl', run.start_iteration)
    buffer = RolloutBuffer(config.ppo.rollout_steps, config.env.num_envs, config.env.obs_size,
                           smpl.NUM_DOF, next(run.model.parameters()).device)
    iteration = run.start_iteration
    with environments(config, library, val_library, run.sampler) as (env, eval_env, val_env):
        obs = env.reset_all(run.rng)
        for iteration in range(run.start_iteration, config.total_iterations):
            if config.ppo.lr_schedule == 'linear':
                run.lr = learning_rate(config.ppo, iteration, config.total_iterations)
            for group in run.optimizer.param_groups:
                group['lr'] = run.lr
            env.max_distance = termination_distance(config, iteration)

            # One torch thread while the physics runs: batch-64 inference gains nothing
            # from more, and a second spinning OpenMP thread steals the core of a physics
            # worker (measured 0.9 vs 7 ms per layer on the 2-core machine).
            torch.set_num_threads(1)
            rollout = collect_rollout(run.model, env, buffer, obs, run.rng, config.ppo.gamma)
            obs = rollout.obs
            run.global_ticks += rollout.ticks
            stats, update_s = _update(run, buffer, obs, iteration)
            row = _scalars(run, iteration, env, buffer, rollout, stats, update_s)
            if (iteration + 1) % config.sampler.eval_every == 0:
                row.update(_evaluate(run, iteration, eval_env, val_env))
                evals.write({**run.last_eval, 'ticks': run.global_ticks,
                             'wall_s': row['wall_s']})
            scalars.write(row)
            progress(progress_line(row, run.last_eval))

            # Checkpoint, then restart every episode from the saved generator (exact resume).
            reason = stop_reason(config, run, iteration, stop_at, stop_requested())
            if checkpoint_due(config, iteration, reason is not None):
                run.save(iteration + 1)
                obs = env.reset_all(run.rng)
            if reason is not None:
                progress(reason)
                break
        else:
            iteration = config.total_iterations - 1
    return finish(run, iteration)


def _resumable(config: dict) -> dict:
    """
    Return the part of a config that must match to resume.

    The wall-time limit and the iteration count may change (a longer run changes the LR
    schedule after the resume point, so only an unchanged config repeats a run exactly), and
    so may the device (a CPU run continued on a GPU is the same run, not bit for bit).
    """
    return {k: v for k, v in config.items()
            if k not in ('max_wall_minutes', 'total_iterations', 'device')}


def _with_defaults(config: dict, defaults: dict) -> dict:
    """Return ``config`` with the keys it lacks taken from ``defaults`` (nested dicts too)."""
    merged = dict(defaults)
    for key, value in config.items():
        default = defaults.get(key)
        merged[key] = _with_defaults(value, default) if isinstance(value, dict) and \
            isinstance(default, dict) else value
    return merged
