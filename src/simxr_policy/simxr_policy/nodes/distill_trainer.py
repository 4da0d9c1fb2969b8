"""
Training node of distillation over ROS: ``simxr train student``'s loop on workers' chunks.

Subscription: ``rollout_chunks`` (simxr_msgs/RolloutChunk, ``ROLLOUT_QOS``) from any number
of rollout workers. Publication: ``policy_checkpoint`` (simxr_msgs/PolicyCheckpoint,
``CHECKPOINT_QOS``: latched) and /diagnostics.

The training loop is ``distill.distill`` itself, in a thread of its own, with a
``RosChunkSource``: an iteration takes the same number of samples as the single-process
command (``rollout_steps x num_envs``) from whichever workers sent them, then runs the same
updates, evaluations and checkpoints (``last.safetensors`` with the aggregated dataset,
resumable with ``resume:=true``). The first policy and then one every ``announce_every``
iterations is written atomically to ``<out>/policies/`` and announced (path, version,
sha256, bytes). Meanwhile the executor thread takes every chunk as it comes, checks it
(``core.student.chunks``: unknown version, foreign data set, wrong sizes, NaN: rejected and
counted, never trained on) and queues it, bounded (a slow trainer drops the oldest chunks,
counted); an iteration takes the newest chunks first, so the policy that acted lags the
trained one as little as the workers allow (``policy_lag`` on /diagnostics, in versions).
Workers are tracked by name: a worker silent for ``worker_timeout_s`` is reported lost (and
DDS liveliness, 2 s lease, counts the live publishers); training goes on with the others,
and a worker that starts mid-run gets the latched checkpoint and joins.
SIGINT/SIGTERM stop the loop at its next iteration with a checkpoint.
"""

from __future__ import annotations

import os
from pathlib import Path
import threading
import time
from typing import Optional

from rclpy.event_handler import QoSLivelinessChangedInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from simxr_msgs.msg import PolicyCheckpoint, RolloutChunk
from simxr_policy.core.config_io import apply_overrides, from_dict, load_yaml
from simxr_policy.core.student.announce import announce_file, policy_name, prune
from simxr_policy.core.student.chunks import (check_chunk, ChunkQueue, ChunkRejected,
                                              ChunkSpec, data_fingerprint, REJECT_REASONS,
                                              WorkerTable)
from simxr_policy.core.student.collect import Samples
from simxr_policy.core.student.config import DistillConfig
from simxr_policy.core.student.distill import distill, RunContext
from simxr_policy.core.student.distributed_config import TrainerNodeConfig
from simxr_policy.errors import PolicyError
from simxr_policy.nodes.rollout_convert import announcement_msg, raw_chunk
from simxr_ros import diagnostics
from simxr_ros.params import declare_config
from simxr_ros.qos import CHECKPOINT_QOS, ROLLOUT_QOS
from simxr_ros.runtime import exit_process, run_node
from simxr_sensors.errors import SensorsError
from simxr_sim.errors import SimError

USER_ERRORS = (PolicyError, SimError, SensorsError, OSError)


class RosChunkSource:
    """The training loop's source at the node: accepted chunks, announced policies."""

    def __init__(self, node: 'DistillTrainerNode', ctx: RunContext) -> None:
        """Accept chunks of the run's data set from now on."""
        self.node, self.ctx = node, ctx
        self.per_iteration = ctx.config.rollout_steps * ctx.config.num_envs
        node.set_spec(ChunkSpec(data_fingerprint(ctx.data.train),
                                tuple(int(s.num_frames) for s in ctx.data.train)))

    def start(self, iteration: int) -> None:
        """Announce the first policy."""
        self.node.announce(self.ctx, iteration)

    def collect(self, iteration: int, mix: float) -> Optional[Samples]:
        """Wait for an iteration's worth of accepted samples (None once stopping)."""
        samples = self.node.queue.take(self.per_iteration,
                                       lambda: not self.node.stopping.is_set())
        if samples is not None:
            self.node.workers.trained(samples.sources or {})
            self.node.samples_trained += len(samples)
            self.node.policy_lag = self.node.version - samples.policy_version
        return samples

    def trained(self, iteration: int, checkpointed: bool) -> None:
        """Count the iteration; announce every ``announce_every``."""
        self.node.iterations = iteration + 1
        if (iteration + 1) % self.node.config.announce_every == 0:
            self.node.announce(self.ctx, iteration + 1)

    def close(self) -> None:
        """Nothing to release (the node owns its subscription)."""


class DistillTrainerNode(Node):
    """Train the student on rollout chunks (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('distill_trainer', **kwargs)
        self.config = declare_config(self, TrainerNodeConfig)
        self.run_config: DistillConfig = from_dict(DistillConfig, apply_overrides(
            load_yaml(self.config.config), self.config.overrides))
        per_iteration = self.run_config.rollout_steps * self.run_config.num_envs
        self.queue = ChunkQueue(int(self.config.queue_iterations * per_iteration))
        self.workers = WorkerTable(self.config.worker_timeout_s)
        self.run_id = f'{Path(self.config.out).name}-{os.getpid()}-{int(time.time())}'
        self._lock = threading.Lock()
        self._spec: Optional[ChunkSpec] = None
        self._announced: dict[int, str] = {}
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)
        self.last_rejection = ''
        self.version = -1
        self.iterations = self.samples_trained = self.bytes = self.received = 0
        self.alive_publishers = 0
        self.policy_lag = float('nan')
        self.callback_s = 0.0
        self.first_chunk: Optional[float] = None
        self.status: Optional[int] = None
        self.stopping = threading.Event()
        self.announcer = self.create_publisher(PolicyCheckpoint, 'policy_checkpoint',
                                               CHECKPOINT_QOS)
        self.create_subscription(
            RolloutChunk, 'rollout_chunks', self._on_chunk, ROLLOUT_QOS,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_liveliness))
        self.diagnostics = diagnostics.DiagnosticsPublisher(self)
        self.create_timer(1.0, self._publish_diagnostics)
        self._thread = threading.Thread(target=self._train, daemon=True)
        self._thread.start()

    # -- the training thread -------------------------------------------------------------
    def _train(self) -> None:
        try:
            distill(self.run_config, self.config.out, resume=self.config.resume,
                    progress=self.get_logger().info,
                    source=lambda ctx: RosChunkSource(self, ctx))
            self.status = 0
        except USER_ERRORS as exc:
            self.get_logger().error(f'training stopped: {exc}')
            self.status = 2

    def set_spec(self, spec: ChunkSpec) -> None:
        """Accept chunks of this data set (the run's data is loaded)."""
        with self._lock:
            self._spec = spec

    def announce(self, ctx: RunContext, iteration: int) -> None:
        """Write the current policy as the next version and announce it (latched)."""
        version = self.version + 1
        path = ctx.save(iteration, policy_name(version), False)
        ann = announce_file(path, self.run_id, self.get_fully_qualified_name(), version,
                            iteration, self.samples_trained, self.config.embed_checkpoint)
        with self._lock:
            self._announced[version] = ann.sha256
        self.announcer.publish(announcement_msg(ann, self.get_clock().now().to_msg()))
        self.version = version
        prune(Path(self.config.out), version, self.config.keep_policies)
        self.get_logger().info(f'announced policy v{version} (iteration {iteration}; the last '
                               f'samples came from a policy {self.policy_lag:.1f} versions old)')

    def finish(self) -> int:
        """Stop the loop (it checkpoints), wait for it; return the exit status."""
        self.stopping.set()
        self.queue.stop()
        self._thread.join()
        return 2 if self.status is None else self.status

    @property
    def finished(self) -> bool:
        """Whether the training thread has ended."""
        return not self._thread.is_alive()

    # -- the executor thread -------------------------------------------------------------
    def _on_chunk(self, msg: RolloutChunk) -> None:
        t0 = time.perf_counter()
        raw = raw_chunk(msg)
        now = time.monotonic()
        self.first_chunk = self.first_chunk or now
        self.received += 1
        self.bytes += raw.nbytes
        with self._lock:
            spec, announced = self._spec, dict(self._announced)
        try:
            if spec is None:
                raise ChunkRejected('version', 'nothing announced yet')
            samples = check_chunk(raw, spec, announced)
        except ChunkRejected as exc:
            self.rejected[exc.reason] += 1
            self.last_rejection = f'{raw.worker or "?"} chunk {raw.chunk}: {exc}'
            self.get_logger().warning(f'rejected {self.last_rejection}',
                                      throttle_duration_sec=1.0)
            event = self.workers.heard(raw, now, accepted=False)
        else:  # heard first: the training thread may take the chunk as soon as it is put
            event = self.workers.heard(raw, now, accepted=True)
            self.queue.put(samples)
        if event is not None:
            self.get_logger().info(f'worker {raw.worker} {event}')
        self.callback_s += time.perf_counter() - t0

    def _on_liveliness(self, info: QoSLivelinessChangedInfo) -> None:
        self.alive_publishers = info.alive_count
        if info.alive_count_change < 0:
            self.get_logger().warning(f'a chunk publisher lost its liveliness; '
                                      f'{info.alive_count} alive')

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        for name in self.workers.check(now):
            self.get_logger().warning(f'worker {name} lost: no chunk for '
                                      f'{self.config.worker_timeout_s:.0f} s; training goes on '
                                      f'with {len(self.workers.active())} worker(s)')
        q = self.queue.counts
        busy = now - self.first_chunk if self.first_chunk else 0.0
        values = {'iterations': self.iterations, 'samples_trained': self.samples_trained,
                  'policy_version': self.version, 'policy_lag': round(self.policy_lag, 2),
                  'queued_samples': self.queue.queued,
                  'chunks_received': self.received, 'chunks_accepted': q.accepted_chunks,
                  'dropped_chunks': q.dropped_chunks, 'dropped_samples': q.dropped_samples,
                  **{f'rejected_{r}': n for r, n in self.rejected.items()},
                  'last_rejection': self.last_rejection,
                  'megabytes_received': round(self.bytes / 1e6, 3),
                  'chunks_per_s': round(self.received / busy, 2) if busy else 0.0,
                  'megabytes_per_s': round(self.bytes / 1e6 / busy, 4) if busy else 0.0,
                  'chunk_callback_share': round(self.callback_s / busy, 4) if busy else 0.0,
                  'workers_active': ','.join(self.workers.active()),
                  'workers_lost': ','.join(self.workers.lost()),
                  'workers_lost_events': self.workers.lost_events,
                  'publishers_alive': self.alive_publishers}
        for name, w in self.workers.workers.items():
            values.update({f'{name} chunks': w.chunks, f'{name} trained_samples':
                           w.trained_samples, f'{name} lost_in_transport': w.lost_in_transport,
                           f'{name} rejected': w.rejected})
        bad = self.workers.lost() or sum(self.rejected.values()) or q.dropped_chunks
        self.diagnostics.publish(diagnostics.status(
            f'{self.get_name()}: distillation trainer', self.run_id,
            diagnostics.WARN if bad else diagnostics.OK,
            f'iteration {self.iterations}, policy v{self.version}, '
            f'{len(self.workers.active())} worker(s) active, {len(self.workers.lost())} lost, '
            f'{sum(self.rejected.values())} chunks rejected, {q.dropped_chunks} dropped',
            values))


def main(args=None) -> None:
    """Train until the run's last iteration or SIGINT/SIGTERM (then checkpoint)."""
    exit_process(run_node(DistillTrainerNode, 'distill_trainer', args,
                          startup_errors=USER_ERRORS, until=lambda node: node.finished,
                          finish=lambda node: node.finish()))


if __name__ == '__main__':
    main()
