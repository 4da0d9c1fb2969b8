"""
Demonstrations of the sampling-based tracker: files, and the set a training run learns from.

``simxr train track`` (:func:`track_motions`) writes one ``<motion>.npz`` per motion
(atomically: a killed run leaves whole files only, and a second run skips the motions
already there) with the committed path of ``core.sampling_tracker.track``: observations,
actions, body distances, and what made them.

A training run (``TrainConfig.demos``) reads every file of the listed folders and keeps each
path up to its first tick ``fail_distance_m`` away from the reference: what came after a
failure is no demonstration. PPO then adds a behaviour-cloning term on these pairs to its
loss (``PPOConfig.bc_coef``; DAPG, Rajeswaran et al., RSS 2018).
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Callable

import numpy as np
from simxr_policy.core.env import ImitationEnv
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.sampling_tracker import (track, TrackedMotion, tracker_env_config,
                                                TrackerConfig)
from simxr_policy.core.termination import EVAL_DISTANCE
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.reference import build_library
import torch

FORMAT = 'simxr_tracker_demo'


@dataclass(frozen=True)
class Demos:
    """
    Demonstration pairs of several motions, back to back.

    Fields:
        observations: (M, D) float32 raw observations (the policy normalizes them).
        actions: (M, 69) float32 actions.
        motions: names of the motions with at least one kept pair.
        lengths: the number of kept pairs of each of them, in order.
        kept_fraction: kept pairs over all pairs read (the rest came after a failure).

    """

    observations: np.ndarray
    actions: np.ndarray
    motions: tuple[str, ...]
    lengths: tuple[int, ...]
    kept_fraction: float

    def __len__(self) -> int:
        """Return the number of pairs."""
        return len(self.actions)

    def split(self, held_out_fraction: float) -> tuple[slice, slice]:
        """
        Return the rows (kept, held out) with the last motions held out.

        ``held_out_fraction`` of the motions (at least one) are held out; with fewer than
        two motions nothing is (the second slice is empty).
        """
        count = len(self.lengths)
        held = 0 if count < 2 else min(count - 1, max(1, round(held_out_fraction * count)))
        cut = int(sum(self.lengths[:count - held]))
        return slice(0, cut), slice(cut, len(self))


def demo_path(folder: str | Path, motion: str) -> Path:
    """Where the demonstration of ``motion`` lives in ``folder``."""
    return Path(folder) / f'{motion}.npz'


def write_demo(folder: str | Path, tracked: TrackedMotion, checkpoint: str) -> Path:
    """Write ``tracked`` into ``folder`` atomically; return the file."""
    path = demo_path(folder, tracked.name)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f'.{path.name}.partial')
    with open(partial, 'wb') as f:
        np.savez(f, format=np.array(FORMAT), name=np.array(tracked.name),
                 observations=tracked.observations, actions=tracked.actions,
                 distances=tracked.distances, sim_ticks=np.array(tracked.sim_ticks),
                 retries=np.array(tracked.retries), checkpoint=np.array(checkpoint))
    os.replace(partial, path)
    return path


def read_demo(path: str | Path) -> TrackedMotion:
    """Read one demonstration file; a damaged or foreign one raises PolicyConfigError."""
    try:
        with np.load(path) as data:
            if str(data['format']) != FORMAT:
                raise ValueError(f'format {data["format"]!s}, not {FORMAT}')
            return TrackedMotion(str(data['name']), data['observations'].astype(np.float32),
                                 data['actions'].astype(np.float32),
                                 data['distances'].astype(np.float64),
                                 int(data['sim_ticks']), int(data['retries']))
    except (OSError, ValueError, KeyError, EOFError) as exc:
        raise PolicyConfigError(f'demonstration {path} cannot be read ({exc}); delete it and '
                                'run simxr train track again') from None


def read_demos(folders: tuple[str, ...], obs_size: int,
               fail_distance_m: float = EVAL_DISTANCE) -> Demos:
    """Read every demonstration in ``folders``, each cut at its first failure."""
    observations, actions, names, total = [], [], [], 0
    for folder in folders:
        files = sorted(Path(folder).glob('*.npz'))
        if not files:
            raise PolicyConfigError(f'demos folder {folder} has no .npz files; write them with '
                                    'simxr train track --out FOLDER')
        for path in files:
            demo = read_demo(path)
            if demo.observations.shape[1:] != (obs_size,):
                raise PolicyConfigError(f'demonstration {path} has observations of size '
                                        f'{demo.observations.shape[1:]}, this run {obs_size}: '
                                        'track again with a checkpoint of this humanoid')
            keep = demo.first_failure(fail_distance_m)
            total += len(demo.actions)
            if keep:
                observations.append(demo.observations[:keep])
                actions.append(demo.actions[:keep])
                names.append(demo.name)
    if not observations:
        raise PolicyConfigError(f'no demonstration in {", ".join(folders)} stays within '
                                f'{fail_distance_m} m of its reference for a single tick')
    kept = np.concatenate(actions)
    return Demos(np.concatenate(observations), kept, tuple(names),
                 tuple(len(a) for a in actions), len(kept) / max(total, 1))


@dataclass(frozen=True)
class TrackReport:
    """What :func:`track_motions` did: per motion, whether it was tracked now or found."""

    tracked: tuple[TrackedMotion, ...]
    found: tuple[str, ...]


def track_motions(checkpoint: str | Path, specs: tuple[str, ...], out: str | Path,
                  config: TrackerConfig = TrackerConfig(), shard: tuple[int, int] = (0, 1),
                  progress: Callable[[int, int, TrackedMotion | None, str], None] | None = None
                  ) -> TrackReport:
    """
    Track every ``shard[1]``-th motion of ``specs`` from the ``shard[0]``-th into ``out``.

    The imitator of ``checkpoint`` is the proposal (its deterministic actions). Motions
    whose file is in ``out`` already are skipped (a killed run resumes where it stopped).
    ``progress(i, n, tracked_or_None, name)`` follows each motion.
    """
    from simxr_policy.core.train_run import deterministic_policy  # it imports this module

    index, count = shard
    if not 0 <= index < count:
        raise PolicyConfigError(f'shard {index}/{count}: use K/N with 0 <= K < N')
    imitator = Imitator.load(checkpoint)
    library = build_library(list(specs), imitator.env_config.humanoid.control_rate_hz)
    mine = list(range(len(library.names)))[index::count]
    torch.set_num_threads(1)
    policy = deterministic_policy(imitator.model)
    tracked, found = [], []
    env_config = tracker_env_config(imitator.env_config, config)
    with ImitationEnv(env_config, library, auto_reset=False) as env:
        for i, motion in enumerate(mine):
            name = library.names[motion]
            if demo_path(out, name).is_file():
                found.append(name)
                if progress is not None:
                    progress(i + 1, len(mine), None, name)
                continue
            result = track(env, policy, motion, config)
            write_demo(out, result, str(checkpoint))
            tracked.append(result)
            if progress is not None:
                progress(i + 1, len(mine), result, name)
    return TrackReport(tuple(tracked), tuple(found))
