"""
One training run of the imitator and the steps both algorithms share.

``Run`` is what a run carries from one iteration to the next and what a checkpoint saves;
``set_up`` seeds it and resumes or warm-starts it; ``evaluate_run`` scores it on the training
and held-out motions and reweights the sampler; ``stop_reason``, ``checkpoint_due`` and
``finish`` end it. PPO's loop (``core/train.py``) and SuperTrack's
(``core/train_supertrack.py``) are written from these.
"""

from __future__ import annotations

from contextlib import contextmanager, ExitStack
from dataclasses import dataclass, field
from pathlib import Path
import time
from typing import Callable, Iterator

import numpy as np
from simxr_eval.core.criteria import ANY_BODY
from simxr_policy.core import checkpoint as ckpt, observations as obs_lib
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.demos import Demos, read_demos
from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.evaluate import EvalResult, evaluate
from simxr_policy.core.networks import ActorCritic
from simxr_policy.core.ppo import param_groups, pretrain_on_demos
from simxr_policy.core.sampler import HardNegativeSampler
from simxr_policy.core.train_config import (eval_env_config, FINAL, LAST, resolve_device,
                                            TrainConfig, TrainResult)
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import fingerprint
from simxr_sim.core.reference import build_library, MotionLibrary
import torch


def load_library(config: TrainConfig, specs: tuple[str, ...] | None = None) -> MotionLibrary:
    """Load the training motions (or ``specs``) at the control rate."""
    h = config.env.humanoid
    return build_library(config.motions if specs is None else specs, h.control_rate_hz,
                         h.height_scale)


def warm_start(model: ActorCritic, path: str | Path, env: EnvConfig | None = None) -> None:
    """
    Load the normalizer, actor and log-std of checkpoint ``path`` into ``model``.

    The humanoid may differ from the checkpoint's (e.g. another physics step): a warm start
    is where a policy adapts to it; the network sizes must match, except that a checkpoint
    without future reference frames warm-starts a model ``env`` gives some
    (:func:`widen_for_future`).
    """
    state = ckpt.load(path)
    weights = {k: v for k, v in state.model_state().items()
               if k.startswith(('obs_norm.', 'actor.', 'log_std'))}
    if env is not None and env.future_ticks:
        weights = widen_for_future(weights, env)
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


def widen_for_future(weights: dict[str, torch.Tensor], env: EnvConfig
                     ) -> dict[str, torch.Tensor]:
    """
    Widen the normalizer and first actor layer of a policy without future frames for ``env``.

    The new inputs get zero weights, so the widened policy acts exactly as the old one until
    training gives them weight, and start from the statistics of the next frame's features
    they repeat further ahead (``observations.future_feature_sources``). Weights already of
    the new width are returned as they are.
    """
    width = obs_lib.observation_size(len(env.tracked_indices))
    first = weights.get('actor.0.weight')
    if first is None or first.shape[1] != width:
        return weights
    sources = torch.as_tensor(obs_lib.future_feature_sources(len(env.tracked_indices),
                                                             len(env.future_ticks)))
    out = dict(weights)
    for key in ('obs_norm.mean', 'obs_norm.var'):
        out[key] = torch.cat([weights[key], weights[key][sources]])
    out['actor.0.weight'] = torch.cat([first, first.new_zeros(first.shape[0], len(sources))], 1)
    return out


def deterministic_policy(model: ActorCritic) -> Callable[[np.ndarray], np.ndarray]:
    """Mean-action policy of ``model`` on numpy observations."""
    device = next(model.parameters()).device

    def act(obs: np.ndarray) -> np.ndarray:
        obs_t = torch.as_tensor(obs, dtype=torch.float32, device=device)
        return model.act_deterministic(obs_t).cpu().numpy()
    return act


@dataclass
class Run:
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
    #: demonstration pairs (raw observations, actions) for the cloning term; not saved
    demos: tuple[torch.Tensor, torch.Tensor] | None = None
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


def set_up(config: TrainConfig, out: Path, library: MotionLibrary, resume: bool,
           progress: Callable[[str], None]) -> Run:
    """Seed, build the networks, then resume from ``last`` or warm-start from ``init_from``."""
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    fingerprints = fingerprint(config.env.humanoid), ckpt.motion_fingerprint(library)
    sampler = HardNegativeSampler(library.names, config.sampler)
    model = ActorCritic(config.env.obs_size, smpl.NUM_DOF, config.network).to(
        resolve_device(config.device))
    optimizer = torch.optim.Adam(param_groups(model), lr=config.ppo.lr, eps=1e-5)
    run = Run(config, out, model, optimizer, rng, sampler, fingerprints, lr=config.ppo.lr)
    if resume and (out / LAST).is_file():
        resume_run(run, out / LAST)
        progress(f'resumed {out / LAST} at iteration {run.start_iteration}')
    elif config.init_from:
        warm_start(model, config.init_from, config.env)
        progress(f'warm start from {config.init_from} (critic and optimizer fresh)')
    if config.demos:
        demos = read_demos(config.demos, config.env.obs_size)
        progress(f'demos: {len(demos)} pairs of {len(demos.motions)} motions '
                 f'({demos.kept_fraction:.0%} of the ticks read: each path up to its first '
                 'failure)')
        run.demos = _tensors(demos, slice(None), next(model.parameters()).device)
        if config.bc_pretrain_steps and run.start_iteration == 0:
            pretrain(run, demos, progress)
    return run


def _tensors(demos: Demos, rows: slice, device: torch.device
             ) -> tuple[torch.Tensor, torch.Tensor]:
    return (torch.as_tensor(demos.observations[rows], device=device),
            torch.as_tensor(demos.actions[rows], device=device))


def pretrain(run: Run, demos: Demos, progress: Callable[[str], None]) -> None:
    """Fit the actor to the demos before PPO, on all but 15% of the motions held out."""
    config, device = run.config, next(run.model.parameters()).device
    kept, held = demos.split(0.15)
    held_out = _tensors(demos, held, device) if held.stop > held.start else None
    losses, step = pretrain_on_demos(run.model, _tensors(demos, kept, device), held_out,
                                     config.bc_pretrain_steps, config.bc_pretrain_batch,
                                     config.bc_pretrain_lr)
    scored = 'held-out' if held_out is not None else 'training'
    progress(f'fitted to the demos: {scored} cloning loss {losses[0]:.4f} -> '
             f'{min(losses):.4f}; kept step {step} of {config.bc_pretrain_steps}')


def resume_run(run: Run, path: Path) -> None:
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


def evaluate_run(run: Run, iteration: int, eval_env: ImitationEnv,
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


def stop_reason(config: TrainConfig, run: Run, iteration: int, stop_at: int | None,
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


def finish(run: Run, iteration: int) -> TrainResult:
    """Write ``final`` if the run did all its iterations; return what it reached."""
    done_all = iteration + 1 >= run.config.total_iterations
    path = run.save(iteration + 1, FINAL) if done_all else run.out / LAST
    return TrainResult(iteration + 1, run.global_ticks, run.wall_s(), run.last_eval, path)


def _resumable(config: dict) -> dict:
    """
    Return the part of a config that must match to resume.

    The wall-time limit and the iteration count may change (a longer run changes the LR
    schedule after the resume point, so only an unchanged config repeats a run exactly), and
    so may the device (a CPU run continued on a GPU is the same run, not bit for bit). So may
    the cadence of checkpoints and of evaluations on the training set (``checkpoint_every``,
    ``sampler.eval_every``): on hundreds of clips an evaluation can cost as much as the
    training between two, which a user tunes once the run is under way; the sampler then
    re-weights its clips at the new cadence, so again only an unchanged config repeats a run.
    """
    kept = {k: v for k, v in config.items()
            if k not in ('max_wall_minutes', 'total_iterations', 'device', 'checkpoint_every')}
    if isinstance(kept.get('sampler'), dict):
        kept['sampler'] = {k: v for k, v in kept['sampler'].items() if k != 'eval_every'}
    return kept


def _with_defaults(config: dict, defaults: dict) -> dict:
    """Return ``config`` with the keys it lacks taken from ``defaults`` (nested dicts too)."""
    merged = dict(defaults)
    for key, value in config.items():
        default = defaults.get(key)
        merged[key] = _with_defaults(value, default) if isinstance(value, dict) and \
            isinstance(default, dict) else value
    return merged
