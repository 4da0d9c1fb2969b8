"""
Training-environment throughput and physics fidelity, before and after, side by side.

Run from the repository root (after ``source scripts/env.sh``):

    python bench/bench_env_throughput.py throughput [--before REV] [--envs 64 128]
        [--motions SPEC ...] [--clips 64] [--variant 'LABEL=KEY=VALUE,...' ...]
    python bench/bench_env_throughput.py fidelity [--motions SPEC ...] [--clips 74]
        [--variant 'LABEL=KEY=VALUE,...' ...]

``throughput`` runs the rollout half of a training iteration (observation normaliser,
actor sample and log-prob, critic, the truncation bootstrap, ``ImitationEnv.step``: PD
targets, physics, state, reward, termination, resets, observations) with the code of git
revision ``--before`` (exported to a temporary folder) and with the working tree, each in
its own process, in interleaved rounds so that host noise (a training run shares the cores)
hits them alike. Each ``--variant`` adds a working-tree run with ``EnvConfig`` overrides
(``humanoid.physics_dt=0.008333333333333333``). It prints env-ticks/s, the median and p99
of the wall time per batched tick, the physics share (``BatchPhysics.step``), the policy
share and the ratios to the first row (of env-ticks/s, and of median ticks, which a stall
of the shared host moves less).

``fidelity`` plays every clip once from its first frame under the PD-only baseline (zero
residual: the next reference pose as the PD target, no force but the actuators) and, with
``--checkpoint``, under that imitator (trained on the default physics), for the default
physics and each variant, and prints per variant: success at 0.5 m (no body that far from
the reference until the last frame), mean time up, E_g-mpjpe over the paper's 11 joints
while up, physics divergences (while up / in every tick played), and a 10 s stand test
(rest pose, zero targets: seconds until the head drops below 1 m, 10 = stood). Motions
default to 12 procedural clips; pass Bandai clips as
``--motions @out/motions/bandai/val.txt``.
"""

import argparse
from pathlib import Path
import statistics
import tempfile
import time

import numpy as np
from side_by_side import source_tree, TreeProcess

DEFAULT_MOTIONS = tuple(f'procedural:{k}:10:{s}' for k in
                        ('stand', 'walk', 'turn', 'wave', 'squat', 'step') for s in (0, 1))

# The child measures one code tree; it uses only APIs that the old tree has too.
_CHILD = r"""
import json, sys, time
from dataclasses import replace
import numpy as np, torch
from simxr_policy.core.config_io import apply_overrides, from_dict, to_dict
from simxr_policy.core.env import EnvConfig, ImitationEnv
from simxr_policy.core.networks import ActorCritic
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library


def main():
    args = json.loads(sys.argv[1])
    cfg = from_dict(EnvConfig, apply_overrides(to_dict(EnvConfig()), args['set']))
    cfg = replace(cfg, num_envs=args['envs'])
    h = cfg.humanoid
    library = build_library(tuple(args['motions']), h.control_rate_hz, h.height_scale)
    torch.manual_seed(0)
    torch.set_num_threads(1)
    model = ActorCritic(cfg.obs_size, smpl.NUM_DOF)
    rng = np.random.default_rng(0)
    with ImitationEnv(cfg, library) as env:
        physics_s, step = [], env.physics.step

        def timed(targets):
            t0 = time.perf_counter()
            out = step(targets)
            physics_s.append(time.perf_counter() - t0)
            return out
        env.physics.step = timed
        obs = env.reset_all(rng)
        print(json.dumps({'ready': True}), flush=True)
        for line in sys.stdin:
            ticks = json.loads(line)['ticks']
            if not ticks:
                break
            tick_s, policy_s, diverged = [], [], 0
            del physics_s[:]
            for _ in range(ticks):
                t0 = time.perf_counter()
                o = torch.as_tensor(obs, dtype=torch.float32)
                model.obs_norm.update(o)
                on = model.obs_norm(o)
                with torch.no_grad():
                    dist = model.distribution(on)
                    action = dist.sample()
                    dist.log_prob(action).sum(-1)
                    model.value(on)
                t1 = time.perf_counter()
                out = env.step(action.numpy(), rng)
                t2 = time.perf_counter()
                if out.truncated.any():
                    with torch.no_grad():
                        model.value(model.obs_norm(torch.as_tensor(out.final_obs,
                                                                   dtype=torch.float32)))
                obs = out.obs
                t3 = time.perf_counter()
                tick_s.append(t3 - t0)
                policy_s.append((t1 - t0) + (t3 - t2))
                diverged += len(env.physics.last_reasons)
            print(json.dumps({'tick': tick_s, 'policy': policy_s, 'physics': physics_s,
                              'diverged': diverged}), flush=True)


if __name__ == '__main__':
    main()
"""


def _parse_variant(text: str) -> tuple[str, list[str]]:
    label, _, sets = text.partition('=')
    if not sets:
        raise SystemExit(f'--variant {text!r}: write LABEL=KEY=VALUE[,KEY=VALUE...]')
    return label, [s for s in sets.split(',') if s]


def bench_throughput(args: argparse.Namespace) -> None:
    """Interleaved rounds of the rollout loop: before (git rev) and after (working tree)."""
    motions = _motions(args)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        script = tmp_path / 'child.py'
        script.write_text(_CHILD)
        trees = {'before': source_tree(args.before, tmp_path),
                 'after': source_tree('worktree', tmp_path)}
        rows = [(f'before ({args.before})', 'before', []), ('after', 'after', [])]
        rows += [(label, 'after', sets) for label, sets in map(_parse_variant, args.variant)]
        print(f'{len(motions)} motions; rounds of {args.ticks} ticks x {args.rounds} '
              '(first dropped), interleaved')
        for n in args.envs:
            children = [TreeProcess(script, trees[tree],
                                    {'envs': n, 'motions': motions, 'set': sets})
                        for _, tree, sets in rows]
            results = [{'tick': [], 'policy': [], 'physics': [], 'diverged': 0} for _ in rows]
            try:
                for r in range(args.rounds):
                    for child, acc in zip(children, results):
                        out = child.run(args.ticks)
                        if r == 0:
                            continue
                        for k in ('tick', 'policy', 'physics'):
                            acc[k] += out[k]
                        acc['diverged'] += out['diverged']
            finally:
                for child in children:
                    child.close()
            _print_throughput(n, [label for label, _, _ in rows], results)


def _print_throughput(n: int, labels: list[str], results: list[dict]) -> None:
    print(f'\n{f"{n} envs":<28} {"env-ticks/s":>11} {"tick median":>11} {"p99":>8} '
          f'{"physics":>8} '
          f'{"policy":>7} {"other":>6} {"div":>4} {"ratio":>6} {"of medians":>10}')
    base = None
    for label, r in zip(labels, results):
        tick = np.array(r['tick'])
        rate, median = n * len(tick) / tick.sum(), float(np.median(tick))
        base = base or (rate, median)
        phys, pol = sum(r['physics']) / tick.sum(), sum(r['policy']) / tick.sum()
        print(f'{label:<28.28} {rate:11.0f} {1e3 * median:8.1f} ms '
              f'{1e3 * np.percentile(tick, 99):5.1f} ms {100 * phys:6.1f}% {100 * pol:6.1f}% '
              f'{100 * (1 - phys - pol):5.1f}% {r["diverged"]:4d} {rate / base[0]:5.2f}x '
              f'{base[1] / median:9.2f}x')


def _motions(args: argparse.Namespace) -> list[str]:
    from simxr_sim.core.reference import expand_specs
    names = list(expand_specs(tuple(args.motions or DEFAULT_MOTIONS)))
    step = max(1, len(names) // args.clips)
    return [str(m) for m in names[::step][:args.clips]]


def _play(env, policy, max_ticks: int) -> list[dict]:
    """Play each motion of the env's library once from frame 0; ``policy`` maps obs to actions."""
    from simxr_sim.core.humanoid import smpl
    metric = np.array([smpl.body_index(b) for b in smpl.METRIC_BODIES])
    rows = []
    for start in range(0, len(env.names), env.num_envs):
        chunk = list(range(start, min(start + env.num_envs, len(env.names))))
        motion = np.array(chunk + [chunk[0]] * (env.num_envs - len(chunk)))
        env.reset(np.arange(env.num_envs), motion, np.zeros(env.num_envs, dtype=np.int64))
        env.state = env.physics.read_state()
        obs = env.observe()
        last = np.minimum(np.array([env.tracks[m].num_frames - 1 for m in motion]), max_ticks)
        up = np.arange(env.num_envs) < len(chunk)
        ticks_up, err_sum = np.zeros(env.num_envs, dtype=np.int64), np.zeros(env.num_envs)
        div_up, div_all = np.zeros(env.num_envs, dtype=np.int64), np.zeros(env.num_envs, int)
        for _ in range(int(last[:len(chunk)].max())):
            out = env.step(policy(obs), rng=None)
            obs = out.obs
            diverged = np.zeros(env.num_envs, dtype=bool)
            diverged[list(env.physics.last_reasons)] = True
            div_up += diverged & up
            div_all += diverged
            dist = np.linalg.norm(env.state.body_pos - env.reference(env.frame).pos, axis=-1)
            up &= (dist.max(axis=-1) <= 0.5) & (env.frame <= last)
            ticks_up += up
            err_sum += np.where(up, dist[:, metric].mean(axis=-1), 0.0)
            if not up.any() and not env.auto_reset:
                break
        for j in range(len(chunk)):
            rows.append({'success': bool(ticks_up[j] >= last[j]), 'up_s': ticks_up[j] / 30.0,
                         'frames': int(ticks_up[j]), 'err_sum': float(err_sum[j]),
                         'div_up': int(div_up[j]), 'div_all': int(div_all[j])})
    return rows


def _stand_seconds(humanoid, seconds: float = 10.0) -> float:
    """Seconds the rest pose stands on zero targets (until the head drops below 1 m)."""
    from simxr_sim.core.humanoid import smpl
    from simxr_sim.core.physics import Physics
    physics = Physics(humanoid)
    head = smpl.body_index(smpl.HEAD_BODY)
    zero = np.zeros(smpl.NUM_DOF)
    for tick in range(int(seconds * humanoid.control_rate_hz)):
        physics.step(zero)
        if physics.read_state().body_pos[head, 2] < 1.0:
            return tick / humanoid.control_rate_hz
    return seconds


def bench_fidelity(args: argparse.Namespace) -> None:
    """PD-only baseline (and a checkpoint) on each physics variant, and a stand test."""
    from dataclasses import replace
    from simxr_policy.core.config_io import apply_overrides, from_dict, to_dict
    from simxr_policy.core.env import EnvConfig, ImitationEnv
    from simxr_sim.core.reference import build_library
    import torch
    motions = _motions(args)
    variants = [('default', [])] + [_parse_variant(v) for v in args.variant]
    base = EnvConfig(num_envs=min(args.envs[0], len(motions)), random_start=False,
                     max_episode_ticks=None, max_distance=0.5)
    policies = {'PD-only': (base, lambda obs: np.zeros((len(obs), 69)))}
    if args.checkpoint:
        from simxr_policy.core.imitator import Imitator
        imitator = Imitator.load(args.checkpoint)
        torch.set_num_threads(1)

        def act(obs: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return imitator.model.act_deterministic(
                    torch.as_tensor(obs, dtype=torch.float32)).numpy()
        policies[Path(args.checkpoint).stem] = (
            replace(imitator.env_config, num_envs=base.num_envs, random_start=False,
                    max_episode_ticks=None, max_distance=0.5), act)
    library = build_library(tuple(motions), base.humanoid.control_rate_hz,
                            base.humanoid.height_scale)
    max_ticks = int(args.max_seconds * base.humanoid.control_rate_hz)
    print(f'{len(motions)} motions from frame 0 (at most {args.max_seconds:g} s each), '
          'success: no body 0.5 m from the reference; no external force. div: physics '
          'divergences while up / in all ticks played; stand: seconds the rest pose stands')
    print(f'{"physics":<28} {"policy":<22} {"Succ":>6} {"up (s)":>7} {"G-MPJPE":>8} '
          f'{"div up/all":>11} {"stand (s)":>9} {"wall s":>7}')
    for label, sets in variants:
        for name, (env_config, policy) in policies.items():
            cfg = from_dict(EnvConfig, apply_overrides(to_dict(env_config), sets))
            start = time.perf_counter()
            with ImitationEnv(cfg, library, auto_reset=False) as env:
                rows = _play(env, policy, max_ticks)
            wall = time.perf_counter() - start
            frames = sum(r['frames'] for r in rows)
            divs = f'{sum(r["div_up"] for r in rows)}/{sum(r["div_all"] for r in rows)}'
            print(f'{label:<28.28} {name:<22.22} '
                  f'{100 * np.mean([r["success"] for r in rows]):5.1f}% '
                  f'{statistics.mean(r["up_s"] for r in rows):7.2f} '
                  f'{1e3 * sum(r["err_sum"] for r in rows) / max(frames, 1):7.1f} '
                  f'{divs:>11} {_stand_seconds(cfg.humanoid):9.1f} {wall:7.1f}', flush=True)


def main() -> None:
    """Parse the command line and run one benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='bench', required=True)
    for name in ('throughput', 'fidelity'):
        p = sub.add_parser(name)
        p.add_argument('--motions', nargs='*', default=None, help='motion specs')
        p.add_argument('--clips', type=int, default=64 if name == 'throughput' else 74,
                       help='an even spread of at most this many of the motions')
        p.add_argument('--envs', type=int, nargs='+', default=[64])
        p.add_argument('--variant', action='append', default=[],
                       help="'LABEL=KEY=VALUE,...' with EnvConfig keys, e.g. "
                       "'4 substeps=humanoid.physics_dt=0.008333333333333333'")
    thr = sub.choices['throughput']
    thr.add_argument('--before', default='fe3f3e1~1',
                     help='git revision of the baseline (default: before mujoco.batch)')
    thr.add_argument('--ticks', type=int, default=24, help='ticks per round')
    thr.add_argument('--rounds', type=int, default=6)
    fid = sub.choices['fidelity']
    fid.add_argument('--max-seconds', type=float, default=20.0)
    fid.add_argument('--checkpoint', default=None,
                     help='also evaluate this imitator checkpoint on every physics variant')
    args = parser.parse_args()
    (bench_throughput if args.bench == 'throughput' else bench_fidelity)(args)


if __name__ == '__main__':
    main()
