"""
The sampling-based tracker against its proposal, the imitator alone, on the same motions.

Each motion starts on its first frame with the reference velocities and runs for at most
``--seconds``; a motion *holds* while no body is 0.5 m from the reference (the strict any-body
rule). Printed per motion and as medians, side by side: the seconds held by the imitator's
deterministic actions alone (the baseline), by the tracker with each selection rule
('best': SAMCON, 'average': MPPI), and the physics ticks each spent per committed tick.

Usage: python bench/bench_tracker.py --motions @out/motions/bandai_stance/val.txt
           [--checkpoint C] [--locomotion-only] [--max-motions 6] [--seconds 4]
           [--samples 32]
"""

import argparse
from dataclasses import replace
import statistics
import time


def _held_alone(policy, imitator, library, motions: list[int], ticks: int) -> dict[int, int]:
    """Ticks the policy alone holds each motion (at most ``ticks``), by ``core.evaluate``."""
    from simxr_policy.core.env import ImitationEnv
    from simxr_policy.core.evaluate import evaluate
    from simxr_policy.core.train_config import eval_env_config

    names = tuple(library.names[m] for m in motions)
    with ImitationEnv(eval_env_config(imitator.env_config, len(names)), library,
                      auto_reset=False) as env:
        result = evaluate(policy, env, names)
    held = {}
    for m, r in zip(motions, result.motions):
        failed = r.episode.failure_frame_any_body
        held[m] = min(ticks, r.episode.frames if failed is None else failed)
    return held


def add_motion_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments both tracker benches take: the proposal and the motions."""
    parser.add_argument('--motions', nargs='+', required=True)
    parser.add_argument('--checkpoint', default=None)
    parser.add_argument('--locomotion-only', action='store_true')
    parser.add_argument('--seconds', type=float, default=4.0)
    parser.add_argument('--samples', type=int, default=32)


def load_proposal(args: argparse.Namespace):
    """Return (imitator, its deterministic policy, the library, the motion indices)."""
    import torch
    from simxr_policy.core.evaluate import LOCOMOTION_SPEED_MPS, reference_speed
    from simxr_policy.core.imitator import Imitator
    from simxr_policy.core.shipped import shipped_checkpoint
    from simxr_policy.core.train_run import deterministic_policy
    from simxr_sim.core.reference import build_library

    torch.set_num_threads(1)
    imitator = Imitator.load(args.checkpoint or shipped_checkpoint())
    library = build_library(list(args.motions), 30.0)
    motions = [i for i, n in enumerate(library.names) if not args.locomotion_only or
               reference_speed(library[n]) >= LOCOMOTION_SPEED_MPS][:args.max_motions]
    return imitator, deterministic_policy(imitator.model), library, motions


def main() -> None:
    """Run the comparison and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    add_motion_arguments(parser)
    parser.add_argument('--max-motions', type=int, default=6)
    args = parser.parse_args()

    from simxr_policy.core.env import ImitationEnv
    from simxr_policy.core.sampling_tracker import track, tracker_env_config, TrackerConfig

    imitator, policy, library, motions = load_proposal(args)
    ticks = int(round(args.seconds * 30.0))
    base = TrackerConfig(num_samples=args.samples, max_retries=3, max_ticks=ticks)
    variants = {'best': base, 'average': replace(base, selection='average')}
    env_config = replace(tracker_env_config(imitator.env_config, base), num_workers=1)
    rows = []
    alone = _held_alone(policy, imitator, library, motions, ticks)
    with ImitationEnv(env_config, library, auto_reset=False) as env:
        for m in motions:
            length = min(ticks, int(env.tracks[m].num_frames) - 1)
            row = {'motion': library.names[m], 'alone': min(alone[m], length) / 30.0}
            for name, config in variants.items():
                t0 = time.perf_counter()
                result = track(env, policy, m, config)
                row[name] = result.first_failure() / 30.0
                row[f'{name}_cost'] = result.sim_ticks / max(len(result.actions), 1)
                row[f'{name}_s'] = time.perf_counter() - t0
            row['length'] = length / 30.0
            rows.append(row)
            print(f"{row['motion'][:44]:44s} {row['length']:4.1f} s: alone {row['alone']:4.1f} "
                  f"s | best {row['best']:4.1f} s ({row['best_cost']:.0f} ticks/tick, "
                  f"{row['best_s']:.0f} s) | average {row['average']:4.1f} s "
                  f"({row['average_cost']:.0f} ticks/tick, {row['average_s']:.0f} s)",
                  flush=True)
    held = {k: statistics.median(r[k] for r in rows) for k in ('alone', 'best', 'average')}
    whole = {k: sum(r[k] >= r['length'] - 1e-9 for r in rows) for k in held}
    print(f'\n{len(rows)} motions, {args.seconds:g} s at most, {args.samples} samples: '
          f'seconds held, median (motions held to the end): imitator alone {held["alone"]:.1f} '
          f'({whole["alone"]}), tracker best {held["best"]:.1f} ({whole["best"]}), '
          f'tracker average {held["average"]:.1f} ({whole["average"]})')


if __name__ == '__main__':
    main()
