"""
Where a tracked walk's error goes: the pelvis' drift along and across the direction of travel.

Run from the repository root (after ``source scripts/env.sh``):

    python bench/bench_walk_error.py [--checkpoint PATH ...] [--motions SPEC ...]
        [--times 0.25 0.5 1 1.5 2]

Each checkpoint (default: the shipped imitator) plays every motion once from its first
frame with its deterministic action (``core/eval_play.py``, as ``simxr eval imitator``). At
each time, over the motions whose head is still within 0.5 m of the reference (the paper's
rule), it prints the medians of: the pelvis' horizontal error (and its 75th percentile); the
mean body error; the pelvis error along the reference's direction of travel (positive: ahead;
with its quartiles) and across it; what PHC's position kernel ``exp(-100 mean |dp|^2)`` and a
broad root kernel ``exp(-10 d^2)`` still pay; and, per motion until its failure, the pelvis'
mean horizontal speed against the reference's. Checkpoints print side by side, so a run's
effect on drift reads against its warm start. Motions default to procedural walks (no data
needed); the finding in the README used ``@out/bench/future/val_loco.txt``, the 28 locomotion
clips of the Bandai val split.
"""

import argparse

import numpy as np
from simxr_eval.core import criteria
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.eval_play import play_motions, PlayedMotion
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.shipped import shipped_checkpoint
from simxr_policy.core.train_config import eval_env_config
from simxr_policy.core.train_run import deterministic_policy
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library

DEFAULT_MOTIONS = tuple(f'procedural:walk:6:{s}' for s in range(4))
_HEAD = smpl.body_index(smpl.HEAD_BODY)


def play(checkpoint: str, motions: list[str]) -> list[PlayedMotion]:
    """Play every motion once with the checkpoint's deterministic action."""
    imitator = Imitator.load(checkpoint)
    h = imitator.env_config.humanoid
    library = build_library(tuple(motions), h.control_rate_hz, h.height_scale)
    config = eval_env_config(imitator.env_config, len(library.names))
    played: list[PlayedMotion] = []
    with ImitationEnv(config, library, auto_reset=False) as env:
        play_motions(deterministic_policy(imitator.model), env,
                     list(range(len(library.names))), set(), played.append)
    return played


def up_ticks(p: PlayedMotion) -> int:
    """Return the ticks before the head left the reference head by 0.5 m."""
    broken = np.flatnonzero(criteria.broken(criteria.HEAD, sim_head=p.sim_pos[:p.ticks, _HEAD],
                                            headset=p.ref_pos[:p.ticks, _HEAD]))
    return int(broken[0]) if broken.size else p.ticks


def at_tick(played: list[PlayedMotion], t: int) -> dict[str, np.ndarray]:
    """Per motion still up at tick ``t``: the error figures (see the module docstring)."""
    rows = [p for p in played if up_ticks(p) > t]
    if not rows:
        return {}
    sim = np.stack([p.sim_pos[t] for p in rows])
    ref = np.stack([p.ref_pos[t] for p in rows])
    travel = np.stack([p.ref_pos[min(t + 1, p.ticks - 1), 0] - p.ref_pos[max(t - 1, 0), 0]
                       for p in rows])[:, :2]
    direction = travel / np.maximum(np.linalg.norm(travel, axis=-1, keepdims=True), 1e-9)
    pelvis = (sim[:, 0] - ref[:, 0])[:, :2]
    along = np.sum(pelvis * direction, axis=-1)
    across = np.abs(pelvis[:, 0] * direction[:, 1] - pelvis[:, 1] * direction[:, 0])
    body = np.linalg.norm(sim - ref, axis=-1)
    d_root = np.linalg.norm(sim[:, 0] - ref[:, 0], axis=-1)
    return {'pelvis': np.linalg.norm(pelvis, axis=-1), 'body': body.mean(axis=-1),
            'along': along, 'across': across, 'phc_pos': np.exp(-100.0 * np.mean(body ** 2, -1)),
            'root': np.exp(-10.0 * d_root ** 2)}


def speeds(played: list[PlayedMotion], rate_hz: float) -> tuple[float, float]:
    """Median over motions of the mean horizontal pelvis speed until failure (sim, ref)."""
    sim, ref = [], []
    for p in played:
        n = up_ticks(p)
        if n < 2:
            continue
        for out, pos in ((sim, p.sim_pos), (ref, p.ref_pos)):
            step = np.linalg.norm(np.diff(pos[:n, 0, :2], axis=0), axis=-1)
            out.append(step.mean() * rate_hz)
    return float(np.median(sim)), float(np.median(ref))


def report(name: str, played: list[PlayedMotion], times: list[float], rate_hz: float) -> None:
    """Print one checkpoint's table."""
    print(f'\n{name}: {len(played)} motions')
    print(f'{"time s":>7} {"up":>4} {"pelvis mm (p75)":>16} {"body mm":>8} '
          f'{"along mm [q1, q3]":>20} {"across mm":>10} {"PHC pos":>8} {"root k10":>9}')
    for seconds in times:
        f = at_tick(played, int(round(seconds * rate_hz)))
        if not f:
            print(f'{seconds:>7.2f} {0:>4}')
            continue
        q1, med, q3 = np.percentile(f['along'] * 1e3, [25, 50, 75])
        pelvis, p75 = np.median(f['pelvis']) * 1e3, np.percentile(f['pelvis'], 75) * 1e3
        print(f'{seconds:>7.2f} {len(f["pelvis"]):>4} {pelvis:>8.0f} ({p75:>4.0f}) '
              f'{np.median(f["body"]) * 1e3:>8.0f} {med:>+7.0f} [{q1:>+5.0f}, {q3:>+5.0f}] '
              f'{np.median(f["across"]) * 1e3:>10.0f} {np.median(f["phc_pos"]):>8.3f} '
              f'{np.median(f["root"]):>9.3f}')
    sim, ref = speeds(played, rate_hz)
    print(f'pelvis speed until failure (median of motions): {sim:.2f} m/s against the '
          f"reference's {ref:.2f}")


def main() -> None:
    """Play each checkpoint and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--checkpoint', nargs='+', default=None,
                        help='imitator checkpoints (default: the shipped one)')
    parser.add_argument('--motions', nargs='+', default=list(DEFAULT_MOTIONS))
    parser.add_argument('--times', nargs='+', type=float, default=[0.25, 0.5, 1.0, 1.5, 2.0])
    args = parser.parse_args()
    for checkpoint in args.checkpoint or [str(shipped_checkpoint())]:
        rate = Imitator.load(checkpoint).env_config.humanoid.control_rate_hz
        report(checkpoint, play(checkpoint, args.motions), args.times, rate)


if __name__ == '__main__':
    main()
