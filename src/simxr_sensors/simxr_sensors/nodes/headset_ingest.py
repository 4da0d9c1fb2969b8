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

Pipeline per image: stamp order -> encoding/size -> preprocess (core.preprocess) -> the
synchronizer (core.sync). Per pose: NaN/Inf, quaternion norm, stamp order, jumps
(core.validate) -> REP-103 (core.frames) -> calibration detector and the synchronizer. An
observation's pose has the calibration's floor offset added to z.
"""

from __future__ import annotations

import array
from collections import Counter, deque
from dataclasses import dataclass, field
import math
import threading
import time
from typing import Any, Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Twist, Vector3
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image
from simxr_msgs.msg import HeadsetObservation
from simxr_msgs.srv import Calibrate
from simxr_sensors.core.calibration import (CalibrationConfig, CalibrationError,
                                            CalibrationResult, estimate, load_calibration,
                                            save_calibration, StillDetector)
from simxr_sensors.core.frames import get_convention, quat_to_matrix
from simxr_sensors.core.preprocess import PreprocessConfig, rig_preprocessors
from simxr_sensors.core.rig import find_rig
from simxr_sensors.core.sync import Dropped, Observation, SyncConfig, Synchronizer
from simxr_sensors.core.validate import (check_size, image_to_mono, PoseValidator, Rejected,
                                         StampOrder, TimeJump, ValidationConfig)
from simxr_sensors.errors import SensorsError
from simxr_sim.nodes.params import declare_config
from simxr_sim.nodes.runtime import spin_node
from std_msgs.msg import Header
from std_srvs.srv import Trigger

_NANO = 1_000_000_000
#: Latency stages reported on /diagnostics.
STAGES = ('decode_validate', 'preprocess', 'sync_wait', 'assemble_publish', 'end_to_end')


@dataclass(frozen=True)
class IngestConfig:
    """
    Settings of the headset ingestion node (parameters of the same names).

    Fields:
        rig: rig name (config/rigs/<name>.yaml) or a rig file path.
        image_topic: image topic template; {rig} and {camera} are replaced.
        camera_info_topic: camera info topic template.
        pose_topic: the headset PoseStamped topic.
        reset_topic: Header topic of replay time jumps ('' : none).
        output_topic: the HeadsetObservation topic.
        pose_convention: the pose source's axes (core.frames: rep103, openxr, unity, ...).
        world_frame_id: frame_id of the published observations.
        reliable: subscribe reliably (replays checked message by message); false: best
            effort, which also matches sensor-data publishers.
        queue_depth: subscription queue depth.
        poll_period_s: how often overdue frame sets are finalized (s).
        diagnostics_period_s: /diagnostics period (s).
        latency_window: samples kept per latency stage.
        calibrate_on_start: run the standing calibration once at start.
        sync, validate, preprocess, calibration: the components' settings.

    """

    rig: str = 'quest2'
    image_topic: str = '/headset/{camera}/image_raw'
    camera_info_topic: str = '/headset/{camera}/camera_info'
    pose_topic: str = '/headset/pose'
    reset_topic: str = '/bag_player/loop'
    output_topic: str = 'headset_observation'
    pose_convention: str = 'rep103'
    world_frame_id: str = 'world'
    reliable: bool = False
    queue_depth: int = 10
    poll_period_s: float = 0.01
    diagnostics_period_s: float = 1.0
    latency_window: int = 600
    calibrate_on_start: bool = False
    sync: SyncConfig = SyncConfig()
    validate: ValidationConfig = ValidationConfig()
    preprocess: PreprocessConfig = PreprocessConfig()
    calibration: CalibrationConfig = CalibrationConfig()


@dataclass
class IngestStats:
    """Counters of the node (``sync.stats`` has the synchronizer's own)."""

    images: Counter = field(default_factory=Counter)
    camera_infos: Counter = field(default_factory=Counter)
    poses: int = 0
    rejected: Counter = field(default_factory=Counter)
    published: int = 0
    resets: int = 0
    stale: int = 0
    errors: int = 0


@dataclass
class _CalibrationRun:
    deadline: float
    user: str
    session: str
    save: bool
    future: Optional[Future]


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * _NANO + int(stamp.nanosec)


def _time(stamp_ns: int) -> Any:
    header = Header()
    header.stamp.sec, header.stamp.nanosec = stamp_ns // _NANO, stamp_ns % _NANO
    return header.stamp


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
        self.latency = {s: deque(maxlen=cfg.latency_window) for s in STAGES}
        m = cfg.calibration.headset_above_head_m
        self.headset_above_head = m if m >= 0.0 else float(self.rig.head_offset.xyz[2])
        self.detector = StillDetector(cfg.calibration)
        self.calibration: Optional[CalibrationResult] = None
        self.floor_offset = 0.0
        self.height_scale = cfg.calibration.height_scale
        self._calib_run: Optional[_CalibrationRun] = None
        self._sequence = 0
        self._prev: Optional[tuple[int, np.ndarray, np.ndarray]] = None
        self._last_jump: Optional[tuple[int, float]] = None
        self._last_diag = (time.monotonic(), 0, Counter())
        # Every callback takes this lock and has a mutually exclusive group of its own: a
        # multi-threaded executor then dispatches every ready topic each cycle (fair, each
        # topic in order) instead of skipping those whose shared group is busy, which
        # starves the topics created last.
        self._lock = threading.Lock()

        def group() -> MutuallyExclusiveCallbackGroup:
            return MutuallyExclusiveCallbackGroup()
        self._zero_views = [self._image_msg(np.zeros(p.size[::-1], np.uint8), p.output_model
                                            .frame_id, 0) for p in self.preprocessors]
        qos = QoSProfile(depth=cfg.queue_depth, reliability=ReliabilityPolicy.RELIABLE
                         if cfg.reliable else ReliabilityPolicy.BEST_EFFORT)
        # The pose first: executors serve ready entities in creation order, and a set cannot
        # leave before its pose (a starved pose subscription turns good frames stale).
        self.create_subscription(PoseStamped, cfg.pose_topic, self._guard(self.on_pose), qos,
                                 callback_group=group())
        self.image_topics, self.info_topics = [], []
        for i, name in enumerate(self.names):
            image_topic = cfg.image_topic.format(rig=self.rig.name, camera=name)
            info_topic = cfg.camera_info_topic.format(rig=self.rig.name, camera=name)
            self.image_topics.append(image_topic)
            self.info_topics.append(info_topic)
            self.create_subscription(Image, image_topic, self._guard(
                lambda msg, i=i: self.on_image(i, msg)), qos, callback_group=group())
            self.create_subscription(CameraInfo, info_topic, self._guard(
                lambda msg, i=i: self.on_camera_info(i, msg)), qos, callback_group=group())
        if cfg.reset_topic:
            self.create_subscription(Header, cfg.reset_topic, self._guard(self.on_time_jump), 10,
                                     callback_group=group())
        self.pub = self.create_publisher(HeadsetObservation, cfg.output_topic, 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(cfg.poll_period_s, self._guard(self._poll), callback_group=group())
        self.create_timer(cfg.diagnostics_period_s, self._guard(self.publish_diagnostics),
                          callback_group=group())
        services = MutuallyExclusiveCallbackGroup()
        self.create_service(Calibrate, '~/calibrate', self.handle_calibrate,
                            callback_group=services)
        self.create_service(Trigger, '~/clear_calibration', self._locked(
            self.handle_clear_calibration), callback_group=group())
        self.create_service(Trigger, '~/reset', self._locked(self.handle_reset),
                            callback_group=group())
        if cfg.calibration.load_on_start and cfg.calibration.directory:
            try:
                self.apply_calibration(load_calibration(cfg.calibration.directory,
                                                        cfg.calibration.user))
            except CalibrationError as exc:
                self.get_logger().warning(f'no saved calibration applied: {exc}')
        if cfg.calibrate_on_start:
            self.start_calibration(cfg.calibration.timeout_s)
        self.get_logger().info(
            f'rig {self.rig.name}: {len(self.names)} cameras on {", ".join(self.image_topics)}; '
            f'pose {cfg.pose_topic} ({self.convention.name}); views '
            f'{self.preprocessors[0].size[0]}x{self.preprocessors[0].size[1]}')

    # ---- helpers -----------------------------------------------------------------------
    def _guard(self, fn: Callable[..., None]) -> Callable[..., None]:
        def wrapped(*args: Any) -> None:
            with self._lock:
                try:
                    fn(*args)
                except Exception as exc:  # noqa: BLE001 - a bad message must not kill the node
                    self.stats.errors += 1
                    self.get_logger().error(f'{type(exc).__name__}: {exc}',
                                            throttle_duration_sec=1.0)
        return wrapped

    def _locked(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        def wrapped(*args: Any) -> Any:
            with self._lock:
                return fn(*args)
        return wrapped

    def _image_msg(self, view: np.ndarray, frame_id: str, stamp_ns: int) -> Image:
        msg = Image(height=int(view.shape[0]), width=int(view.shape[1]), encoding='mono8',
                    is_bigendian=0, step=int(view.shape[1]))
        msg.header.frame_id = frame_id
        msg.header.stamp = _time(stamp_ns)
        msg.data = array.array('B', view.tobytes())
        return msg

    def _reject(self, stream: str, exc: Rejected) -> None:
        self.stats.rejected[(stream, exc.reason)] += 1
        self.get_logger().warning(f'rejected {stream}: {exc}', throttle_duration_sec=1.0)

    # ---- inputs ------------------------------------------------------------------------
    def on_image(self, index: int, msg: Image) -> None:
        """Validate, preprocess and synchronize one camera frame."""
        t0 = time.monotonic()
        name = self.names[index]
        self.stats.images[name] += 1
        stamp = _ns(msg.header.stamp)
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
        view = pre(mono) if mono.shape[1::-1] == pre.raw_size else \
            self._resize_foreign(pre, mono)
        t2 = time.monotonic()
        self.latency['decode_validate'].append(t1 - t0)
        self.latency['preprocess'].append(t2 - t1)
        self._emit(self.sync.add_frame(index, stamp, view, t0))

    @staticmethod
    def _resize_foreign(pre: Any, mono: np.ndarray) -> np.ndarray:
        import cv2
        native = cv2.resize(np.ascontiguousarray(mono), pre.raw_size,
                            interpolation=cv2.INTER_AREA)
        return pre(native)

    def on_camera_info(self, index: int, msg: CameraInfo) -> None:
        """Check a camera's info against the rig (size); count it."""
        name = self.names[index]
        self.stats.camera_infos[name] += 1
        expected = self.preprocessors[index].raw_size
        if (msg.width, msg.height) != expected:
            self._reject(f'{name} camera_info', Rejected(
                'size', f'camera_info is {msg.width}x{msg.height}, the rig says '
                f'{expected[0]}x{expected[1]}; is it the right rig?'))

    def on_pose(self, msg: PoseStamped) -> None:
        """Validate a headset pose, convert it to REP-103 and hand it on."""
        now = time.monotonic()
        self.stats.poses += 1
        stamp = _ns(msg.header.stamp)
        p = msg.pose.position
        o = msg.pose.orientation
        position = np.array([p.x, p.y, p.z])
        quat = np.array([o.w, o.x, o.y, o.z])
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
            self._prev = None
            self.get_logger().warning('headset pose moved for good (recentred?): accepted')
        position, quat = self.convention.pose(position, quat)
        if self._calib_run is not None:
            still = self.detector.add(stamp, position, quat)
            if still is not None:
                self._finish_calibration(still)
        self._emit(self.sync.add_pose(stamp, position, quat, now))

    def on_time_jump(self, msg: Header) -> None:
        """Reset on a replay time jump, unless the streams already did for this jump."""
        target = _ns(msg.stamp)
        if self._last_jump is not None:
            jump_stamp, at = self._last_jump
            if 0 <= jump_stamp - target <= _NANO and time.monotonic() - at < 1.0:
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
        self.detector.reset()
        self._prev = None
        self._sequence = 0
        self._last_jump = None
        self.stats.resets += 1
        self.get_logger().info(f'reset: {why}')

    def _poll(self) -> None:
        self._emit(self.sync.poll(time.monotonic()))
        run = self._calib_run
        if run is not None and time.monotonic() > run.deadline:
            self._end_calibration(False, f'no still period within the timeout: '
                                         f'{self.detector.reason}; stand still and look ahead')

    # ---- outputs -----------------------------------------------------------------------
    def _emit(self, outputs: list) -> None:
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
        msg.header.stamp = _time(obs.stamp_ns)
        msg.header.frame_id = self.config.world_frame_id
        msg.headset_pose = Pose(
            position=Point(x=float(position[0]), y=float(position[1]), z=float(position[2])),
            orientation=Quaternion(w=float(quat[0]), x=float(quat[1]), y=float(quat[2]),
                                   z=float(quat[3])))
        msg.headset_twist = self._twist(obs.stamp_ns, position, quat)
        views = []
        for i, frame in enumerate(obs.frames):
            if frame is None or frame.payload is None:
                zero = self._zero_views[i]
                zero.header.stamp = msg.header.stamp
                views.append(zero)
            else:
                views.append(self._image_msg(frame.payload, self.preprocessors[i]
                                             .output_model.frame_id, frame.stamp_ns))
        msg.views = views
        msg.view_valid = [f is not None and f.payload is not None for f in obs.frames]
        self.pub.publish(msg)
        self._sequence += 1
        self.stats.published += 1
        t1 = time.monotonic()
        self.latency['sync_wait'].append(max(0.0, t0 - obs.opened))
        self.latency['assemble_publish'].append(t1 - t0)
        self.latency['end_to_end'].append(t1 - obs.last_input)

    def _twist(self, stamp: int, position: np.ndarray, quat: np.ndarray) -> Twist:
        twist = Twist()
        prev, self._prev = self._prev, (stamp, position, quat)
        if prev is None or stamp <= prev[0]:
            return twist
        dt = (stamp - prev[0]) / 1e9
        v = (position - prev[1]) / dt
        rel = quat_to_matrix(quat) @ quat_to_matrix(prev[2]).T  # world-frame increment
        angle = math.acos(max(-1.0, min(1.0, (np.trace(rel) - 1.0) / 2.0)))
        axis = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
        norm = float(np.linalg.norm(axis))
        w = axis / norm * angle / dt if norm > 1e-12 else np.zeros(3)
        twist.linear = Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))
        twist.angular = Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2]))
        return twist

    def latency_summary(self) -> dict[str, tuple[float, float, int]]:
        """Return per stage (p50 ms, p99 ms, samples)."""
        out = {}
        for stage, values in self.latency.items():
            if values:
                arr = np.array(values) * 1e3
                out[stage] = (float(np.percentile(arr, 50)), float(np.percentile(arr, 99)),
                              len(arr))
        return out

    def diagnostics(self) -> DiagnosticStatus:
        """Return the node's diagnostic status (see the module docstring)."""
        now = time.monotonic()
        sync = self.sync.stats
        problems = Counter(self.stats.rejected)
        for reason, n in sync.drops.items():
            problems[('sync', reason)] += n
        last_time, last_published, last_problems = self._last_diag
        self._last_diag = (now, self.stats.published, problems)
        new_problems = problems - last_problems
        rate = (self.stats.published - last_published) / max(now - last_time, 1e-9)
        values: dict[str, Any] = {
            'rig': self.rig.name, 'pose_convention': self.convention.name,
            'observations': self.stats.published, 'observation_rate_hz': f'{rate:.2f}',
            'sequence': self._sequence, 'complete_sets': sync.complete,
            'overdue_sets': sync.overdue, 'open_sets': self.sync.open_sets,
            'poses_received': self.stats.poses, 'resets': self.stats.resets,
            'callback_errors': self.stats.errors, 'floor_offset_m': f'{self.floor_offset:.4f}',
            'height_scale': f'{self.height_scale:.4f}',
            'calibrating': self._calib_run is not None,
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
        level, message = DiagnosticStatus.OK, 'ok'
        if new_problems:
            level = DiagnosticStatus.WARN
            message = 'rejected or dropped: ' + ', '.join(
                f'{s}.{r} x{n}' for (s, r), n in sorted(new_problems.items()))
        if new_problems[('sync', 'stale_pose')]:
            message = 'headset pose stale: no observations; ' + message
        return DiagnosticStatus(level=level, name=f'{self.get_name()}: headset ingestion',
                                hardware_id=self.rig.name, message=message,
                                values=[KeyValue(key=k, value=str(v)) for k, v in
                                        values.items()])

    def publish_diagnostics(self) -> None:
        """Publish the status on /diagnostics."""
        msg = DiagnosticArray(status=[self.diagnostics()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)

    # ---- calibration -------------------------------------------------------------------
    def start_calibration(self, timeout_s: float, user: str = '', session: str = '',
                          save: bool = True, future: Optional[Future] = None) -> None:
        """Start waiting for a still period (the result completes ``future``)."""
        if self._calib_run is not None:
            raise CalibrationError('a calibration is already running; wait for it')
        cfg = self.config.calibration
        self.detector.reset()
        self._calib_run = _CalibrationRun(
            deadline=time.monotonic() + (timeout_s if timeout_s > 0 else cfg.timeout_s),
            user=user or cfg.user, session=session or cfg.session, save=save, future=future)
        self.get_logger().info('calibrating: stand still and look straight ahead')

    def _finish_calibration(self, still: Any) -> None:
        run = self._calib_run
        try:
            result = estimate(still, self.config.calibration, self.headset_above_head,
                              user=run.user, session=run.session, rig=self.rig.name)
        except CalibrationError as exc:
            self._end_calibration(False, str(exc))
            return
        self.apply_calibration(result)
        path = ''
        if run.save and self.config.calibration.directory:
            try:
                path = str(save_calibration(result, self.config.calibration.directory))
            except CalibrationError as exc:
                self._end_calibration(False, f'calibration applied but not saved: {exc}',
                                      result)
                return
        self._end_calibration(True, f'calibrated: floor offset {result.floor_offset_m:+.3f} m, '
                                    f'height scale {result.height_scale:.3f}', result, path)

    def _end_calibration(self, ok: bool, message: str,
                         result: Optional[CalibrationResult] = None, path: str = '') -> None:
        run, self._calib_run = self._calib_run, None
        if ok:
            self.get_logger().info(message)
        else:
            self.get_logger().warning(message)
        if run is not None and run.future is not None and not run.future.done():
            run.future.set_result((ok, message, result, path))

    def apply_calibration(self, result: CalibrationResult) -> None:
        """Use ``result`` from now on (floor offset on the output z, height scale)."""
        self.calibration = result
        self.floor_offset = result.floor_offset_m
        self.height_scale = result.height_scale
        self._prev = None

    async def handle_calibrate(self, request: Any, response: Any) -> Any:
        """Wait for a still period, apply and save the calibration (simxr_msgs/Calibrate)."""
        future = Future()
        try:
            with self._lock:
                self.start_calibration(request.timeout, request.user, request.session,
                                       request.save, future)
        except SensorsError as exc:
            response.success, response.message = False, str(exc)
            return response
        ok, message, result, path = await future
        response.success, response.message, response.path = ok, message, path
        if result is not None:
            response.floor_offset = result.floor_offset_m
            response.height_scale = result.height_scale
            response.head_height = result.wearer_head_height_m
        return response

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
