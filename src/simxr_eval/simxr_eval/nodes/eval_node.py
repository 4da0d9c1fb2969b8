"""
Evaluation node: the avatar scored live with the paper's metrics.

Subscriptions: ``humanoid_state`` (the sim node), ``/reference_pose`` (ground truth, from a
bag when it has one) and ``/headset/pose`` (geometry_msgs/PoseStamped). They are aligned by
motion frame and stamp in ``core.recorder``; every finished episode is published as
``simxr_msgs/EpisodeResult`` on ``episode_result`` and the running figures go to
/diagnostics. When the node stops (SIGINT/SIGTERM, the graph ends) the running episode is
scored and ``report_dir/results.json`` is written atomically, in the format of
``simxr eval bags``, with ``episodes.npz`` (``core.episode_io``: the episodes losslessly,
for pooling several graphs' runs) and ``trajectories.npz``. A bag without ground truth is
scored with what it allows: the head rule against the headset and the plausibility figures.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import tempfile
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.node import Node
from simxr_eval.core.aggregate import aggregate
from simxr_eval.core.criteria import headset_on_head
from simxr_eval.core.episode import EpisodeResult, MetricsConfig
from simxr_eval.core.episode_io import episodes_bytes
from simxr_eval.core.node_config import EvalNodeConfig
from simxr_eval.core.recorder import EpisodeRecorder
from simxr_eval.errors import EvalError
from simxr_msgs.msg import EpisodeResult as EpisodeResultMsg, HumanoidState, ReferencePose
from simxr_ros import diagnostics
from simxr_ros.core.guard import CallbackGuard
from simxr_ros.params import declare_config
from simxr_ros.qos import sensor_qos, STATE_HISTORY_QOS
from simxr_ros.runtime import exit_process, run_node
from simxr_ros.stamps import stamp_ns
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.state_cdr import decode_reference, decode_state
from simxr_sim.nodes.convert import wire_body_arrays


class EvalNode(Node):
    """Score episodes as they run (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('eval', **kwargs)
        self.config = declare_config(self, EvalNodeConfig)
        self.mount = None
        if self.config.rig:
            self.mount = np.asarray(find_rig(self.config.rig).head_offset.translation)
        self.recorder = EpisodeRecorder(MetricsConfig(rate_hz=self.config.rate_hz))
        self.guard = CallbackGuard(self.get_logger(), throttle_s=1.0)
        self.pub = self.create_publisher(EpisodeResultMsg, 'episode_result', 10)
        self.diagnostics = diagnostics.DiagnosticsPublisher(self)
        # States and references taken as bytes and read as arrays (simxr_sim.core.state_cdr).
        self.create_subscription(HumanoidState, 'humanoid_state',
                                 self.guard(self._on_state), STATE_HISTORY_QOS, raw=True)
        self.create_subscription(ReferencePose, '/reference_pose', self.guard(self._on_ref), 100,
                                 raw=True)
        self.create_subscription(PoseStamped, '/headset/pose', self.guard(self._on_pose),
                                 sensor_qos(100, reliable=self.config.reliable_pose))
        self.create_timer(self.config.diagnostics_period_s, self.guard(self._diagnostics))
        self.last_tick = -1
        self.complete = False
        self.last_state_s = None
        self.reported_unscored = 0

    def _on_state(self, data: bytes) -> None:
        msg = decode_state(data)
        if msg.tick == self.last_tick:
            return   # a lockstep sim re-sent the tick
        self.last_tick = msg.tick
        self.last_state_s = time.monotonic()
        pos, quat = wire_body_arrays(msg)
        head = None if self.mount is None else headset_on_head(pos, quat, self.mount)
        done = self.recorder.add_state(msg.motion_name, int(msg.motion_frame), pos, quat,
                                       head, bool(msg.diverged),
                                       np.asarray(msg.joint_positions, dtype=np.float64))
        if done is not None:
            self._publish(done)
        self._report_unscored()
        if self.config.expected_frames and \
                self.recorder.frames_recorded >= self.config.expected_frames:
            self.complete = True   # the run loop ends; finish() scores and reports

    def _on_ref(self, data: bytes) -> None:
        ref = decode_reference(data)
        self.recorder.add_reference(int(ref.frame), ref.stamp_ns, ref.body_pose[:, :3].copy())

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.recorder.add_headset(stamp_ns(msg.header.stamp), np.array([p.x, p.y, p.z]))

    def _publish(self, result: EpisodeResult) -> None:
        msg = EpisodeResultMsg(motion_name=result.name, policy=self.config.policy,
                               frames=result.frames, success=bool(result.success),
                               failure_frame=int(result.failure_frame))
        f = result.figures
        msg.g_mpjpe_mm, msg.mpjpe_mm, msg.pa_mpjpe_mm = (_num(f.g_mpjpe_mm), _num(f.mpjpe_mm),
                                                         _num(f.pa_mpjpe_mm))
        msg.vel_error_mm, msg.accel_error_mm = _num(f.vel_mm), _num(f.acc_mm)
        msg.joint_names = list(result.joints)
        msg.per_joint_error_mm = [_num(j.g_mpjpe_mm) for j in result.per_joint]
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub.publish(msg)
        self.get_logger().info(f'episode {result.name}: success {result.success}, '
                               f'{result.frames} frames, G-MPJPE {f.g_mpjpe_mm:.1f} mm')

    def _report_unscored(self) -> None:
        while len(self.recorder.unscored) > self.reported_unscored:
            self.get_logger().warning(self.recorder.unscored[self.reported_unscored])
            self.reported_unscored += 1

    def _diagnostics(self) -> None:
        idle = self.config.idle_stop_s
        if idle > 0 and self.last_state_s is not None and \
                time.monotonic() - self.last_state_s > idle:
            self.get_logger().warning(f'no humanoid state for {idle:g} s: ending with '
                                      f'{self.recorder.frames_recorded} frames scored')
            self.complete = True
        values = {'episodes': len(self.recorder.results),
                  'frames_running': self.recorder.frames_recorded,
                  'episodes_unscored': len(self.recorder.unscored),
                  'callback_errors': self.guard.errors}
        if self.recorder.results:
            values.update({k: round(float(v), 4) for k, v in
                           aggregate(self.recorder.results).summary().items()})
        self.diagnostics.publish(diagnostics.status(
            f'{self.get_name()}: evaluation', self.config.policy or 'policy',
            diagnostics.WARN if self.guard.errors else diagnostics.OK,
            f'{len(self.recorder.results)} episodes scored', values))

    def finish(self) -> int:
        """Score the running episode and write the report; return the exit status."""
        result = self.recorder.finish()
        if result is not None:
            self._publish(result)
        self._report_unscored()
        if self.config.report_dir and self.recorder.results:
            folder = Path(self.config.report_dir)
            write_results(self.recorder.results, folder,
                          {'policy': self.config.policy, 'rig': self.config.rig})
            write_trajectories(self.recorder.trajectories, folder)
            _write_atomic(folder / 'episodes.npz', episodes_bytes(self.recorder.results))
            self.get_logger().info(f'wrote {folder}/results.json, episodes.npz and '
                                   'trajectories.npz')
        return 0


def _num(x: float) -> float:
    return float(x) if x is not None and np.isfinite(x) else float('nan')


def write_results(results: list[EpisodeResult], folder: Path, extra: dict) -> Path:
    """Write ``results.json`` (``simxr eval bags``' format) atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    data = {**extra, **aggregate(results).as_dict()}
    text = json.dumps(data, indent=2, default=lambda v: v.item() if hasattr(v, 'item')
                      else bool(v))
    fd, tmp = tempfile.mkstemp(dir=folder, suffix='.tmp')
    with os.fdopen(fd, 'w') as f:
        f.write(text)
    os.replace(tmp, folder / 'results.json')
    return folder / 'results.json'


def write_trajectories(trajectories: list[dict], folder: Path) -> Path:
    """Write the scored episodes' simulated poses to ``trajectories.npz`` atomically."""
    import io
    arrays = {f'{k}_{i}': v for i, t in enumerate(trajectories) for k, v in t.items()}
    bio = io.BytesIO()
    np.savez(bio, **arrays)
    return _write_atomic(folder / 'trajectories.npz', bio.getvalue())


def _write_atomic(path: Path, data: bytes) -> Path:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix='.tmp')
    with os.fdopen(fd, 'wb') as f:
        f.write(data)
    os.replace(tmp, path)
    return path


def main(args=None) -> None:
    """Run the evaluation node until SIGINT/SIGTERM (or its episode is complete)."""
    exit_process(run_node(EvalNode, 'eval_node', args, startup_errors=(EvalError,),
                          until=lambda node: node.complete,
                          finish=lambda node: node.finish()))


if __name__ == '__main__':
    main()
