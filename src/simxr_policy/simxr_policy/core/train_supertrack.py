"""
SuperTrack training of the motion imitator (``simxr train imitator --algo supertrack``).

The same run as PPO's ``train()`` from the outside: the same config, motions, environment,
network, hard-negative evaluations, logs, curve and checkpoint format (the policy is an
``ActorCritic`` whose critic is unused), so ``simxr eval imitator`` and every node take its
checkpoints. Inside, each iteration:

    collect real ticks -> world model steps on windows of them -> (after the warm-up)
    policy steps through the world model -> log -> evaluate -> checkpoint

The world model and its optimizer are saved beside the policy (``world_model.safetensors``).
Resume restores the networks, optimizers, generators and counters; the replay is not saved
(about 2.6 kB per stored tick), so a resumed run refills it by collecting, and repeats the
uninterrupted run only approximately (PPO's resume is exact).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time
from typing import Callable

import numpy as np
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.supertrack import (collect, CollectStats, policy_loss, ReferenceWindows,
                                          Replay)
from simxr_policy.core.train_config import termination_distance, TrainConfig, TrainResult
from simxr_policy.core.train_log import progress_line, ScalarLog
from simxr_policy.core.train_run import (checkpoint_due, environments, evaluate_run, finish,
                                         load_libraries, Run, set_up, stop_reason)
from simxr_policy.core.world_model import rollout_loss, WorldModel
from simxr_policy.errors import PolicyConfigError
import torch
import yaml

WORLD_MODEL = 'world_model.safetensors'


@dataclass
class _World:
    """The world model, its optimizer and the replay it learns from."""

    model: WorldModel
    optimizer: torch.optim.Optimizer
    replay: Replay
    episode: np.ndarray

    def save(self, out: Path, iteration: int) -> None:
        """Checkpoint the model and optimizer (atomic)."""
        ckpt.save(out / WORLD_MODEL, self.model, {'iteration': iteration,
                                                  'config': to_dict(self.model.config)},
                  self.optimizer)

    def load(self, out: Path) -> None:
        """Restore the model and optimizer of a resumed run."""
        state = ckpt.load(out / WORLD_MODEL)
        self.model.load_state_dict(state.model_state())
        ckpt.load_optimizer_tensors(self.optimizer, state.tensors)


def _world(config: TrainConfig) -> _World:
    st, env = config.supertrack, config.env
    model = WorldModel(st.world_model, 1.0 / env.humanoid.control_rate_hz)
    return _World(model, torch.optim.Adam(model.parameters(), lr=st.world_model.lr),
                  Replay(st.replay_ticks, env.num_envs), np.zeros(env.num_envs, np.int64))


def _observe_new_ticks(world: _World, ticks: int) -> None:
    """Fold the transitions a collection just stored into the world model's statistics."""
    slots, envs = world.replay.latest(ticks)
    if len(envs):
        before, after = world.replay.states(slots, envs)
        world.model.observe(before, torch.from_numpy(world.replay.targets[slots[0], envs]),
                            after)


def _fit_world_model(world: _World, rng: np.random.Generator, updates: int) -> float:
    """Take ``updates`` world model steps on replay windows; return the mean loss (or nan)."""
    c, losses = world.model.config, []
    for _ in range(updates):
        drawn = world.replay.sample(rng, c.window_ticks, c.batch_windows)
        if drawn is None:
            break
        slots, envs = drawn
        states = world.replay.states(slots, envs)
        targets = torch.from_numpy(world.replay.targets[slots[:-1], envs[None, :]])
        loss = rollout_loss(world.model, states, targets)
        world.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(world.model.parameters(), 1.0)
        world.optimizer.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses)) if losses else float('nan')


def _fit_policy(run: Run, world: _World, refs: ReferenceWindows, rng: np.random.Generator,
                updates: int) -> dict[str, float]:
    """Take ``updates`` gradient steps of the actor through the (frozen) world model."""
    st = run.config.supertrack
    rows: list[dict[str, float]] = []
    for p in world.model.parameters():
        p.requires_grad_(False)
    try:
        for _ in range(updates):
            drawn = world.replay.sample(rng, st.policy_window_ticks, st.policy_batch_windows)
            if drawn is None:
                break
            slots, envs = drawn
            start = world.replay.states(slots[:1], envs)[0]
            motion, frame = world.replay.motion[slots[0], envs], world.replay.frame[slots[0], envs]
            ref, ref_hinges = refs.frames(motion, frame, st.policy_window_ticks)
            loss, stats = policy_loss(run.model, world.model, start, ref, ref_hinges,
                                      run.config.env.residual_scale, st)
            run.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(run.model.actor.parameters(), 1.0)
            run.optimizer.step()
            rows.append(stats)
    finally:
        for p in world.model.parameters():
            p.requires_grad_(True)
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]} if rows else {}


def _scalars(run: Run, iteration: int, env: ImitationEnv, stats: CollectStats,
             losses: dict[str, float], update_s: float) -> dict:
    """Return the iteration's row of ``scalars.jsonl`` (PPO's tags where they agree)."""
    return {'iteration': iteration, 'ticks': run.global_ticks, 'wall_s': run.wall_s(),
            'lr': run.lr, 'max_distance_m': env.max_distance, 'reward/total': stats.reward_mean,
            **{f'reward/{k}': v for k, v in stats.term_means.items()},
            'episode/length': float(np.mean(stats.episode_lengths)) if stats.episode_lengths
            else float('nan'),
            'episode/falls_per_1k_ticks': 1000.0 * stats.falls / stats.ticks,
            'perf/ticks_per_s': stats.ticks / stats.wall_s, 'perf/update_s': update_s,
            'policy/std': float(run.model.log_std.detach().exp().mean()),
            **{f'loss/{k}': v for k, v in losses.items()}}


def train_supertrack(config: TrainConfig, out_dir: str | Path, resume: bool = False,
                     progress: Callable[[str], None] = print, stop_at: int | None = None,
                     stop_requested: Callable[[], bool] = lambda: False) -> TrainResult:
    """Run (or resume) a SuperTrack run; the arguments are ``train()``'s."""
    if config.env.action_mode != 'residual':
        raise PolicyConfigError('algo supertrack trains residual actions; set '
                                'env.action_mode: residual')
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    library, val_library = load_libraries(config)
    run = set_up(config, out, library, resume, progress)
    run.lr = config.supertrack.policy_lr
    world = _world(config)
    if resume and run.start_iteration > 0 and (out / WORLD_MODEL).is_file():
        world.load(out)
    (out / 'config.yaml').write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
    scalars = ScalarLog(out / 'scalars.jsonl', run.start_iteration)
    evals = ScalarLog(out / 'evals.jsonl', run.start_iteration)
    st, iteration = config.supertrack, run.start_iteration
    with environments(config, library, val_library, run.sampler) as (env, eval_env, val_env):
        refs = ReferenceWindows(env)
        obs = env.reset_all(run.rng)
        for iteration in range(run.start_iteration, config.total_iterations):
            for group in run.optimizer.param_groups:
                group['lr'] = run.lr
            env.max_distance = termination_distance(config, iteration)
            torch.set_num_threads(1)
            stats = collect(run.model, env, world.replay, world.episode, run.rng,
                            st.collect_ticks, obs)
            obs = stats.obs
            _observe_new_ticks(world, st.collect_ticks)
            run.global_ticks += stats.ticks
            torch.set_num_threads(config.torch_threads)
            t_update = time.perf_counter()
            losses = {'world_model': _fit_world_model(world, run.rng, st.world_model_updates)}
            if iteration - run.start_iteration >= st.warmup_iterations:
                losses.update(_fit_policy(run, world, refs, run.rng, st.policy_updates))
            row = _scalars(run, iteration, env, stats, losses, time.perf_counter() - t_update)
            if (iteration + 1) % config.sampler.eval_every == 0:
                row.update(evaluate_run(run, iteration, eval_env, val_env))
                evals.write({**run.last_eval, 'ticks': run.global_ticks,
                             'wall_s': row['wall_s']})
            scalars.write(row)
            progress(progress_line(row, run.last_eval) +
                     f' wm={losses["world_model"]:.3f} pol={losses.get("policy_track", 0):.3f}')
            reason = stop_reason(config, run, iteration, stop_at, stop_requested())
            if checkpoint_due(config, iteration, reason is not None):
                run.save(iteration + 1)
                world.save(out, iteration + 1)
            if reason is not None:
                progress(reason)
                break
        else:
            iteration = config.total_iterations - 1
    return finish(run, iteration)
