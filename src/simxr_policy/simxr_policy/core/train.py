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

from pathlib import Path
import time
from typing import Callable

import numpy as np
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.ppo import (adapt_learning_rate, compute_gae, explained_variance,
                                   learning_rate, ppo_update, RolloutBuffer,
                                   set_learning_rates)
from simxr_policy.core.ppo_rollout import collect_rollout, RolloutStats
from simxr_policy.core.train_config import termination_distance, TrainConfig, TrainResult
from simxr_policy.core.train_log import progress_line, ScalarLog
from simxr_policy.core.train_run import (checkpoint_due, environments, evaluate_run, finish,
                                         load_libraries, Run, set_up, stop_reason)
from simxr_sim.core.humanoid import smpl
import torch
import yaml


def _update(run: Run, buffer: RolloutBuffer, last_obs: np.ndarray, iteration: int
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
    batch = buffer.flat(adv, ret, with_next=config.ppo.smooth_coef > 0)
    stats = ppo_update(model, run.optimizer, batch, config.ppo, train_actor, run.demos)
    stats['explained_variance'] = explained_variance(buffer.values, ret)
    if config.ppo.lr_schedule == 'adaptive' and train_actor:
        run.lr = adapt_learning_rate(config.ppo, run.lr, stats['approx_kl'])
    return stats, time.perf_counter() - t_update


def _scalars(run: Run, iteration: int, env: ImitationEnv, buffer: RolloutBuffer,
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
    run = set_up(config, out, library, resume, progress)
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
            set_learning_rates(run.optimizer, run.lr, config.ppo.critic_lr)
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
                row.update(evaluate_run(run, iteration, eval_env, val_env))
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
