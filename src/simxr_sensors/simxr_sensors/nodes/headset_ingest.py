"""
Headset ingestion node: rig camera images and the headset pose in, HeadsetObservation out.

Subscriptions (names from the rig and ``*_topic`` templates, remappable with ``--ros-args -r``):
``/headset/<camera>/image_raw`` (sensor_msgs/Image) and ``/headset/<camera>/camera_info``
(sensor_msgs/CameraInfo) per rig camera (the topics simxr_data's bags hold), ``/headset/pose``
(geometry_msgs/PoseStamped, in
the ``pose_convention`` of its source), and ``/bag_player/loop`` (std_msgs/Header: a replay
time jump; everything is reset).

Publications: ``headset_observation`` (simxr_msgs/HeadsetObservation) once per synchronized
camera frame set, ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, every
``diagnostics_period_s``): counts of inputs, observations, rejections by stream and reason,
drops by reason, missing views per camera, and per-stage latency (p50/p99, ms).

Services: ``~/calibrate`` (simxr_msgs/srv/Calibrate; waits for the wearer to stand still,
then applies and saves the calibration), ``~/clear_calibration`` and ``~/reset``
(std_srvs/Trigger). With ``calibrate_on_start`` the node calibrates once at start.

Pipeline per image: its bytes read (core.image_cdr; images and camera infos are taken raw)
-> stamp order -> encoding/size -> preprocess (core.preprocess) -> the synchronizer
(core.sync). Per pose: NaN/Inf, quaternion norm, stamp order, jumps
(core.validate) -> REP-103 (core.frames) -> calibration detector and the synchronizer. An
observation's pose has the calibration's floor offset added to z. The twist, the latency
statistics and the calibration runs are core modules (``core.twist``, ``core.latency``,
``core.calibration_session``); this node wires them to topics and services.
"""

from __future__ import annotations

from concurrent.futures import Future
import time
from typing import Any, Optional

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from simxr_msgs.msg import HeadsetObservation
from simxr_ros import diagnostics
from simxr_ros.core.guard import CallbackGuard
from simxr_ros.params import declare_config
from simxr_ros.qos import observation_qos, sensor_qos
from simxr_ros.runtime import spin_node
from simxr_ros.stamps import NANO, stamp_msg, stamp_ns
from simxr_sensors.core.calibration import CalibrationResult, load_calibration
from simxr_sensors.core.calibration_session import CalibrationOutcome, CalibrationSession
from simxr_sensors.core.frames import get_convention
from simxr_sensors.core.image_cdr import decode_camera_info_size, decode_image, ImageWire
from simxr_sensors.core.ingest import (IngestConfig, IngestStats, problem_message,
                                       ProblemTracker, STAGES)
from simxr_sensors.core.latency import LatencyStats
from simxr_sensors.core.preprocess import rig_preprocessors
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.core.sync import Dropped, Observation, Synchronizer
from simxr_sensors.core.twist import TwistEstimator
from simxr_sensors.core.validate import check_size, image_to_mono, PoseValidator, StampOrder
from simxr_sensors.errors import CalibrationError, Rejected, SensorsError, TimeJump
from simxr_sensors.nodes import convert
from simxr_sensors.nodes.calibrate_service import CalibrateService
from std_msgs.msg import Header
from std_srvs.srv import Trigger


class HeadsetIngestNode(Node):
    """Synchronizes, validates and preprocesses a headset's streams (module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, load the rig, create subscriptions, publishers, services."""
        super().__init__(kwargs.pop('node_name', 'headset_ingest'), **kwargs)
        self.config: IngestConfig = declare_config(self, IngestConfig)
        cfg = self.config
        self.rig = find_rig(cfg.rig)
        self.convention = get_convention(cfg.pose_convention)
        self.preprocessors = rig_preprocessors(self.rig, cfg.preprocess)
        self.names = list(self.rig.camera_names)
        self.sync = Synchronizer(self.names, cfg.sync)
        self.pose_check = PoseValidator(cfg.validate, 'headset pose')
        self.orders = [StampOrder(f'camera {n}', cfg.validate.time_jump_s) for n in self.names]
        self.stats = IngestStats()
        self.latency = LatencyStats(STAGES, cfg.latency_window)
        self.twist = TwistEstimator()
        self.calibration_session = CalibrationSession(cfg.calibration, self.rig)
        self.calibration: Optional[CalibrationResult] = None
        self.floor_offset = 0.0
        self.height_scale = cfg.calibration.height_scale
        self._calib_future: Optional[Future] = None
        self._sequence = 0
        self._last_jump: Optional[tuple[int, float]] = None
        self._problems = ProblemTracker(time.monotonic())
        # Every callback takes the guard's lock and has a mutually exclusive group of its
        # own: a multi-threaded executor then dispatches every ready topic each cycle (fair,
        # each topic in order) instead of skipping those whose shared group is busy, which
        # starves the topics created last. A stream of bad messages logs once a second.
        self.guard = CallbackGuard(self.get_logger(), throttle_s=1.0)

        def group() -> MutuallyExclusiveCallbackGroup:
            return MutuallyExclusiveCallbackGroup()
        self._zero_views = [convert.mono_image_msg(np.zeros(p.size[::-1], np.uint8),
                                                   p.output_model.frame_id, 0)
                            for p in self.preprocessors]
        qos = sensor_qos(cfg.queue_depth, cfg.reliable)
        # The pose first: executors serve ready entities in creation order, and a set cannot
        # leave before its pose (a starved pose subscription turns good frames stale).
        self.create_subscription(PoseStamped, cfg.pose_topic, self.guard(self.on_pose), qos,
                                 callback_group=group())
        self.image_topics, self.info_topics = [], []
        for i, name in enumerate(self.names):
            image_topic = cfg.image_topic.format(rig=self.rig.name, camera=name)
            info_topic = cfg.camera_info_topic.format(rig=self.rig.name, camera=name)
            self.image_topics.append(image_topic)
            self.info_topics.append(info_topic)
            # Taken raw and read by core.image_cdr: the pixels stay in the message bytes.
            self.create_subscription(Image, image_topic, self.guard(
                lambda data, i=i: self.on_image_bytes(i, data)), qos, callback_group=group(),
                raw=True)
            self.create_subscription(CameraInfo, info_topic, self.guard(
                lambda data, i=i: self.on_camera_info_bytes(i, data)), qos,
                callback_group=group(), raw=True)
        if cfg.reset_topic:
            self.create_subscription(Header, cfg.reset_topic, self.guard(self.on_time_jump), 10,
                                     callback_group=group())
        self.pub = self.create_publisher(HeadsetObservation, cfg.output_topic,
                                         observation_qos(replay=cfg.reliable))
        self.diagnostics_pub = diagnostics.DiagnosticsPublisher(self)
        # Each executor wake-up costs ~1.4-1.9 ms of CPU here (rclpy rebuilds its wait set of
        # every entity): a 100 Hz poll while no set is open cost 14-19% of a core. So the poll
        # timer runs only while a set is open (``poll_only_open``).
        self._poll_timer = self.create_timer(cfg.poll_period_s, self.guard(self._poll),
                                             callback_group=group())
        self._polling = True
        self.create_timer(cfg.diagnostics_period_s, self.guard(self.publish_diagnostics),
                          callback_group=group())
        self._calibrate_service = CalibrateService(self)
        self.create_service(Trigger, '~/clear_calibration', self.guard.locked(
            self.handle_clear_calibration), callback_group=group())
        self.create_service(Trigger, '~/reset', self.guard.locked(self.handle_reset),
                            callback_group=group())
        if cfg.calibration.load_on_start and cfg.calibration.directory:
            try:
                self.apply_calibration(load_calibration(cfg.calibration.directory,
                                                        cfg.calibration.user))
            except CalibrationError as exc:
                self.get_logger().warning(f'no saved calibration applied: {exc}')
        if cfg.calibrate_on_start:
            self.start_calibration(cfg.calibration.timeout_s)
        self._update_poll()
        self.get_logger().info(
            f'rig {self.rig.name}: {len(self.names)} cameras on {", ".join(self.image_topics)}; '
            f'pose {cfg.pose_topic} ({self.convention.name}); views '
            f'{self.preprocessors[0].size[0]}x{self.preprocessors[0].size[1]}')

    # ---- helpers -----------------------------------------------------------------------
    def _reject(self, stream: str, exc: Rejected) -> None:
        self.stats.rejected[(stream, exc.reason)] += 1
        self.get_logger().warning(f'rejected {stream}: {exc}', throttle_duration_sec=1.0)

    # ---- inputs ------------------------------------------------------------------------
    def on_image_bytes(self, index: int, data: bytes) -> None:
        """Read one camera frame's CDR bytes and hand it on (a malformed one is rejected)."""
        try:
            image = decode_image(data)
        except Rejected as exc:
            self.stats.images[self.names[index]] += 1
            self._reject(self.names[index], exc)
            return
        self.on_image(index, image)

    def on_image(self, index: int, msg: ImageWire) -> None:
        """Validate, preprocess and synchronize one camera frame."""
        t0 = time.monotonic()
        name = self.names[index]
        self.stats.images[name] += 1
        stamp = msg.stamp_ns
        try:
            self.orders[index].check(stamp)
        except TimeJump as exc:
            self.time_jump(str(exc), stamp)
            self.orders[index].check(stamp)
        except Rejected as exc:
            self._reject(name, exc)
            return
        pre = self.preprocessors[index]
        try:
            if self.config.validate.require_native_size:
                check_size(msg.width, msg.height, pre.raw_size, name)
            mono = image_to_mono(msg.encoding, msg.width, msg.height, msg.step, msg.data,
                                 bool(msg.is_bigendian))
        except Rejected as exc:
            self._reject(name, exc)
            self._emit(self.sync.add_frame(index, stamp, None, time.monotonic()))
            return
        t1 = time.monotonic()
        view = self.preprocessors[index].for_raw_size(mono.shape[1], mono.shape[0])(mono)
        t2 = time.monotonic()
        self.latency.add('decode_validate', t1 - t0)
        self.latency.add('preprocess', t2 - t1)
        self._emit(self.sync.add_frame(index, stamp, view, t0))

    def on_camera_info_bytes(self, index: int, data: bytes) -> None:
        """Check a camera's info against the rig (its size, where native size is required)."""
        name = self.names[index]
        self.stats.camera_infos[name] += 1
        if not self.config.validate.require_native_size:
            return   # images of another size are resized, their info with them
        try:
            info = decode_camera_info_size(data)
            check_size(info.width, info.height, self.preprocessors[index].raw_size,
                       f'{name} camera_info')
        except Rejected as exc:
            self._reject(f'{name} camera_info', exc)

    def on_pose(self, msg: PoseStamped) -> None:
        """Validate a headset pose, convert it to REP-103 and hand it on."""
        now = time.monotonic()
        self.stats.poses += 1
        stamp, position, quat = convert.pose_stamped_arrays(msg)
        try:
            try:
                position, quat = self.pose_check.check(stamp, position, quat)
            except TimeJump as exc:
                self.time_jump(str(exc), stamp)
                position, quat = self.pose_check.check(stamp, position, quat)
        except Rejected as exc:
            self._reject('pose', exc)
            return
        if self.pose_check.jumped:
            self.twist.reset()
            self.get_logger().warning('headset pose moved for good (recentred?): accepted')
        position, quat = self.convention.pose(position, quat)
        outcome = self.calibration_session.add_pose(stamp, position, quat)
        if outcome is not None:
            self._end_calibration(outcome)
        self._emit(self.sync.add_pose(stamp, position, quat, now))

    def on_time_jump(self, msg: Header) -> None:
        """Reset on a replay time jump, unless the streams already did for this jump."""
        target = stamp_ns(msg.stamp)
        if self._last_jump is not None:
            jump_stamp, at = self._last_jump
            if 0 <= jump_stamp - target <= NANO and time.monotonic() - at < 1.0:
                self._last_jump = None
                return
        self.reset(f'time jump ({msg.frame_id or "jump"}) to {target / 1e9:.3f} s')

    def time_jump(self, why: str, stamp: int) -> None:
        """Reset because a stream's stamps went back (remember it for ~/loop)."""
        self.reset(why)
        self._last_jump = (stamp, time.monotonic())

    def reset(self, why: str) -> None:
        """Forget every open set, pose and stamp; restart the sequence."""
        self.sync.reset()
        self.pose_check.reset()
        for order in self.orders:
            order.reset()
        self.calibration_session.reset()
        self.twist.reset()
        self._sequence = 0
        self._last_jump = None
        self.stats.resets += 1
        self.get_logger().info(f'reset: {why}')

    def _poll(self) -> None:
        self._emit(self.sync.poll(time.monotonic()))
        outcome = self.calibration_session.poll(time.monotonic())
        if outcome is not None:
            self._end_calibration(outcome)

    # ---- outputs -----------------------------------------------------------------------
    def _update_poll(self) -> None:
        """Run the poll timer while a set is open or a calibration waits (its timeout)."""
        polling = bool(self.sync.open_sets) or self.calibration_session.active or \
            not self.config.poll_only_open
        if polling != self._polling:
            self._polling = polling
            if polling:
                self._poll_timer.reset()
            else:
                self._poll_timer.cancel()

    def _emit(self, outputs: list) -> None:
        self._update_poll()
        for out in outputs:
            if isinstance(out, Dropped):
                if out.reason == 'stale_pose':
                    self.stats.stale += 1
                self.get_logger().warning(out.message, throttle_duration_sec=1.0)
            elif isinstance(out, Observation):
                self._publish(out)

    def _publish(self, obs: Observation) -> None:
        t0 = time.monotonic()
        position = np.array(obs.position, dtype=np.float64)
        position[2] += self.floor_offset
        quat = obs.quat_wxyz
        msg = HeadsetObservation(rig=self.rig.name, camera_names=list(self.names),
                                 sequence=self._sequence)
        msg.header.stamp = stamp_msg(obs.stamp_ns)
        msg.header.frame_id = self.config.world_frame_id
        msg.headset_pose = convert.pose_msg(position, quat)
        msg.headset_twist = convert.twist_msg(*self.twist.update(obs.stamp_ns, position, quat))
        msg.views, msg.view_valid = convert.view_msgs(
            [None if f is None else f.payload for f in obs.frames],
            [None if f is None else f.stamp_ns for f in obs.frames], self._zero_views,
            obs.stamp_ns)
        self.pub.publish(msg)
        self._sequence += 1
        self.stats.published += 1
        t1 = time.monotonic()
        self.latency.add('sync_wait', max(0.0, t0 - obs.opened))
        self.latency.add('assemble_publish', t1 - t0)
        self.latency.add('end_to_end', t1 - obs.last_input)

    def latency_summary(self) -> dict[str, tuple[float, float, int]]:
        """Return per stage (p50 ms, p99 ms, samples)."""
        return self.latency.summary()

    def diagnostics(self) -> Any:
        """Return the node's diagnostic status (see the module docstring)."""
        sync = self.sync.stats
        rate, new_problems = self._problems.update(time.monotonic(), self.stats.published,
                                                   self.stats.rejected, sync.drops)
        values: dict[str, Any] = {
            'rig': self.rig.name, 'pose_convention': self.convention.name,
            'observations': self.stats.published, 'observation_rate_hz': f'{rate:.2f}',
            'sequence': self._sequence, 'complete_sets': sync.complete,
            'overdue_sets': sync.overdue, 'open_sets': self.sync.open_sets,
            'poses_received': self.stats.poses, 'resets': self.stats.resets,
            'callback_errors': self.guard.errors, 'floor_offset_m': f'{self.floor_offset:.4f}',
            'height_scale': f'{self.height_scale:.4f}',
            'calibrating': self.calibration_session.active,
        }
        for name in self.names:
            values[f'{name}.images'] = self.stats.images[name]
            values[f'{name}.camera_infos'] = self.stats.camera_infos[name]
            values[f'{name}.missing_views'] = sync.missing_views[name]
            values[f'{name}.late_frames'] = sync.late_frames[name]
        for (stream, reason), n in sorted(self.stats.rejected.items()):
            values[f'rejected.{stream}.{reason}'] = n
        for reason, n in sorted(sync.drops.items()):
            values[f'dropped.{reason}'] = n
        for stage, (p50, p99, n) in self.latency_summary().items():
            values[f'latency_ms.{stage}.p50'] = f'{p50:.3f}'
            values[f'latency_ms.{stage}.p99'] = f'{p99:.3f}'
        ok, message = problem_message(new_problems)
        return diagnostics.status(f'{self.get_name()}: headset ingestion', self.rig.name,
                                  diagnostics.OK if ok else diagnostics.WARN, message, values)

    def publish_diagnostics(self) -> None:
        """Publish the status on /diagnostics."""
        self.diagnostics_pub.publish(self.diagnostics())

    # ---- calibration -------------------------------------------------------------------
    def start_calibration(self, timeout_s: float, user: str = '', session: str = '',
                          save: bool = True, future: Optional[Future] = None) -> None:
        """Start waiting for a still period (the outcome completes ``future``)."""
        self.calibration_session.start(time.monotonic(), timeout_s, user, session, save)
        self._calib_future = future
        self._update_poll()
        self.get_logger().info('calibrating: stand still and look straight ahead')

    def _end_calibration(self, outcome: CalibrationOutcome) -> None:
        if outcome.result is not None:
            self.apply_calibration(outcome.result)
        if outcome.ok:
            self.get_logger().info(outcome.message)
        else:
            self.get_logger().warning(outcome.message)
        future, self._calib_future = self._calib_future, None
        if future is not None and not future.done():
            future.set_result(outcome)

    def apply_calibration(self, result: CalibrationResult) -> None:
        """Use ``result`` from now on (floor offset on the output z, height scale)."""
        self.calibration = result
        self.floor_offset = result.floor_offset_m
        self.height_scale = result.height_scale
        self.twist.reset()

    def destroy_node(self) -> None:
        """Stop the calibrate service's thread, then destroy the node."""
        self._calibrate_service.close()
        super().destroy_node()

    def handle_clear_calibration(self, request: Any, response: Any) -> Any:
        """Drop the calibration (offset 0, the configured height scale)."""
        self.calibration = None
        self.floor_offset = 0.0
        self.height_scale = self.config.calibration.height_scale
        response.success, response.message = True, 'calibration cleared'
        return response

    def handle_reset(self, request: Any, response: Any) -> Any:
        """Reset the synchronizer, the checks and the sequence."""
        self.reset('~/reset called')
        response.success, response.message = True, 'reset'
        return response


def main(args: Optional[list[str]] = None) -> None:
    """Console entry point: ``headset_ingest --ros-args --params-file headset_ingest.yaml``."""
    spin_node(HeadsetIngestNode, 'headset_ingest', args, startup_errors=(SensorsError,))


if __name__ == '__main__':
    main()
