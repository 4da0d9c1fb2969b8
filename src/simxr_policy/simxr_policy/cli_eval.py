"""
``simxr eval imitator``: score an imitator checkpoint on a motion set, with the PD baseline.

    simxr eval imitator [--checkpoint C] --motions @out/motions/bandai/val.txt
        [--baseline] [--video 3] --out out/eval/imitator

Every motion is played once from its first frame with the checkpoint's deterministic action
and no force other than the PD actuators (``core/evaluate.py``), scored by ``simxr_eval``:
success rates at 0.5 m under the paper's head rule, PHC's mean-body rule and the any-body
rule, mean time up, E_g-mpjpe, E_mpjpe (head-relative), E_pa-mpjpe, E_vel, E_acc, foot
skating, ground penetration and jitter, and a per-joint table. ``--baseline`` scores the
PD-only baseline (the reference pose as target) on the same motions. The run writes
``results.json`` (summary, per joint and per motion), ``per_motion.png`` (time up and
G-MPJPE per motion) and, with ``--video N``, side-by-side videos of the simulated and the reference
humanoid for the first N motions (or those named with ``--clip``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np
from simxr_eval.core.aggregate import aggregate, per_joint_table, summary_table, TABLE_LEGEND
from simxr_policy.cli_student import add_eval_bags
from simxr_policy.core.evaluate import by_collection, by_kind, EvalResult, Trajectory
from simxr_policy.core.imitator import evaluate_imitator, Imitator
from simxr_policy.core.shipped import shipped_checkpoint
from simxr_policy.errors import PolicyError
from simxr_sim.core.progress import ProgressBar
from simxr_sim.core.reference import build_library, MotionLibrary
from simxr_sim.errors import SimError

# PHC's published AMASS figures (Luo et al. 2023; success under PHC's own rule) as the shared
# notes quote them; the rest is not quoted.
PHC_AMASS = {'success_rate_phc': 0.989, 'g_mpjpe_mm': 37.5, 'acc_mm': 3.3}


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``eval`` command (sub-command ``imitator``) to ``subparsers``."""
    parser = subparsers.add_parser('eval', help='evaluate policies on motion sets')
    sub = parser.add_subparsers(dest='eval_command', required=True)
    imitator = sub.add_parser('imitator', help='score an imitator checkpoint')
    imitator.add_argument('--checkpoint', default=None,
                          help='a checkpoint of "simxr train imitator" (default: the shipped '
                          'imitator)')
    imitator.add_argument('--motions', nargs='+', default=['procedural:walk:10:7',
                                                           'procedural:wave:10:7'],
                          help='motion specs: .npz, procedural:..., @list.txt')
    imitator.add_argument('--baseline', action='store_true',
                          help='also score the PD-only baseline on the same motions')
    imitator.add_argument('--video', type=int, default=0, metavar='N',
                          help='side-by-side videos of the first N motions')
    imitator.add_argument('--clip', action='append', default=[],
                          help='a motion name to make a video of (repeatable)')
    imitator.add_argument('--out', default='out/eval/imitator', help='results folder')
    imitator.set_defaults(run=run_imitator)
    add_eval_bags(sub)
    return parser


def run_imitator(args: argparse.Namespace) -> int:
    """Evaluate; return 0, or 2 on a bad checkpoint or motion set."""
    try:
        path = Path(args.checkpoint) if args.checkpoint else shipped_checkpoint()
        imitator = Imitator.load(path)
        humanoid = imitator.env_config.humanoid
        library = build_library(args.motions, humanoid.control_rate_hz, humanoid.height_scale)
    except (PolicyError, SimError) as exc:
        print(f'simxr eval imitator: {exc}', file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = imitator.meta
    print(f'checkpoint {path}: iteration {meta.get("iteration")}, '
          f'{meta.get("global_ticks", 0):,} training ticks; training aids: '
          f'{meta.get("training_aids", "?")}; {len(library.names)} motions', flush=True)
    clips = list(args.clip) + [n for n in library.names[:args.video] if n not in args.clip]
    with ProgressBar(unit='clips', label='imitator') as bar:
        results = {'imitator': evaluate_imitator(imitator, library, record=clips,
                                                 progress=bar.update)}
    if args.baseline:
        with ProgressBar(unit='clips', label='PD-only baseline') as bar:
            results['PD-only baseline'] = evaluate_imitator(
                imitator, library, pd_baseline=True, progress=bar.update)
    print(f'\n{len(library.names)} motions, 0.5 m, deterministic, no external force')
    rows = {name: result.summary() for name, result in results.items()}
    splits = {'by_collection': {n: by_collection(r) for n, r in results.items()},
              'by_kind': {n: by_kind(r) for n, r in results.items()}}
    for groups in splits.values():   # e.g. Bandai's dataset-1 and dataset-2; in place
        if len(groups['imitator']) > 1:
            rows.update({f'{name} {c}': part.summary() for name, parts in groups.items()
                         for c, part in parts.items()})
    print(summary_table({**rows, 'PHC (AMASS, pub.)': PHC_AMASS}, name_width=28))
    print(TABLE_LEGEND)
    print('\nimitator per joint (mm):')
    print(per_joint_table(aggregate([m.episode for m in results['imitator'].motions])))
    report = {'checkpoint': str(path), 'iteration': meta.get('iteration'),
              'training_ticks': meta.get('global_ticks'), 'motions': list(args.motions),
              **{k: v.as_dict() for k, v in results.items()},
              **{split: {k: {c: part.summary() for c, part in parts.items()}
                         for k, parts in groups.items()} for split, groups in splits.items()}}
    (out / 'results.json').write_text(json.dumps(report, indent=2))
    plot = plot_per_motion(results, out / 'per_motion.png')
    videos = [render_side_by_side(results['imitator'].trajectories[c], library, c, humanoid,
                                  out / f'{_safe(c)}.mp4') for c in clips
              if c in results['imitator'].trajectories]
    print(f'\nwrote {out / "results.json"}, {plot}' +
          ''.join(f', {v}' for v in videos))
    return 0


def plot_per_motion(results: dict[str, EvalResult], path: Path) -> Path:
    """Bar plot of the time up (fraction of the motion) and G-MPJPE per motion."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    names = [m.name for m in next(iter(results.values())).motions]
    order = np.argsort([m.time_up_s / max(m.duration_s, 1e-9)
                        for m in results['imitator'].motions])
    fig, axes = plt.subplots(2, 1, figsize=(max(8, 0.08 * len(names)), 7), sharex=True)
    width = 0.8 / len(results)
    for k, (label, result) in enumerate(results.items()):
        ms = [result.motions[i] for i in order]
        x = np.arange(len(ms)) + k * width
        axes[0].bar(x, [m.time_up_s / max(m.duration_s, 1e-9) for m in ms], width, label=label)
        axes[1].bar(x, [m.episode.figures.g_mpjpe_mm for m in ms], width, label=label)
    axes[0].set(ylabel='fraction of the motion up', ylim=(0, 1.05),
                title="per motion (sorted by the imitator's time up)")
    axes[1].set(ylabel='G-MPJPE (mm)')
    axes[0].legend(fontsize=8)
    if len(names) <= 60:
        axes[1].set_xticks(np.arange(len(names)))
        axes[1].set_xticklabels([_safe(names[i])[-28:] for i in order], rotation=90,
                                fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def render_side_by_side(traj: Trajectory, library: MotionLibrary, name: str, humanoid,
                        path: Path) -> Path:
    """Video: the simulated humanoid (left) and its reference (right), at the control rate."""
    from simxr_sim.core.render import AvatarRenderer, side_by_side, write_video
    track = library[name]
    renderer = AvatarRenderer(humanoid, width=400, height=300)

    def frames():
        for i in range(len(traj.frames)):
            f = int(min(traj.frames[i], track.num_frames - 1))
            sim = renderer.render(traj.root_pos[i], traj.root_quat[i], traj.hinges[i])
            ref = renderer.render(track.body_pos[f, 0], track.body_quat[f, 0],
                                  track.hinge_pos[f])
            yield side_by_side([(sim, 'simulated (imitator)'), (ref, 'reference')])
    try:
        with ProgressBar(unit='frames', label=f'video {name}') as bar:
            return write_video(bar.iterate(frames(), len(traj.frames)), path,
                               humanoid.control_rate_hz).path   # raises if none was written
    finally:
        renderer.close()


def _safe(name: str) -> str:
    return ''.join(c if c.isalnum() or c in '-_.' else '_' for c in Path(name).stem or name)
