"""
How much of what a tracker's search finds at one state is signal: labels for the imitator.

A demonstration label is an action the search found better than the policy's own. This bench
asks whether such a label says something about the *state* or only about one draw of the
search's noise. Along the tracker's path on each motion (the best candidate kept, no
backtracking, until it strays 0.5 m or ``--seconds`` pass), it searches every window's
start twice, independently, and estimates from each draw the change to the policy's first
action that the candidates' returns favour:

- ``best``: the noise of the candidate with the highest return (what the demonstrations
  keep);
- ``es``: the noise weighted by the standardized returns (an evolution strategy's estimate
  of the return's gradient);
- ``mppi``: the noise weighted by ``exp(return / (0.5 std))``.

For an estimate ``e = s + n`` (signal plus independent noise), the two draws' product
``e1 . e2`` averages ``|s|^2``: printed is that over ``|e|^2``, the *signal power fraction*
(1: a label of the state; 0: a label of the draw), and the median cosine of the two draws'
estimates, per noise level, with the number of candidates a search whose physics diverged
and how often the policy's own action was the best.

Usage: python bench/bench_tracker_labels.py --motions @out/motions/bandai_stance/train.txt
           [--checkpoint C] [--locomotion-only] [--max-motions 4] [--seconds 4]
           [--samples 32] [--noise 0.3 0.1 0.03]
"""

import argparse
from dataclasses import replace
import time

from bench_tracker import add_motion_arguments, load_proposal
import numpy as np

WINDOW = 3


def estimates(returns: np.ndarray, noise: np.ndarray) -> dict[str, np.ndarray]:
    """Return what one draw favours (69,) by each rule, from its returns and first noise."""
    ok = np.isfinite(returns)
    r, n = returns[ok], noise[ok]
    z = (r - r.mean()) / (r.std() + 1e-9)
    w = np.exp((r - r.max()) / (0.5 * (r.std() + 1e-9)))
    return {'best': n[np.argmax(r)], 'es': (z[:, None] * n).mean(0),
            'mppi': (w[:, None] * n).sum(0) / w.sum()}


def collect(env, policy, motions, ticks, noise_std, samples, seed):
    """Two draws at every window start of each motion's tracked path; return the records."""
    from simxr_policy.core.sampling_tracker import draw_candidates, TrackerConfig

    config = TrackerConfig(num_samples=samples, window_ticks=WINDOW, noise_std=noise_std)
    rng = np.random.default_rng(seed)
    records = []
    for m in motions:
        last = min(int(env.tracks[m].num_frames) - 1, ticks)
        env.reset(np.arange(env.num_envs), np.full(env.num_envs, m),
                  np.zeros(env.num_envs, dtype=np.int64))
        snapshot, frame = env.physics.snapshot(0), 0
        while frame + WINDOW <= last:
            a, b = (draw_candidates(env, policy, m, snapshot, frame, WINDOW, last, noise_std,
                                    rng, config) for _ in range(2))
            records.append((a, b))
            best = int(np.argmax(a.returns))
            if not np.isfinite(a.returns[best]) or a.distances[:, best].max() >= 0.5:
                break
            snapshot, frame = a.ends[best], frame + WINDOW
    return records


def summarize(records) -> dict[str, float]:
    """Signal power fraction and median cosine per estimate, divergences, own-best share."""
    out = {'states': len(records),
           'diverged': float(np.mean([np.isinf(a.returns).sum() for a, _ in records])),
           'own_best': float(np.mean([np.argmax(a.returns) == 0 for a, _ in records]))}
    for kind in ('best', 'es', 'mppi'):
        e1 = np.array([estimates(a.returns, a.noise[0])[kind] for a, _ in records])
        e2 = np.array([estimates(b.returns, b.noise[0])[kind] for _, b in records])
        dot = (e1 * e2).sum(1)
        cos = dot / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) + 1e-12)
        power = 0.5 * ((e1 ** 2).sum(1) + (e2 ** 2).sum(1))
        out[f'{kind}_signal'] = float(dot.mean() / power.mean())
        out[f'{kind}_cos'] = float(np.median(cos))
    return out


def main() -> None:
    """Measure every noise level on the same motions and print one row each."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    add_motion_arguments(parser)
    parser.add_argument('--max-motions', type=int, default=4)
    parser.add_argument('--noise', type=float, nargs='+', default=[0.3, 0.1, 0.03])
    args = parser.parse_args()

    from simxr_policy.core.env import ImitationEnv
    from simxr_policy.core.sampling_tracker import tracker_env_config, TrackerConfig

    imitator, policy, library, motions = load_proposal(args)
    env_config = replace(tracker_env_config(imitator.env_config,
                                            TrackerConfig(num_samples=args.samples)),
                         num_workers=1)
    ticks = int(round(args.seconds * 30.0))
    print(f'{len(motions)} motions, {args.samples} candidates, windows of {WINDOW} ticks; '
          'signal power fraction (median cosine of the two draws) per estimate')
    with ImitationEnv(env_config, library, auto_reset=False) as env:
        for i, noise_std in enumerate(args.noise):
            t0 = time.perf_counter()
            row = summarize(collect(env, policy, motions, ticks, noise_std,
                                    args.samples, seed=i))
            print(f'noise {noise_std:5.3f}: {row["states"]:4d} states, '
                  f'{row["diverged"]:.2f} candidates diverged a search, own action best in '
                  f'{100 * row["own_best"]:.0f}% | best {row["best_signal"]:6.3f} '
                  f'({row["best_cos"]:6.3f}) | es {row["es_signal"]:6.3f} '
                  f'({row["es_cos"]:6.3f}) | mppi {row["mppi_signal"]:6.3f} '
                  f'({row["mppi_cos"]:6.3f}) | {time.perf_counter() - t0:.0f} s', flush=True)


if __name__ == '__main__':
    main()
