"""
What a training run writes as it goes: JSONL scalar logs, the progress line, the curve.

``ScalarLog`` is shared by the imitator's PPO and the student's distillation: one row of
TensorBoard-style tags (``reward/pos``, ``loss/value_loss``) per iteration, truncated to the
resumed iteration on restart so a resumed run's log reads as one run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from simxr_policy.core.reward import TERMS


class ScalarLog:
    """Append-only JSONL scalar log, truncated to the resumed iteration on restart."""

    def __init__(self, path: Path, resume_from: int) -> None:
        self.path = path
        rows = []
        if resume_from > 0 and path.is_file():
            rows = [r for r in (json.loads(x) for x in path.read_text().splitlines() if x)
                    if r['iteration'] < resume_from]
        path.write_text(''.join(json.dumps(r) + '\n' for r in rows))

    def write(self, row: dict) -> None:
        """Append ``row``."""
        with self.path.open('a') as f:
            f.write(json.dumps(row) + '\n')


def progress_line(row: dict, last_eval: dict | None) -> str:
    """One line of an imitator iteration: reward terms, episode length, speed, evaluations."""
    terms = ' '.join(f'{k}={row[f"reward/{k}"]:.3f}' for k in TERMS)
    line = (f'it {row["iteration"]:5d} ticks {row["ticks"]:>9,} r={row["reward/total"]:.3f} '
            f'[{terms}] ep_len={row["episode/length"]:.1f} '
            f'{row["perf/ticks_per_s"]:.0f} ticks/s')
    if last_eval is not None:
        line += (f' | succ {last_eval["success_rate"]:.2f} up '
                 f'{last_eval["mean_time_up_s"]:.1f}s g-mpjpe {last_eval["g_mpjpe_mm"]:.0f}mm')
        if 'val' in last_eval:
            val = last_eval['val']
            line += (f' | val succ {val["success_rate"]:.2f} g-mpjpe '
                     f'{val["g_mpjpe_mm"]:.0f}mm')
    return line


def plot_evaluations(ax, evals: list[dict], x_key: str, x_scale: float) -> None:
    """Success (left axis) and G-MPJPE (right axis) of the train / val evaluations."""
    if not evals:
        return
    x = np.array([e[x_key] for e in evals]) / x_scale
    ax.plot(x, [e['success_rate'] for e in evals], 'o-', label='success, train')
    ax2 = ax.twinx()
    ax2.plot(x, [e['g_mpjpe_mm'] for e in evals], 'r^-', label='G-MPJPE train (mm)')
    val = [e for e in evals if 'val' in e]
    if val:
        xv = np.array([e[x_key] for e in val]) / x_scale
        ax.plot(xv, [e['val']['success_rate'] for e in val], 's-', label='success, val')
        ax2.plot(xv, [e['val']['g_mpjpe_mm'] for e in val], 'mv--', label='G-MPJPE val (mm)')
    ax2.set_ylabel('G-MPJPE (mm)')
    ax2.legend(loc='lower right', fontsize=7)
    ax.legend(loc='upper left', fontsize=7)


def plot_learning_curve(out_dir: str | Path) -> Path:
    """Write ``learning_curve.png`` from ``scalars.jsonl`` and ``evals.jsonl``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out = Path(out_dir)
    rows = [json.loads(x) for x in (out / 'scalars.jsonl').read_text().splitlines() if x]
    evals = [json.loads(x) for x in (out / 'evals.jsonl').read_text().splitlines() if x] \
        if (out / 'evals.jsonl').is_file() else []
    ticks = np.array([r['ticks'] for r in rows]) / 1e6
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for k in ('total', *TERMS):
        # .get: runs logged before a term existed
        axes[0].plot(ticks, [r.get(f'reward/{k}', np.nan) for r in rows], label=k, lw=1)
    axes[0].set(xlabel='env ticks (M)', ylabel='reward per tick', title='reward terms')
    axes[0].legend(fontsize=7)
    axes[1].plot(ticks, [r['episode/length'] for r in rows], lw=1)
    axes[1].set(xlabel='env ticks (M)', ylabel='ticks', title='training episode length')
    plot_evaluations(axes[2], evals, 'ticks', 1e6)
    axes[2].set(xlabel='env ticks (M)', title='evaluation, no aid, 0.5 m (train / val)',
                ylim=(0, 1.05))
    fig.tight_layout()
    path = out / 'learning_curve.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
