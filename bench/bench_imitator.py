"""
Imitator benchmarks: environment throughput, PPO update cost, and a checkpoint's evaluation.

Run from the repository root (after ``source scripts/env.sh``):

    python bench/bench_imitator.py throughput [--envs 16 64 256] [--ticks 256]
    python bench/bench_imitator.py eval --checkpoint PATH [--motions SPEC ...]

``throughput`` prints the medians of control ticks/s of the batched training environment
with the policy in the loop (observations, normalizer, actor and critic, physics in worker
processes), the cost of one PPO update of a 64 x 32 rollout, and the implied wall time per
million ticks. ``eval`` plays every motion once with the checkpoint's deterministic action
and with the PD-only baseline (residual 0: the reference pose as PD target) and prints them
side by side, scored by ``simxr_eval`` (the table of ``simxr eval imitator``): success rates
at 0.5 m under the head, PHC and any-body rules, mean time up, E_g-mpjpe, E_mpjpe
(head-relative), E_pa-mpjpe, E_vel, E_acc and the plausibility figures. By default it
evaluates the procedural motions of config/imitator.yaml (seeds 0-1) and of seeds that run
never sees (7-8); ``--motions`` takes any motion specs.
"""

import argparse
from dataclasses import replace
import json
import statistics
import time

import numpy as np
from simxr_eval.core.aggregate import summary_table, TABLE_LEGEND
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.imitator import evaluate_imitator, Imitator
from simxr_policy.core.networks import ActorCritic
from simxr_policy.core.ppo import compute_gae, ppo_update, PPOConfig, RolloutBuffer
from simxr_policy.core.train_config import DEFAULT_MOTIONS, TrainConfig
from simxr_policy.core.train_run import load_library
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library
import torch

HELD_OUT = tuple(f'procedural:{k}:10:{s}' for k in
                 ('stand', 'walk', 'turn', 'wave', 'squat', 'step') for s in (7, 8))


def bench_throughput(envs: list[int], ticks: int, repeats: int) -> None:
    """Ticks/s of the environment with the policy in the loop, and PPO update cost."""
    cfg = TrainConfig()
    library = load_library(cfg)
    model = ActorCritic(cfg.env.obs_size, smpl.NUM_DOF)
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    print(f'{"envs":>6} {"ticks/s (median)":>17} {"runs":>30}')
    for n in envs:
        with ImitationEnv(replace(cfg.env, num_envs=n), library) as env:
            obs = env.reset_all(rng)
            rates = []
            for _ in range(repeats):
                start = time.perf_counter()
                for _ in range(max(ticks // n, 4)):
                    o = torch.as_tensor(obs, dtype=torch.float32)
                    model.obs_norm.update(o)
                    on = model.obs_norm(o)
                    with torch.no_grad():
                        action = model.distribution(on).sample()
                        model.value(on)
                    obs = env.step(action.numpy(), rng).obs
                rates.append(n * max(ticks // n, 4) / (time.perf_counter() - start))
        print(f'{n:6d} {statistics.median(rates):17.0f} {str([round(r) for r in rates]):>30}')
    ppo = PPOConfig()
    torch.set_num_threads(cfg.torch_threads)
    n, steps = cfg.env.num_envs, ppo.rollout_steps
    buf = RolloutBuffer(steps, n, cfg.env.obs_size, smpl.NUM_DOF)
    buf.obs.normal_()
    buf.actions.normal_()
    buf.rewards.uniform_()
    adv, ret = compute_gae(buf.rewards, buf.values, buf.dones, torch.zeros(n), 0.97, 0.95)
    opt = torch.optim.Adam(model.parameters(), lr=3e-4)
    costs = []
    for _ in range(repeats):
        start = time.perf_counter()
        ppo_update(model, opt, buf.flat(adv, ret), ppo)
        costs.append(time.perf_counter() - start)
    update = statistics.median(costs)
    print(f'PPO update ({n} x {steps} samples, {ppo.epochs} epochs x {ppo.minibatches} '
          f'minibatches, {cfg.torch_threads} threads): {update:.3f} s median')
    params = sum(p.numel() for p in model.parameters())
    print(f'networks: {params:,} parameters (actor {cfg.network.actor_hidden}, critic '
          f'{cfg.network.critic_hidden}); obs {cfg.env.obs_size}, actions {smpl.NUM_DOF}')
    print(f'update share per 1M ticks: {update * 1e6 / (n * steps) / 60:.1f} min')


def bench_eval(checkpoint: str, motion_sets: dict[str, tuple[str, ...]],
               out_json: str | None) -> None:
    """Evaluate a checkpoint and the PD-only baseline side by side on each motion set."""
    imitator = Imitator.load(checkpoint)
    env_cfg = imitator.env_config
    print(f'checkpoint {checkpoint}: iteration {imitator.meta.get("iteration")}, '
          f'{imitator.meta.get("global_ticks", 0):,} training ticks, '
          f'{imitator.meta.get("wall_s", 0) / 60:.1f} min; training aids: '
          f'{imitator.meta.get("training_aids", "?")}')
    report = {}
    for label, motions in motion_sets.items():
        library = build_library(motions, env_cfg.humanoid.control_rate_hz,
                                env_cfg.humanoid.height_scale)
        results = {'imitator': evaluate_imitator(imitator, library),
                   'PD-only baseline': evaluate_imitator(imitator, library, pd_baseline=True)}
        print(f'\n{label} ({len(motions)} motions, 0.5 m, no external force)')
        print(summary_table({name: r.summary() for name, r in results.items()}, 26))
        print('per motion, time up (s) imitator / baseline: ' + ', '.join(
            f'{a.name.split(":", 1)[1]} {a.time_up_s:.1f}/{b.time_up_s:.1f}' for a, b in
            zip(results['imitator'].motions, results['PD-only baseline'].motions)))
        report[label] = {k: v.as_dict() for k, v in results.items()}
    print(f'\n{TABLE_LEGEND}\nPHC on AMASS (published, its own rule): Succ 98.9%, G-MPJPE '
          '37.5 mm, Acc 3.3; the errors above are over the frames before the head-rule '
          'failure.')
    if out_json:
        with open(out_json, 'w') as f:
            json.dump(report, f, indent=2)


def main() -> None:
    """Parse the command line and run one benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='bench', required=True)
    thr = sub.add_parser('throughput')
    thr.add_argument('--envs', type=int, nargs='+', default=[16, 64, 256])
    thr.add_argument('--ticks', type=int, default=2048, help='ticks per run (all envs)')
    thr.add_argument('--repeats', type=int, default=3)
    ev = sub.add_parser('eval')
    ev.add_argument('--checkpoint', required=True)
    ev.add_argument('--motions', nargs='*', default=None,
                    help='motion specs (default: procedural motions of seeds 0-1 and 7-8; for the '
                    'shipped imitator pass @out/motions/bandai/val.txt)')
    ev.add_argument('--json', default=None, help='also write the results here')
    args = parser.parse_args()
    if args.bench == 'throughput':
        bench_throughput(args.envs, args.ticks, args.repeats)
    else:
        sets = {'given motions': tuple(args.motions)} if args.motions else {
            'procedural seeds 0-1': DEFAULT_MOTIONS, 'procedural seeds 7-8': HELD_OUT}
        bench_eval(args.checkpoint, sets, args.json)


if __name__ == '__main__':
    main()
