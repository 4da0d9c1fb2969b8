"""
What a demo or evaluation run keeps of each tick, and the plots made from it.

Arrays only (no ROS): the nodes fill an ``EpisodeLog`` from HumanoidState and ReferencePose
messages; ``summary`` and ``plot`` turn it into numbers and a figure a person can read.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from simxr_eval.core.metrics import evaluate_episode
from simxr_sim.core.humanoid import smpl


@dataclass
class EpisodeLog:
    """Per-tick arrays of a run: sim and reference body positions (m), flags."""

    control_rate_hz: float
    sim_pos: list[np.ndarray] = field(default_factory=list)      # (24, 3) per tick
    ref_pos: list[np.ndarray] = field(default_factory=list)      # (24, 3) per tick
    root_quat: list[np.ndarray] = field(default_factory=list)    # (4,) wxyz per tick
    ref_root_quat: list[np.ndarray] = field(default_factory=list)
    hinges: list[np.ndarray] = field(default_factory=list)       # (69,) rad per tick
    fallen: list[bool] = field(default_factory=list)
    ticks: list[int] = field(default_factory=list)

    def add(self, tick: int, sim_pos: np.ndarray, ref_pos: np.ndarray, root_quat: np.ndarray,
            ref_root_quat: np.ndarray, hinges: np.ndarray, fallen: bool) -> None:
        """Append one tick."""
        self.ticks.append(tick)
        self.sim_pos.append(sim_pos)
        self.ref_pos.append(ref_pos)
        self.root_quat.append(root_quat)
        self.ref_root_quat.append(ref_root_quat)
        self.hinges.append(hinges)
        self.fallen.append(fallen)

    def __len__(self) -> int:
        """Return the number of ticks logged."""
        return len(self.ticks)

    def errors_mm(self) -> np.ndarray:
        """Global position error of every body at every tick (T, 24), mm."""
        return 1000.0 * np.linalg.norm(np.array(self.sim_pos) - np.array(self.ref_pos), axis=-1)


def fall_starts(fallen: list[bool]) -> list[int]:
    """Return the indices where the fallen flag rises (a new fall)."""
    flags = np.asarray(fallen, dtype=bool)
    return [int(i) for i in np.flatnonzero(flags & ~np.concatenate([[False], flags[:-1]]))]


def summary(log: EpisodeLog) -> dict[str, float]:
    """Return headline numbers: duration, falls, time up, the paper's metrics (mm)."""
    if len(log) < 3:
        return {'ticks': len(log)}
    metric = [smpl.body_index(n) for n in smpl.METRIC_BODIES]
    falls = fall_starts(log.fallen)
    bounds = [0, *falls, len(log)]
    up = [b - a for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    scores = evaluate_episode(np.array(log.sim_pos)[:, metric], np.array(log.ref_pos)[:, metric],
                              head=smpl.METRIC_BODIES.index(smpl.HEAD_BODY))
    return {
        'ticks': len(log),
        'seconds': len(log) / log.control_rate_hz,
        'falls': len(falls),
        'mean_seconds_up': float(np.mean(up)) / log.control_rate_hz,
        'head_within_0.5m': scores.success,
        'g_mpjpe_mm': scores.g_mpjpe_mm,
        'mpjpe_mm': scores.mpjpe_mm,
        'pa_mpjpe_mm': scores.pa_mpjpe_mm,
        'vel_error_mm': scores.vel_error_mm,
        'accel_error_mm': scores.accel_error_mm,
    }


def plot(log: EpisodeLog, path: Path, title: str) -> Path:
    """Write a two-panel PNG: head height over time, and error per body."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = np.arange(len(log)) / log.control_rate_hz
    head = smpl.body_index(smpl.HEAD_BODY)
    sim, ref = np.array(log.sim_pos), np.array(log.ref_pos)
    err = log.errors_mm()
    fig, (ax_head, ax_err) = plt.subplots(1, 2, figsize=(13, 4.5))
    ax_head.plot(t, ref[:, head, 2], label='reference', color='0.4')
    ax_head.plot(t, sim[:, head, 2], label='simulated', color='tab:blue')
    for i in fall_starts(log.fallen):
        ax_head.axvline(t[i], color='tab:red', lw=0.8, ls='--')
    ax_head.set(xlabel='time (s)', ylabel='head height (m)',
                title='head height (red: fall detected, episode reset)')
    ax_head.legend(loc='lower left')
    order = np.arange(smpl.NUM_BODIES)
    ax_err.bar(order, err.mean(axis=0), color='tab:blue')
    ax_err.set_xticks(order, smpl.BODY_NAMES, rotation=75, fontsize=8)
    ax_err.set(ylabel='mean global position error (mm)', title='error per body')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
