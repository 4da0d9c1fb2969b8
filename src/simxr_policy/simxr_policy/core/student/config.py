"""The settings of a student distillation run (``simxr train student --config F``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from simxr_eval.core.criteria import SUCCESS_DISTANCE_M
from simxr_policy.core.sampler import SamplerConfig
from simxr_policy.core.student.networks import StudentNetConfig
from simxr_policy.core.student.pretrain import PretrainConfig
from simxr_policy.errors import PolicyConfigError


@dataclass(frozen=True)
class DistillConfig:
    """
    Online distillation of the student from the imitator (paper, Algorithm 1).

    Fields:
        seed: seeds numpy (episode starts, minibatches, view drops) and torch.
        datasets: dataset folders (``simxr dataset generate``) to train on.
        train_splits: the manifest splits of those folders used for training.
        val_datasets: dataset folders whose ``val`` split is evaluated (never trained on).
        max_sequences: read at most this many training sequences (0: all).
        teacher: the imitator checkpoint ('' : the shipped one).
        init_from: warm start: the network weights of this student checkpoint (a path or a
            shipped student's name), instead of pre-training the encoder; its network must
            equal ``network``. '': none (a resumed run ignores it).
        network: the student network.
        pretrain: encoder pre-training on key points; with ``steps`` > 0 and
            ``finetune_encoder`` false, distillation trains on cached encoder features.
        finetune_encoder: back-propagate into the encoder during distillation (end to end).
        num_envs: humanoids rolled out in batch.
        num_workers: physics worker processes (0: one per CPU core).
        rollout_steps: ticks per environment per iteration.
        updates_per_iteration: gradient steps per iteration.
        batch_size: samples per gradient step.
        lr: Adam learning rate (the paper's 5e-4).
        buffer_capacity: samples DAgger's aggregated dataset keeps (the oldest go first).
        beta_iterations: DAgger's mixing: the teacher's action is applied with probability
            1 - iteration / beta_iterations (then never); 0: the student always acts.
        view_dropout: probability of dropping each valid view of a training sample.
        max_distance_m: a rollout episode fails when any body strays this far (m).
        random_start: start rollout episodes at a random frame (else frame 0, the paper's).
        total_iterations: iterations of the run.
        max_wall_minutes: stop (with a checkpoint) after this wall time; None: no limit.
        checkpoint_every: iterations between checkpoints.
        eval_every: iterations between evaluations (training sequences, hard-negative
            mining; and the validation sequences).
        torch_threads: torch CPU threads.
        sampler: hard-negative mining of failed sequences.

    """

    seed: int = 0
    datasets: tuple[str, ...] = ()
    train_splits: tuple[str, ...] = ('train',)
    val_datasets: tuple[str, ...] = ()
    max_sequences: int = 0
    teacher: str = ''
    init_from: str = ''
    network: StudentNetConfig = field(default_factory=StudentNetConfig)
    pretrain: PretrainConfig = field(default_factory=PretrainConfig)
    finetune_encoder: bool = False
    num_envs: int = 32
    num_workers: int = 0
    rollout_steps: int = 32
    updates_per_iteration: int = 8
    batch_size: int = 256
    lr: float = 5e-4
    buffer_capacity: int = 200_000
    beta_iterations: int = 20
    view_dropout: float = 0.1
    max_distance_m: float = SUCCESS_DISTANCE_M
    random_start: bool = False
    total_iterations: int = 200
    max_wall_minutes: float | None = None
    checkpoint_every: int = 10
    eval_every: int = 20
    torch_threads: int = 2
    sampler: SamplerConfig = field(default_factory=SamplerConfig)

    def __post_init__(self) -> None:
        """Check counts and that there is data."""
        if not self.datasets:
            raise PolicyConfigError('DistillConfig.datasets is empty: give the dataset folders '
                                    'to train on (simxr dataset generate writes them)')
        counts = (self.num_envs, self.rollout_steps, self.batch_size, self.buffer_capacity,
                  self.total_iterations, self.checkpoint_every, self.eval_every,
                  self.torch_threads)
        if min(counts) < 1 or self.updates_per_iteration < 0 or self.beta_iterations < 0:
            raise PolicyConfigError('DistillConfig: counts must be >= 1 (updates_per_iteration '
                                    'and beta_iterations >= 0)')
        if not (0.0 <= self.view_dropout < 1.0) or not self.max_distance_m > 0 \
                or not self.lr > 0:
            raise PolicyConfigError('DistillConfig: view_dropout in [0, 1), max_distance_m and '
                                    'lr > 0')

    @property
    def cached_features(self) -> bool:
        """Whether distillation trains on cached encoder features."""
        return (self.network.uses_views and self.pretrain.steps > 0
                and not self.finetune_encoder)
