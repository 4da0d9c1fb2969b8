"""
Online distillation of the student from the imitator (paper, Algorithm 1), with DAgger.

``distill(config, out_dir)`` runs iterations of:

1. rollout: N humanoids along training sequences from their first frame; the student acts
   from views + headset pose + proprioception (with DAgger's mixing, the teacher's action
   is applied instead with a probability that decays to 0); the teacher labels every
   visited state from the full reference; the samples join the aggregated dataset;
2. supervised updates on minibatches of the aggregated dataset: the loss is the mean
   squared error between the student's and the teacher's PD targets (rad), with valid
   views dropped at random;
3. every ``eval_every``: the student plays every training sequence to its end; the failed
   ones are up-weighted by the hard-negative sampler (PHC / PULSE) and the validation
   sequences are scored;
4. every ``checkpoint_every``: checkpoint (atomic) + the aggregated dataset, so a resumed
   run repeats the uninterrupted one on the CPU;
5. at each evaluation whose training-split figures beat the best so far (success, then
   E_g-mpjpe): ``best.safetensors``. The policy moves between evaluations (the validation
   success of one run went 46% -> 43% -> 30% in its last 40 iterations), so the last
   iteration is not the one to ship; it is chosen on the training sequences, never on the
   validation ones that report it.

The rollouts come from a ``RolloutSource`` (``core.student.collect``): by default this
process's own simulator (``simxr train student``); the training node
(``simxr_policy.nodes.distill_trainer``) runs this same loop on the chunks that rollout
workers publish. The network's state normalizer is folded with each iteration's samples
where they join the aggregated dataset (``ingest``).

Outputs in ``out_dir``: ``last.safetensors`` (+ ``.json``, ``buffer.npz``),
``final.safetensors``, ``best.safetensors``, ``scalars.jsonl``, ``evals.jsonl``, ``config.yaml``,
``learning_curve.png``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time
from typing import Callable

import numpy as np

from simxr_eval.core.aggregate import aggregate, failed
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.config_io import to_dict
from simxr_policy.core.imitator import Imitator
from simxr_policy.core.sampler import HardNegativeSampler
from simxr_policy.core.shipped import resolve_imitator, shipped_checkpoint
from simxr_policy.core.student import pretrain as pre
from simxr_policy.core.student.buffer import AggregatedDataset
from simxr_policy.core.student.checkpoint import KIND, save_student
from simxr_policy.core.student.collect import InProcessSource, RolloutSource, Samples
from simxr_policy.core.student.config import DistillConfig
from simxr_policy.core.student.data import (dataset_rig, FrameStore, HeadsetSequence,
                                            read_dataset)
from simxr_policy.core.student.evaluate import evaluate_sequences
from simxr_policy.core.student.inputs import drop_views
from simxr_policy.core.student.networks import STATE_SIZE, StudentNet
from simxr_policy.core.student.policy import (HeadsetMount, load_student, shipped_student,
                                              SHIPPED_STUDENTS, StudentPolicy)
from simxr_policy.core.student.rollout import HeadsetEnv
from simxr_policy.core.train_log import ScalarLog
from simxr_policy.errors import PolicyConfigError
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import fingerprint
import torch
import yaml

LAST, FINAL, BUFFER = 'last.safetensors', 'final.safetensors', 'buffer.npz'
BEST = 'best.safetensors'


@dataclass
class DistillResult:
    """What a run reached."""

    iteration: int
    samples: int
    wall_s: float
    last_eval: dict | None
    checkpoint: Path
    best: dict | None = None   # the training-split figures and iteration of best.safetensors


def is_better(summary: dict, best: dict | None) -> bool:
    """Whether evaluation ``summary`` beats ``best``: more success, then lower E_g-mpjpe."""
    if best is None:
        return True
    return (summary['success_rate'], -summary['g_mpjpe_mm']) > \
        (best['success_rate'], -best['g_mpjpe_mm'])


@dataclass
class _Data:
    """The run's sequences, their frames and the rig."""

    train: list[HeadsetSequence]
    val: list[HeadsetSequence]
    train_store: FrameStore
    val_store: FrameStore | None
    mount: HeadsetMount
    rig: dict


def load_data(config: DistillConfig, progress: Callable[[str], None]) -> _Data:
    """Read the training and validation sequences of the configured datasets."""
    size = (config.network.view_height, config.network.view_width)
    train, val, rigs = [], [], []
    for folder in config.datasets:
        rigs.append(dataset_rig(Path(folder)))
        left = config.max_sequences - len(train) if config.max_sequences else 0
        if config.max_sequences and left <= 0:
            continue
        train += read_dataset(Path(folder), size, config.train_splits, limit=left)
    for folder in config.val_datasets:
        rigs.append(dataset_rig(Path(folder)))
        val += read_dataset(Path(folder), size, ('val',))
    if not train:
        raise PolicyConfigError(f'no {"/".join(config.train_splits)} sequence in '
                                f'{list(config.datasets)}; check train_splits')
    names = {r.name for r in rigs}
    if len(names) != 1:
        raise PolicyConfigError(f'the datasets were rendered with several rigs {sorted(names)}; '
                                'a student is trained for one rig')
    shared = {s.name for s in train} & {s.name for s in val}
    if shared:
        raise PolicyConfigError(f'validation and training share sequences {sorted(shared)[:3]}')
    if config.network.uses_views and len(rigs[0].cameras) != config.network.num_views:
        raise PolicyConfigError(f'network.num_views = {config.network.num_views} but rig '
                                f'{rigs[0].name} has {len(rigs[0].cameras)} cameras')
    progress(f'data: {len(train)} training sequences ({sum(s.num_frames for s in train)} '
             f'frames), {len(val)} validation sequences, rig {rigs[0].name}')
    return _Data(train, val, FrameStore(train), FrameStore(val) if val else None,
                 HeadsetMount.of(rigs[0]), rigs[0].to_dict())


def load_teacher(config: DistillConfig) -> Imitator:
    """Return the imitator that labels the student's states."""
    return Imitator.load(resolve_imitator(config.teacher))


def _labels(store: FrameStore, rows: np.ndarray, valid: np.ndarray, net: StudentNet,
            finetune: bool) -> dict:
    """Return the network's view inputs of a minibatch (views, or cached features)."""
    if not net.config.uses_views:
        return {}
    valid_t = torch.as_tensor(valid)
    if store.features is not None and not finetune:
        return {'features': torch.as_tensor(store.features[rows]), 'valid': valid_t}
    views = torch.as_tensor(store.views[rows], dtype=torch.float32) / 255.0
    return {'views': views, 'valid': valid_t}


def update(net: StudentNet, optimizer: torch.optim.Optimizer, buffer: AggregatedDataset,
           store: FrameStore, config: DistillConfig, rng: np.random.Generator) -> float:
    """``updates_per_iteration`` supervised steps; return the mean loss (rad^2)."""
    losses = []
    net.train()
    for _ in range(config.updates_per_iteration):
        idx = buffer.sample(rng, config.batch_size)
        rows = store.index(buffer.motion[idx], buffer.frame[idx])
        valid = drop_views(store.valid[rows], config.view_dropout, rng)
        pred = net(torch.as_tensor(buffer.state[idx]),
                   **_labels(store, rows, valid, net, config.finetune_encoder))
        loss = ((pred - torch.as_tensor(buffer.label[idx])) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        optimizer.step()
        losses.append(loss.item())
    net.eval()
    return float(np.mean(losses)) if losses else float('nan')


def beta(config: DistillConfig, iteration: int) -> float:
    """Return DAgger's probability that the teacher's action is applied at ``iteration``."""
    if config.beta_iterations == 0:
        return 0.0
    return max(0.0, 1.0 - iteration / config.beta_iterations)


def ingest(net: StudentNet, buffer: AggregatedDataset, samples: Samples) -> None:
    """Fold samples into the state normalizer and add them to the aggregated dataset."""
    net.state_norm.update(torch.as_tensor(samples.state))
    for at in range(0, len(samples), buffer.capacity):
        part = slice(at, at + buffer.capacity)
        buffer.add(samples.state[part], samples.motion[part], samples.frame[part],
                   samples.label[part])


@dataclass
class RunContext:
    """What a rollout source may use of a run (``distill(source=...)``)."""

    config: DistillConfig
    out: Path
    data: _Data
    teacher: Imitator
    policy: StudentPolicy
    sampler: HardNegativeSampler
    rng: np.random.Generator
    #: ``save(iteration, name, training_state)``: write a checkpoint ``out / name``; without
    #: the training state (optimizer, generators, dataset) it is a policy only.
    save: Callable[[int, str, bool], Path]


def in_process(ctx: RunContext) -> InProcessSource:
    """Return the default source: rollouts on this process's simulator."""
    config = ctx.config
    env = HeadsetEnv(ctx.data.train, ctx.teacher, config.num_envs, config.max_distance_m,
                     config.random_start, config.num_workers)
    return InProcessSource(env, ctx.policy, ctx.data.train_store, ctx.sampler,
                           config.rollout_steps, ctx.rng)


def _evaluate(policy: StudentPolicy, sequences: list[HeadsetSequence], store: FrameStore,
              teacher: Imitator, mount: HeadsetMount, num_envs: int) -> tuple[dict, tuple]:
    results, _ = evaluate_sequences(sequences, teacher, 'student', mount, policy, store,
                                    num_envs)
    return aggregate(results).summary(), failed(results)


def _warm_start(net: StudentNet, config: DistillConfig) -> None:
    """Load the weights of ``config.init_from`` into ``net``; refuse another network's."""
    path = config.init_from
    source = load_student(shipped_student(path) if path in SHIPPED_STUDENTS else path)
    if source.net.config != config.network:
        raise PolicyConfigError(f'init_from {path} is a {source.net.config.name} student of '
                                f'another network ({source.net.config}); set network to its '
                                'settings or drop init_from')
    net.load_state_dict(source.net.state_dict())


def distill(config: DistillConfig, out_dir: str | Path, resume: bool = False,
            progress: Callable[[str], None] = print, stop_at: int | None = None,
            source: Callable[[RunContext], RolloutSource] = in_process,
            stop_requested: Callable[[], bool] = lambda: False) -> DistillResult:
    """
    Run (or resume) a distillation run; see the module docstring.

    ``stop_requested``: asked after each iteration; True checkpoints it and stops.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    data = load_data(config, progress)
    teacher = load_teacher(config)
    humanoid_fp = fingerprint(teacher.env_config.humanoid)
    net = StudentNet(config.network)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.lr)
    sampler = HardNegativeSampler(tuple(s.name for s in data.train), config.sampler)
    buffer = AggregatedDataset(config.buffer_capacity, STATE_SIZE, smpl.NUM_DOF)
    start, wall_before, last_eval, best = 0, 0.0, None, None
    if resume and (out / LAST).is_file():
        state = ckpt.load(out / LAST)
        _check_resumable(state, config, humanoid_fp, out)
        net.load_state_dict(state.model_state())
        ckpt.load_optimizer_tensors(optimizer, state.tensors)
        torch.set_rng_state(state.tensors['rng/torch'])
        rng.bit_generator.state = state.meta['numpy_rng']
        sampler.load_state_dict(state.meta['sampler'])
        buffer.load(out / BUFFER)
        start, wall_before = state.meta['iteration'], state.meta['wall_s']
        last_eval = state.meta['metrics'].get('eval')
        best = state.meta['metrics'].get('best')
        progress(f'resumed {out / LAST} at iteration {start}')
    elif config.init_from:
        _warm_start(net, config)
        progress(f'warm start from {config.init_from} (no encoder pre-training)')
    elif config.network.uses_views and config.pretrain.steps:
        targets = pre.keypoint_targets(data.train)
        losses = pre.pretrain_encoder(net, data.train_store, targets, config.pretrain, rng,
                                      lambda s, e: progress(f'encoder pre-training step {s}: '
                                                            f'key points {e ** 0.5:.3f} m rms'))
        (out / 'pretrain_losses.txt').write_text(''.join(f'{x:.6f}\n' for x in losses))
    if config.cached_features:
        data.train_store.features = pre.cache_features(net, data.train_store)
        if data.val_store is not None:
            data.val_store.features = pre.cache_features(net, data.val_store)
    (out / 'config.yaml').write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
    scalars = ScalarLog(out / 'scalars.jsonl', start)
    evals = ScalarLog(out / 'evals.jsonl', start)
    policy = StudentPolicy(net, data.mount)
    t_start = time.perf_counter()

    def save(iteration: int, name: str = LAST, training_state: bool = True) -> Path:
        meta = {'config': to_dict(config), 'iteration': iteration,
                'samples': buffer.total_added,
                'wall_s': wall_before + time.perf_counter() - t_start,
                'numpy_rng': rng.bit_generator.state, 'sampler': sampler.state_dict(),
                'metrics': {'eval': last_eval, 'best': best}}
        teacher_name = str(config.teacher or shipped_checkpoint().name)
        if not training_state:
            return save_student(out / name, net, data.rig, teacher.env_config.humanoid,
                                teacher_name, meta)
        if name == LAST:
            buffer.save(out / BUFFER)
        return save_student(out / name, net, data.rig, teacher.env_config.humanoid,
                            teacher_name, meta, optimizer, torch.get_rng_state())

    rollouts = source(RunContext(config, out, data, teacher, policy, sampler, rng, save))
    iteration = start
    try:
        rollouts.start(start)
        for iteration in range(start, config.total_iterations):
            t0 = time.perf_counter()
            mix = beta(config, iteration)
            samples = rollouts.collect(iteration, mix)
            if samples is None:   # the source was stopped (the training node's shutdown)
                save(iteration)
                progress('stopped; continue with --resume')
                iteration -= 1
                break
            ingest(net, buffer, samples)
            t_roll = time.perf_counter() - t0
            loss = update(net, optimizer, buffer, data.train_store, config, rng)
            wall = wall_before + time.perf_counter() - t_start
            row = {'iteration': iteration, 'samples': buffer.total_added, 'wall_s': wall,
                   'loss/action_mse': loss, 'dagger/beta': mix,
                   'episode/falls_per_1k_ticks': 1000.0 * samples.falls / len(samples),
                   'perf/rollout_ticks_per_s': len(samples) / t_roll,
                   'perf/samples_per_s': config.updates_per_iteration * config.batch_size / max(
                       time.perf_counter() - t0 - t_roll, 1e-9)}
            if (iteration + 1) % config.eval_every == 0:
                summary, failures = _evaluate(policy, data.train, data.train_store, teacher,
                                              data.mount, config.num_envs)
                sampler.update(failures, iteration)
                last_eval = {**summary, 'iteration': iteration, 'failed': list(failures)}
                row.update({f'eval/{k}': v for k, v in summary.items()})
                if data.val:
                    val, _ = _evaluate(policy, data.val, data.val_store, teacher, data.mount,
                                       config.num_envs)
                    last_eval['val'] = val
                    row.update({f'val/{k}': v for k, v in val.items()})
                evals.write({**last_eval, 'samples': buffer.total_added, 'wall_s': wall})
                if is_better(summary, best):
                    best = {'success_rate': summary['success_rate'],
                            'g_mpjpe_mm': summary['g_mpjpe_mm'], 'iteration': iteration + 1}
                    save(iteration + 1, BEST, training_state=False)
            scalars.write(row)
            progress(_progress_line(row, last_eval))
            out_of_time = (config.max_wall_minutes is not None and
                           wall / 60.0 >= config.max_wall_minutes) or \
                iteration + 1 == stop_at or stop_requested()
            checkpointed = (iteration + 1) % config.checkpoint_every == 0 or out_of_time or \
                iteration + 1 == config.total_iterations
            if checkpointed:
                save(iteration + 1)
            rollouts.trained(iteration, checkpointed)
            if out_of_time:
                progress('stopping here; continue with --resume')
                break
        else:
            iteration = config.total_iterations - 1
    finally:
        rollouts.close()
    done_all = iteration + 1 >= config.total_iterations
    path = save(iteration + 1, FINAL) if done_all else out / LAST
    return DistillResult(iteration + 1, buffer.total_added,
                         wall_before + time.perf_counter() - t_start, last_eval, path, best)


def _check_resumable(state: ckpt.Checkpoint, config: DistillConfig, humanoid_fp: str,
                     out: Path) -> None:
    if state.meta.get('kind') != KIND:
        raise PolicyConfigError(f'{out / LAST} is not a student checkpoint')
    state.check_humanoid(humanoid_fp)
    mine = {k: v for k, v in to_dict(config).items()
            if k not in ('max_wall_minutes', 'total_iterations')}
    theirs = {k: v for k, v in state.meta['config'].items()
              if k not in ('max_wall_minutes', 'total_iterations')}
    if mine != theirs:
        raise PolicyConfigError(f'{out / LAST} was written with another config; resume with '
                                'the same config (see its .json) or use a new folder')


def _progress_line(row: dict, last_eval: dict | None) -> str:
    line = (f'it {row["iteration"]:4d} samples {row["samples"]:>9,} '
            f'loss {row["loss/action_mse"]:.4f} beta {row["dagger/beta"]:.2f} '
            f'falls/1k {row["episode/falls_per_1k_ticks"]:.1f} '
            f'{row["perf/rollout_ticks_per_s"]:.0f} ticks/s '
            f'{row["perf/samples_per_s"]:.0f} samples/s')
    if last_eval is not None:
        line += (f' | train succ {last_eval["success_rate"]:.2f} g-mpjpe '
                 f'{last_eval["g_mpjpe_mm"]:.0f}mm')
        if 'val' in last_eval:
            line += (f' | val succ {last_eval["val"]["success_rate"]:.2f} g-mpjpe '
                     f'{last_eval["val"]["g_mpjpe_mm"]:.0f}mm')
    return line
