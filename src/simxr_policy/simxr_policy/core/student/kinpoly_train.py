"""
Training KinPoly-v's kinematic predictor (``simxr train kinpoly --config F``).

Supervised, on the headset bags of ``simxr dataset generate``: for every frame the input is
the views and the observed headset pose, the label the pose of the source motion at that
frame (the manifest names the motion; ``build_library`` gives its root, root rotation and
hinges at the control rate, as the imitator's reference has them).

1. the view encoder is pre-trained on the body's key points in the headset frame and its
   per-view features cached (``pretrain.py``, the student's), so
2. the pose MLP trains cheaply on cached features: the loss is the mean squared error of
   the normalized 78-vector (root position, root 6-D, hinges) plus ``fk_weight`` times the
   squared error of the 24 body positions after forward kinematics, in units of 10 cm.

Every ``eval_every`` steps the validation frames are scored (body, root and hinge errors);
``last.safetensors`` is written atomically every ``checkpoint_every`` steps and
``final.safetensors`` at the end, with ``scalars.jsonl``, ``config.yaml`` and
``learning_curve.png`` in the run folder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import time
from typing import Callable

import numpy as np

from simxr_policy.core.config_io import to_dict
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.shipped import resolve_imitator, shipped_checkpoint
from simxr_policy.core.student import kinpoly_pose as kp, pretrain as pre
from simxr_policy.core.student.data import (dataset_rig, FrameStore, HeadsetSequence,
                                            read_dataset)
from simxr_policy.core.student.inputs import drop_views
from simxr_policy.core.student.kinpoly import (KinematicNet, KinPolyNetConfig,
                                               save_kinpoly, track_features)
from simxr_policy.core.student.policy import HeadsetMount
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.motion.rotations import quat_to_mat
from simxr_sim.core.reference import build_library
import torch
import yaml

LAST, FINAL = 'last.safetensors', 'final.safetensors'
#: Body-position errors of the FK loss are measured in this unit (m).
FK_UNIT_M = 0.1
#: Smallest standard deviation a pose dimension is normalized by (m or rad).
MIN_STD = 0.02


@dataclass(frozen=True)
class KinPolyTrainConfig:
    """
    A KinPoly-v predictor training run.

    Fields:
        seed: seeds numpy (minibatches, view drops) and torch.
        datasets: dataset folders to train on.
        train_splits: the manifest splits of those folders used for training.
        val_datasets: dataset folders whose ``val`` split is scored (never trained on).
        max_sequences: read at most this many training sequences (0: all).
        teacher: the imitator the predictor will drive ('' : the shipped one); its humanoid
            (bone lengths, control rate) defines the poses.
        network: the predictor.
        pretrain: the encoder's key-point pre-training (its features are then cached).
        steps: gradient steps of the pose MLP.
        batch_size: frames per step.
        lr: Adam learning rate.
        view_dropout: probability of dropping each valid view of a training frame.
        fk_weight: weight of the body-position loss (errors in units of 10 cm).
        eval_every: steps between validation scores.
        checkpoint_every: steps between checkpoints.
        max_wall_minutes: stop (with a checkpoint) after this wall time; None: no limit.
        torch_threads: torch CPU threads.

    """

    seed: int = 0
    datasets: tuple[str, ...] = ()
    train_splits: tuple[str, ...] = ('train',)
    val_datasets: tuple[str, ...] = ()
    max_sequences: int = 0
    teacher: str = ''
    network: KinPolyNetConfig = field(default_factory=KinPolyNetConfig)
    pretrain: pre.PretrainConfig = field(default_factory=lambda: pre.PretrainConfig(steps=1500))
    steps: int = 3000
    batch_size: int = 256
    lr: float = 1e-3
    view_dropout: float = 0.1
    fk_weight: float = 1.0
    eval_every: int = 250
    checkpoint_every: int = 500
    max_wall_minutes: float | None = None
    torch_threads: int = 2

    def __post_init__(self) -> None:
        """Check the counts and that there is data."""
        if not self.datasets:
            raise PolicyConfigError('KinPolyTrainConfig.datasets is empty: give the dataset '
                                    'folders to train on (simxr dataset generate writes them)')
        if min(self.steps, self.batch_size, self.eval_every, self.checkpoint_every,
               self.torch_threads) < 1 or self.max_sequences < 0:
            raise PolicyConfigError('KinPolyTrainConfig: steps, batch_size, eval_every, '
                                    'checkpoint_every and torch_threads must be >= 1')
        if not (0.0 <= self.view_dropout < 1.0) or not self.lr > 0 or self.fk_weight < 0:
            raise PolicyConfigError('KinPolyTrainConfig: view_dropout in [0, 1), lr > 0 and '
                                    'fk_weight >= 0')


@dataclass
class PoseData:
    """Frames with their inputs and labels (row i of each array: frame ``rows[i]``)."""

    store: FrameStore
    rows: np.ndarray          # (F,) rows of ``store``
    headset: np.ndarray       # (F, D) float32 headset pose features
    pose: np.ndarray          # (F, 78) float64 labels (kinpoly_pose layout)
    bodies: np.ndarray        # (F, 24, 3) float32 body positions in the label's frame


def pose_data(sequences: list[HeadsetSequence], teacher: Imitator, mount: HeadsetMount,
              config: KinPolyNetConfig) -> PoseData:
    """Return the inputs and labels of every frame of ``sequences`` its source motion has."""
    missing = [s.name for s in sequences if not s.motion]
    if missing:
        raise PolicyConfigError(f'sequences {missing[:3]} name no source motion: the labels '
                                'are its poses (dataset manifests record it)')
    hum = teacher.env_config.humanoid
    library = build_library([s.motion for s in sequences], hum.control_rate_hz,
                            hum.height_scale)
    store = FrameStore(sequences)
    rows, headset, pose, bodies = [], [], [], []
    for i, (s, name) in enumerate(zip(sequences, library.names)):
        t = library[name]
        f = np.arange(min(s.num_frames, t.num_frames))
        hs_pos, hs_rot = s.headset.pos[f], s.headset.rot[f]
        rows.append(store.offsets[i] + f)
        headset.append(track_features(s.headset, f, mount.rot, config.history))
        pose.append(kp.encode_pose(t.motion.root_trans[f], quat_to_mat(
            t.motion.local_quats[f, 0]), t.hinge_pos[f], hs_pos, hs_rot, mount.rot))
        h = kp.heading_of_headset(hs_rot, mount.rot)
        bodies.append(np.einsum('nij,nbj->nbi', h, t.body_pos[f] - hs_pos[:, None]))
    return PoseData(store, np.concatenate(rows), np.concatenate(headset).astype(np.float32),
                    np.concatenate(pose), np.concatenate(bodies).astype(np.float32))


def fit_statistics(net: KinematicNet, data: PoseData) -> None:
    """Set the headset normalizer and the pose statistics from the training frames."""
    net.headset_norm.update(torch.as_tensor(data.headset))
    net.pose_mean.copy_(torch.as_tensor(data.pose.mean(0)))
    net.pose_std.copy_(torch.as_tensor(np.maximum(data.pose.std(0), MIN_STD)))


def _batch(net: KinematicNet, data: PoseData, idx: np.ndarray, valid: np.ndarray
           ) -> torch.Tensor:
    """Return normalized predictions of frames ``idx`` of ``data`` (cached view features)."""
    kwargs = {}
    if net.config.uses_views:
        rows = data.rows[idx]
        kwargs = {'valid': torch.as_tensor(valid),
                  'features': torch.as_tensor(data.store.features[rows])}
    return net(torch.as_tensor(data.headset[idx]), **kwargs)


def losses(net: KinematicNet, data: PoseData, idx: np.ndarray, valid: np.ndarray,
           fk_weight: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Return (total, pose MSE, FK MSE in 10-cm units) of frames ``idx``."""
    out = _batch(net, data, idx, valid)
    target = (torch.as_tensor(data.pose[idx]) - net.pose_mean) / net.pose_std
    pose_loss = ((out - target.float()) ** 2).mean()
    bodies = kp.fk_torch(net.pose(out), net.offsets)
    fk_loss = (((bodies - torch.as_tensor(data.bodies[idx])) / FK_UNIT_M) ** 2).sum(-1).mean()
    return pose_loss + fk_weight * fk_loss, pose_loss, fk_loss


@torch.no_grad()
def score(net: KinematicNet, data: PoseData, limit: int = 0, batch: int = 1024) -> dict:
    """Errors on (the first ``limit`` of) the frames: body and root mm, hinges deg, loss."""
    net.eval()
    n = len(data.rows) if not limit else min(limit, len(data.rows))
    body, root, hinge, loss = [], [], [], []
    for at in range(0, n, batch):
        idx = np.arange(at, min(at + batch, n))
        valid = data.store.valid[data.rows[idx]]
        out = _batch(net, data, idx, valid)
        pred = net.pose(out)
        target = torch.as_tensor(data.pose[idx]).float()
        bodies = kp.fk_torch(pred, net.offsets)
        body.append((bodies - torch.as_tensor(data.bodies[idx])).norm(dim=-1).mean(-1))
        root.append((pred[:, kp.ROOT_POS] - target[:, kp.ROOT_POS]).norm(dim=-1))
        hinge.append(((pred[:, kp.HINGES] - target[:, kp.HINGES]) ** 2).mean(-1))
        norm_t = (target - net.pose_mean.float()) / net.pose_std.float()
        loss.append(((out - norm_t) ** 2).mean(-1))
    body, root, hinge, loss = (torch.cat(x) for x in (body, root, hinge, loss))
    return {'body_mm': 1e3 * float(body.mean()), 'root_mm': 1e3 * float(root.mean()),
            'hinge_deg': math.degrees(float(hinge.mean().sqrt())), 'pose_mse': float(loss.mean())}


def _read(folders: tuple[str, ...], splits: tuple[str, ...], size: tuple[int, int],
          limit: int) -> tuple[list[HeadsetSequence], list]:
    seqs, rigs = [], []
    for folder in folders:
        rigs.append(dataset_rig(Path(folder)))
        left = limit - len(seqs) if limit else 0
        if limit and left <= 0:
            continue
        seqs += read_dataset(Path(folder), size, splits, limit=left)
    return seqs, rigs


def load_data(config: KinPolyTrainConfig, progress: Callable[[str], None]
              ) -> tuple[list[HeadsetSequence], list[HeadsetSequence], dict]:
    """Read the training and validation sequences; return them and the rig (as a dict)."""
    net = config.network
    size = (net.view_height, net.view_width)
    train, rigs = _read(config.datasets, config.train_splits, size, config.max_sequences)
    val, val_rigs = _read(config.val_datasets, ('val',), size, 0)
    if not train:
        raise PolicyConfigError(f'no {"/".join(config.train_splits)} sequence in '
                                f'{list(config.datasets)}; check train_splits')
    names = {r.name for r in rigs + val_rigs}
    if len(names) != 1:
        raise PolicyConfigError(f'the datasets were rendered with several rigs {sorted(names)};'
                                ' a predictor is trained for one rig')
    if net.uses_views and len(rigs[0].cameras) != net.num_views:
        raise PolicyConfigError(f'network.num_views = {net.num_views} but rig {rigs[0].name} '
                                f'has {len(rigs[0].cameras)} cameras')
    shared = {s.name for s in train} & {s.name for s in val}
    if shared:
        raise PolicyConfigError(f'validation and training share sequences {sorted(shared)[:3]}')
    progress(f'data: {len(train)} training sequences ({sum(s.num_frames for s in train)} '
             f'frames), {len(val)} validation sequences, rig {rigs[0].name}')
    return train, val, rigs[0].to_dict()


@dataclass
class KinPolyResult:
    """What a run reached."""

    steps: int
    wall_s: float
    last_eval: dict | None
    checkpoint: Path


def train_kinpoly(config: KinPolyTrainConfig, out_dir: str | Path,
                  progress: Callable[[str], None] = print) -> KinPolyResult:
    """Run a training (see the module docstring); return where it ended."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    t_start, cpu_start = time.perf_counter(), time.process_time()
    train, val, rig = load_data(config, progress)
    teacher = Imitator.load(resolve_imitator(config.teacher))
    hum = teacher.env_config.humanoid
    mount = HeadsetMount.of(dataset_rig(Path(config.datasets[0])))
    tr = pose_data(train, teacher, mount, config.network)
    va = pose_data(val, teacher, mount, config.network) if val else None
    net = KinematicNet(config.network, hum.height_scale)
    fit_statistics(net, tr)
    (out / 'config.yaml').write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
    if config.network.uses_views:
        if config.pretrain.steps:
            pre_losses = pre.pretrain_encoder(
                net, tr.store, pre.keypoint_targets(train), config.pretrain, rng,
                lambda s, e: progress(f'encoder pre-training step {s}: key points '
                                      f'{e ** 0.5:.3f} m rms'))
            (out / 'pretrain_losses.txt').write_text(''.join(f'{x:.6f}\n' for x in pre_losses))
        tr.store.features = pre.cache_features(net, tr.store)
        if va is not None:
            va.store.features = pre.cache_features(net, va.store)
    # The encoder is frozen from here: only the headset normalizer's statistics and the
    # pose MLP are trained, on the cached features.
    optimizer = torch.optim.Adam(net.head.parameters(), lr=config.lr)
    teacher_name = str(config.teacher or shipped_checkpoint().name)
    last_eval: dict | None = None
    log = out / 'scalars.jsonl'
    log.write_text('')

    def save(step: int, name: str, training_state: bool) -> Path:
        meta = {'config': to_dict(config), 'step': step,
                'wall_s': time.perf_counter() - t_start,
                'cpu_s': time.process_time() - cpu_start, 'metrics': {'eval': last_eval}}
        return save_kinpoly(out / name, net, rig, hum, teacher_name, meta,
                            optimizer if training_state else None,
                            torch.get_rng_state() if training_state else None)

    step, recent = 0, []
    for step in range(1, config.steps + 1):
        net.train()
        idx = rng.integers(0, len(tr.rows), config.batch_size)
        valid = drop_views(tr.store.valid[tr.rows[idx]], config.view_dropout, rng)
        loss, pose_loss, fk_loss = losses(net, tr, idx, valid, config.fk_weight)
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.head.parameters(), 1.0)
        optimizer.step()
        recent.append((loss.item(), pose_loss.item(), fk_loss.item()))
        wall = time.perf_counter() - t_start
        out_of_time = config.max_wall_minutes is not None and wall / 60 >= config.max_wall_minutes
        if step % config.eval_every == 0 or step == config.steps or out_of_time:
            row = {'step': step, 'wall_s': wall, 'cpu_s': time.process_time() - cpu_start,
                   **dict(zip(('loss/total', 'loss/pose_mse', 'loss/fk'),
                              np.mean(recent, axis=0).tolist())),
                   **{f'train/{k}': v for k, v in score(net, tr, limit=2048).items()}}
            recent = []
            if va is not None:
                last_eval = score(net, va)
                row.update({f'val/{k}': v for k, v in last_eval.items()})
            else:
                last_eval = {k[len('train/'):]: v for k, v in row.items()
                             if k.startswith('train/')}
            with log.open('a') as f:
                f.write(json.dumps(row) + '\n')
            progress(_progress_line(row, config.steps))
        if step % config.checkpoint_every == 0 or out_of_time:
            save(step, LAST, True)
        if out_of_time:
            progress(f'stopping at step {step}: max_wall_minutes reached')
            break
    path = save(step, FINAL, False)
    plot_kinpoly_curve(out)
    return KinPolyResult(step, time.perf_counter() - t_start, last_eval, path)


def _progress_line(row: dict, steps: int) -> str:
    line = (f'step {row["step"]:5d}/{steps} loss {row["loss/total"]:.4f} (pose '
            f'{row["loss/pose_mse"]:.4f}, fk {row["loss/fk"]:.4f}) | train bodies '
            f'{row["train/body_mm"]:.0f}mm')
    if 'val/body_mm' in row:
        line += (f' | val bodies {row["val/body_mm"]:.0f}mm root {row["val/root_mm"]:.0f}mm '
                 f'hinges {row["val/hinge_deg"]:.1f}deg')
    return line + f' | {row["wall_s"] / 60:.1f} min ({row["cpu_s"] / 60:.1f} CPU)'


def plot_kinpoly_curve(out_dir: str | Path) -> Path:
    """Losses and the train / val pose errors against steps (``learning_curve.png``)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out = Path(out_dir)
    rows = [json.loads(x) for x in (out / 'scalars.jsonl').read_text().splitlines() if x]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    s = [r['step'] for r in rows]
    for key, label in (('loss/total', 'total'), ('loss/pose_mse', 'pose (normalized)'),
                       ('loss/fk', 'bodies (10 cm units)')):
        axes[0].semilogy(s, [r[key] for r in rows], lw=1, label=label)
    for split in ('train', 'val'):
        if rows and f'{split}/body_mm' in rows[0]:
            axes[1].plot(s, [r[f'{split}/body_mm'] for r in rows], 'o-', label=f'bodies, {split}')
            axes[1].plot(s, [r[f'{split}/root_mm'] for r in rows], 's--', label=f'root, {split}')
            axes[2].plot(s, [r[f'{split}/hinge_deg'] for r in rows], 'o-', label=split)
    axes[0].set(xlabel='step', title='training loss')
    axes[1].set(xlabel='step', ylabel='mm', title='mean position error, headset-relative')
    axes[2].set(xlabel='step', ylabel='deg', title='hinge angle error (rms)')
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / 'learning_curve.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
