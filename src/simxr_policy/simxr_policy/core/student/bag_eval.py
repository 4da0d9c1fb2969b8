"""
``simxr eval bags``: a policy on recorded headset bags, without ROS, scored and reported.

The bags are read (``data.py``), played to their end by ``evaluate.evaluate_sequences``
and scored by ``simxr_eval``'s one metrics module. Policies: a student (by shipped name or
checkpoint path), the imitator (the teacher, which reads the full reference: the bound a
student can reach), the PD-only baseline, or KinPoly-v (``kinpoly.py``: the imitator on the
poses a predictor estimates from the views and the headset); the same sequences and frames
for all.

The network runs one humanoid per call, with the policy node's thread count (``threads``,
default the student node's): the float32 sums are then those of the graph's nodes, and
``simxr eval bags --graph`` (the same bags through the ROS graph) gives the same figures bit
for bit (``evaluate.py``'s docstring says why a batch would not).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from simxr_eval.core.aggregate import aggregate, per_joint_table, summary_table, TABLE_LEGEND
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.shipped import resolve_imitator, shipped_checkpoint
from simxr_policy.core.student.data import (dataset_rig, FrameStore, HeadsetSequence,
                                            read_bag, read_dataset)
from simxr_policy.core.student.evaluate import evaluate_sequences
from simxr_policy.core.student.kinpoly import (KIND as KINPOLY_KIND, KinPolyActor,
                                               load_kinpoly, SHIPPED_KINPOLY, shipped_kinpoly)
from simxr_policy.core.student.node_config import StudentNodeConfig
from simxr_policy.core.student.policy import (HeadsetMount, load_student, shipped_student,
                                              SHIPPED_STUDENTS, StudentPolicy)
from simxr_policy.errors import PolicyConfigError
from simxr_sensors.core.rig import Rig
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.progress import ProgressBar
import torch

#: What each kind of policy reads (``results.json``' ``policy_inputs``).
INPUTS = {'student': ['headset_pose', 'views', 'proprioception'],
          'headset_only': ['headset_pose', 'proprioception'],
          'imitator': ['reference_motion', 'proprioception'],
          'pd_baseline': ['reference_motion'],
          'kinpoly_v': ['headset_pose', 'views', 'proprioception']}
#: View size read for policies that do not look at the views (the smallest useful).
_NO_VIEWS = (16, 16)
_VIDEO_VIEWS = (60, 80)


def resolve_policy(name: str) -> tuple[str, StudentPolicy | None, Imitator]:
    """Return (kind, student or KinPoly-v predictor or None, teacher) of a ``--policy``."""
    if name == 'pd_baseline':
        return 'pd_baseline', None, Imitator.load(shipped_checkpoint())
    if name == 'imitator':
        return 'imitator', None, Imitator.load(shipped_checkpoint())
    if name in SHIPPED_KINPOLY:
        return _kinpoly(shipped_kinpoly(name))
    path = shipped_student(name) if name in SHIPPED_STUDENTS else Path(name)
    if not path.is_file():
        names = [*SHIPPED_STUDENTS, *SHIPPED_KINPOLY, 'imitator', 'pd_baseline']
        raise PolicyConfigError(f'--policy {name!r} is neither a shipped policy ('
                                f'{", ".join(names)})'
                                ' nor a checkpoint file')
    meta_kind = ckpt.load(path).meta.get('kind')
    if meta_kind == KINPOLY_KIND:
        return _kinpoly(path)
    if meta_kind != 'simxr_student':
        return 'imitator', None, Imitator.load(path)
    student = load_student(path)
    teacher_name = student.meta.get('teacher', '')
    teacher = Imitator.load(resolve_imitator(teacher_name))
    kind = 'student' if student.config.uses_views else 'headset_only'
    return kind, student, teacher


def _kinpoly(path: Path) -> tuple[str, object, Imitator]:
    """KinPoly-v: the predictor of ``path`` and the imitator it was trained to drive."""
    predictor = load_kinpoly(path)
    name = predictor.meta.get('teacher', '')
    return 'kinpoly_v', predictor, Imitator.load(resolve_imitator(name))


def read_inputs(paths: Sequence[Path], view_size: tuple[int, int], split: str,
                rig_name: str, student: StudentPolicy | None) -> tuple[list, Rig]:
    """Read dataset folders and loose bags; return (sequences, rig)."""
    sequences: list[HeadsetSequence] = []
    rigs = []
    for path in paths:
        if (path / 'manifest.json').is_file():
            rigs.append(dataset_rig(path))
            sequences += read_dataset(path, view_size, (split,) if split else ())
        else:
            rig = find_rig(rig_name) if rig_name else (student.rig if student and student.rig
                                                       else find_rig('quest2'))
            rigs.append(rig)
            sequences.append(read_bag(path, rig, view_size))
    if not sequences:
        raise PolicyConfigError(f'no sequence in {[str(p) for p in paths]}'
                                + (f' with split {split!r}' if split else ''))
    if len({r.name for r in rigs}) != 1:
        raise PolicyConfigError('the bags come from several rigs; evaluate one rig at a time')
    return sequences, rigs[0]


#: Network threads of the policy nodes (the student node's default): the same float32 sums.
NODE_THREADS = StudentNodeConfig().threads


def evaluate_bags(paths: Sequence[Path], policy_name: str, split: str = '',
                  rig_name: str = '', video: int = 0, out: Path | None = None,
                  threads: int = NODE_THREADS) -> dict:
    """Score ``policy_name`` on the bags; return the report (see the module docstring)."""
    kind, student, teacher = resolve_policy(policy_name)
    size = student.view_size if student is not None and student.config.uses_views \
        else (_VIDEO_VIEWS if video else _NO_VIEWS)
    with ProgressBar(unit='bags', label='reading') as bar:
        sequences, rig = read_inputs(paths, size, split, rig_name, student)
        bar.update(len(sequences), len(sequences))
    if student is not None and student.rig is not None and student.config.uses_views \
            and student.rig.name != rig.name:
        raise PolicyConfigError(f'the student was trained for rig {student.rig.name}, the bags '
                                f'are {rig.name}; use the {rig.name} student')
    mount = student.mount if student is not None else HeadsetMount.of(rig)
    actor = {'student': 'student', 'headset_only': 'student', 'imitator': 'teacher',
             'pd_baseline': 'pd_baseline', 'kinpoly_v': 'kinpoly_v'}[kind]
    store = FrameStore(sequences)
    acting = student
    if kind == 'kinpoly_v':
        from simxr_policy.core.student.pretrain import cache_features
        if student.config.uses_views:
            store.features = cache_features(student.net, store)
        acting = KinPolyActor(student, teacher, mount)
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with ProgressBar(unit='sequences', label=policy_name) as bar:
            results, traj = evaluate_sequences(sequences, teacher, actor, mount, acting,
                                               store, progress=bar.update, record=video > 0,
                                               one_at_a_time=True)
    finally:
        torch.set_num_threads(previous)
    pooled = aggregate(results)
    report = {'policy': policy_name, 'policy_kind': kind, 'policy_inputs': INPUTS[kind],
              'rig': rig.name, 'bags': [str(p) for p in paths], 'split': split,
              'mode': 'offline', **pooled.as_dict(),
              'table': summary_table({policy_name: pooled.summary()}) + '\n' + TABLE_LEGEND
              + '\n\nper joint (mm):\n' + per_joint_table(pooled)}
    if video and out is not None:
        from simxr_policy.core.student.video import write_videos
        report['videos'] = [str(p) for p in write_videos(
            sequences[:video], traj, teacher.env_config.humanoid, rig, out, policy_name)]
    return report


def write_report(report: dict, out: Path) -> list[Path]:
    """Write ``results.json`` and ``per_motion.png``; return their paths (and the videos)."""
    out.mkdir(parents=True, exist_ok=True)
    data = {k: v for k, v in report.items() if k != 'table'}
    path = out / 'results.json'
    ckpt.atomic_write(path, json.dumps(data, indent=2, default=_json).encode())
    return [path, plot_per_sequence(report, out / 'per_motion.png'),
            *[Path(v) for v in report.get('videos', [])]]


def _json(value: object) -> object:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(f'{type(value).__name__} is not JSON-serializable')


def plot_per_sequence(report: dict, path: Path) -> Path:
    """Time up (fraction of the sequence) and G-MPJPE per sequence."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    motions = report['motions']
    up = [m['failure_frame'] / max(m['frames'], 1) for m in motions]
    order = np.argsort(up)
    fig, axes = plt.subplots(2, 1, figsize=(max(8, 0.12 * len(motions)), 7), sharex=True)
    x = np.arange(len(motions))
    axes[0].bar(x, [up[i] for i in order])
    axes[0].set(ylabel='fraction of the sequence up (head rule)', ylim=(0, 1.05),
                title=f'{report["policy"]} on {len(motions)} {report["rig"]} sequences')
    axes[1].bar(x, [motions[i]['g_mpjpe_mm'] for i in order], color='tab:red')
    axes[1].set(ylabel='G-MPJPE (mm)')
    if len(motions) <= 80:
        axes[1].set_xticks(x)
        axes[1].set_xticklabels([motions[i]['name'][-30:] for i in order], rotation=90,
                                fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
