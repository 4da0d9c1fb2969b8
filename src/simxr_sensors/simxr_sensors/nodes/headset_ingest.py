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

Images and camera infos are taken raw (their CDR bytes). What happens to each input is
``core.ingestor.HeadsetIngestor``'s (stamp order, encoding and size, preprocessing, pose
checks, REP-103, the calibration detector, the synchronizer, the floor offset and twist of an
observation, counters and latency); this node wires it to topics and services, logs what it
reports, and publishes its observations.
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
from simxr_ros.stamps import stamp_msg, stamp_ns
from simxr_sensors.core.calibration import CalibrationResult, load_calibration
from simxr_sensors.core.calibration_session import CalibrationOutcome
from simxr_sensors.core.ingest import IngestConfig
from simxr_sensors.core.ingestor import Events, HeadsetIngestor, ReadyObservation
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.errors import CalibrationError, SensorsError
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
        self.ingestor = HeadsetIngestor(cfg, self.rig, time.monotonic())
        self.names = self.ingestor.names
        self._calib_future: Optional[Future] = None
        # Every callback takes the guard's lock and has a mutually exclusive group of its
        # own: a multi-threaded executor then dispatches every ready topic each cycle (fair,
        # each topic in order) instead of skipping those whose shared group is busy, which
        # starves the topics created last. A stream of bad messages logs once a second.
        self.guard = CallbackGuard(self.get_logger(), throttle_s=1.0)

        def group() -> MutuallyExclusiveCallbackGroup:
            return MutuallyExclusiveCallbackGroup()
        self._zero_views = [convert.mono_image_msg(np.zeros(p.size[::-1], np.uint8),
                                                   p.output_model.frame_id, 0)
                            for p in self.ingestor.preprocessors]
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
        size = self.ingestor.preprocessors[0].size
        self.get_logger().info(
            f'rig {self.rig.name}: {len(self.names)} cameras on {", ".join(self.image_topics)}; '
            f'pose {cfg.pose_topic} ({self.ingestor.convention.name}); views '
            f'{size[0]}x{size[1]}')

    # The ingestor's state, for tests and tools.
    stats = property(lambda self: self.ingestor.stats)
    sync = property(lambda self: self.ingestor.sync)
    calibration_session = property(lambda self: self.ingestor.calibration_session)
    floor_offset = property(lambda self: self.ingestor.floor_offset)

    # ---- inputs: each hands its message to the ingestor and acts on what it answers ----
    def on_image_bytes(self, index: int, data: bytes) -> None:
        """Take one camera frame's CDR bytes."""
        self._handle(self.ingestor.add_image_bytes(index, data, time.monotonic()))

    def on_camera_info_bytes(self, index: int, data: bytes) -> None:
        """Take one camera info's CDR bytes (its size is checked against the rig)."""
        self._handle(self.ingestor.add_camera_info_bytes(index, data))

    def on_pose(self, msg: PoseStamped) -> None:
        """Take a headset pose."""
        now = time.monotonic()
        stamp, position, quat = convert.pose_stamped_arrays(msg)
        self._handle(self.ingestor.add_pose(stamp, position, quat, now))

    def on_time_jump(self, msg: Header) -> None:
        """Take the replay's ~/loop (a time jump)."""
        self._handle(self.ingestor.replay_jump(stamp_ns(msg.stamp), msg.frame_id,
                                               time.monotonic()))

    def reset(self, why: str) -> None:
        """Forget every open set, pose and stamp; restart the sequence."""
        self._handle(self.ingestor.reset(why))

    def _poll(self) -> None:
        self._handle(self.ingestor.poll(time.monotonic()))

    # ---- outputs -----------------------------------------------------------------------
    def _handle(self, events: Events) -> None:
        """Log and publish what an input produced."""
        log = self.get_logger()
        for why in events.resets:
            log.info(f'reset: {why}')
        for stream, exc in events.rejected:
            log.warning(f'rejected {stream}: {exc}', throttle_duration_sec=1.0)
        for note in events.notes:
            log.warning(note)
        for dropped in events.dropped:
            log.warning(dropped.message, throttle_duration_sec=1.0)
        if events.calibration is not None:
            self._end_calibration(events.calibration)
        self._update_poll()
        for ready in events.observations:
            self._publish(ready)

    def _update_poll(self) -> None:
        """Run the poll timer while a set is open or a calibration waits (its timeout)."""
        polling = self.ingestor.wants_polling
        if polling != self._polling:
            self._polling = polling
            if polling:
                self._poll_timer.reset()
            else:
                self._poll_timer.cancel()

    def _publish(self, ready: ReadyObservation) -> None:
        t0 = time.monotonic()
        obs = ready.obs
        msg = HeadsetObservation(rig=self.rig.name, camera_names=list(self.names),
                                 sequence=ready.sequence)
        msg.header.stamp = stamp_msg(obs.stamp_ns)
        msg.header.frame_id = self.config.world_frame_id
        msg.headset_pose = convert.pose_msg(ready.position, ready.quat_wxyz)
        msg.headset_twist = convert.twist_msg(ready.linear, ready.angular)
        msg.views, msg.view_valid = convert.view_msgs(
            [None if f is None else f.payload for f in obs.frames],
            [None if f is None else f.stamp_ns for f in obs.frames], self._zero_views,
            obs.stamp_ns)
        self.pub.publish(msg)
        self.ingestor.published(ready, t0, time.monotonic())

    def latency_summary(self) -> dict[str, tuple[float, float, int]]:
        """Return per stage (p50 ms, p99 ms, samples)."""
        return self.ingestor.latency.summary()

    def diagnostics(self) -> Any:
        """Return the node's diagnostic status (see the module docstring)."""
        ok, message, values = self.ingestor.diagnostic_values(time.monotonic(),
                                                              self.guard.errors)
        return diagnostics.status(f'{self.get_name()}: headset ingestion', self.rig.name,
                                  diagnostics.OK if ok else diagnostics.WARN, message, values)

    def publish_diagnostics(self) -> None:
        """Publish the status on /diagnostics."""
        self.diagnostics_pub.publish(self.diagnostics())

    # ---- calibration -------------------------------------------------------------------
    def start_calibration(self, timeout_s: float, user: str = '', session: str = '',
                          save: bool = True, future: Optional[Future] = None) -> None:
        """Start waiting for a still period (the outcome completes ``future``)."""
        self.ingestor.start_calibration(time.monotonic(), timeout_s, user, session, save)
        self._calib_future = future
        self._update_poll()
        self.get_logger().info('calibrating: stand still and look straight ahead')

    def _end_calibration(self, outcome: CalibrationOutcome) -> None:
        if outcome.ok:
            self.get_logger().info(outcome.message)
        else:
            self.get_logger().warning(outcome.message)
        future, self._calib_future = self._calib_future, None
        if future is not None and not future.done():
            future.set_result(outcome)

    def apply_calibration(self, result: CalibrationResult) -> None:
        """Use ``result`` from now on (floor offset on the output z, height scale)."""
        self.ingestor.apply_calibration(result)

    def destroy_node(self) -> None:
        """Stop the calibrate service's thread, then destroy the node."""
        self._calibrate_service.close()
        super().destroy_node()

    def handle_clear_calibration(self, request: Any, response: Any) -> Any:
        """Drop the calibration (offset 0, the configured height scale)."""
        self.ingestor.clear_calibration()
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
