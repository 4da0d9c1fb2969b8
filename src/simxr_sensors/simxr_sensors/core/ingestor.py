"""
Headset ingestion as a state machine: camera frames and headset poses in, observations out.

``HeadsetIngestor`` owns what the ingestion node used to do between its callbacks: per image
the stamp order (a stamp going back is a time jump: everything resets), the size and
encoding, the preprocessing and the synchronizer; per pose the checks (NaN/Inf, norm, order,
jumps), REP-103, the calibration detector and the synchronizer; resets on a replay's time
jump (once per jump, however many streams saw it); the headset twist and the calibration's
floor offset of each observation; counters and per-stage latency. Like ``sync.py`` it takes
wall time as an argument (``now``; the stage timings read ``clock``), touches no ROS, and
answers each input with ``Events``: what to publish, what to log and count. The node
(``nodes/headset_ingest.py``) only decodes the raw message bytes, calls in and publishes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Any, Callable, Optional

import numpy as np
from simxr_sensors.core.calibration import CalibrationResult
from simxr_sensors.core.calibration_session import CalibrationOutcome, CalibrationSession
from simxr_sensors.core.frames import get_convention
from simxr_sensors.core.image_cdr import decode_camera_info_size, decode_image, ImageWire
from simxr_sensors.core.ingest import (IngestConfig, IngestStats, problem_message,
                                       ProblemTracker, STAGES)
from simxr_sensors.core.latency import LatencyStats
from simxr_sensors.core.preprocess import rig_preprocessors
from simxr_sensors.core.rig import Rig
from simxr_sensors.core.sync import Dropped, Observation, Synchronizer
from simxr_sensors.core.twist import TwistEstimator
from simxr_sensors.core.validate import check_size, image_to_mono, PoseValidator, StampOrder
from simxr_sensors.errors import Rejected, TimeJump

NANO = 1_000_000_000
#: A replay's ~/loop message within this many s of a stream's own jump is the same jump.
_SAME_JUMP_S = 1.0


@dataclass(frozen=True)
class ReadyObservation:
    """A synchronized set with the pose the node publishes (floor offset added) and twist."""

    obs: Observation
    position: np.ndarray        # (3,) m, REP-103 world, the calibration's floor offset added
    quat_wxyz: np.ndarray       # (4,)
    linear: np.ndarray          # (3,) m/s, world
    angular: np.ndarray         # (3,) rad/s, world
    sequence: int

    @property
    def stamp_ns(self) -> int:
        """Return the set's stamp (ns)."""
        return self.obs.stamp_ns


@dataclass
class Events:
    """What one input produced: observations to publish, and what to log."""

    observations: list[ReadyObservation] = field(default_factory=list)
    rejected: list[tuple[str, Rejected]] = field(default_factory=list)   # (stream, error)
    dropped: list[Dropped] = field(default_factory=list)
    resets: list[str] = field(default_factory=list)                     # their reasons
    notes: list[str] = field(default_factory=list)                      # warnings to log
    calibration: Optional[CalibrationOutcome] = None


class HeadsetIngestor:
    """The ingestion of one rig's streams (see the module docstring)."""

    def __init__(self, config: IngestConfig, rig: Rig, now: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        """Build the checks, preprocessors and synchronizer of ``rig``."""
        self.config, self.rig, self.clock = config, rig, clock
        self.convention = get_convention(config.pose_convention)
        self.preprocessors = rig_preprocessors(rig, config.preprocess)
        self.names = list(rig.camera_names)
        self.sync = Synchronizer(self.names, config.sync)
        self.pose_check = PoseValidator(config.validate, 'headset pose')
        self.orders = [StampOrder(f'camera {n}', config.validate.time_jump_s)
                       for n in self.names]
        self.stats = IngestStats()
        self.latency = LatencyStats(STAGES, config.latency_window)
        self.twist = TwistEstimator()
        self.calibration_session = CalibrationSession(config.calibration, rig)
        self.calibration: Optional[CalibrationResult] = None
        self.floor_offset = 0.0
        self.height_scale = config.calibration.height_scale
        self.sequence = 0
        self._last_jump: Optional[tuple[int, float]] = None
        self._problems = ProblemTracker(now)

    # ---- inputs ------------------------------------------------------------------------
    def add_image_bytes(self, index: int, data: bytes, now: float) -> Events:
        """Read one camera frame's CDR bytes (a malformed one is rejected) and add it."""
        try:
            image = decode_image(data)
        except Rejected as exc:
            self.stats.images[self.names[index]] += 1
            return self._reject(Events(), self.names[index], exc)
        return self.add_image(index, image, now)

    def add_image(self, index: int, image: ImageWire, now: float) -> Events:
        """Validate, preprocess and synchronize one camera frame received at ``now``."""
        events, name = Events(), self.names[index]
        self.stats.images[name] += 1
        stamp = image.stamp_ns
        try:
            self._check_order(self.orders[index], stamp, now, events)
        except Rejected as exc:
            return self._reject(events, name, exc)
        pre = self.preprocessors[index]
        try:
            if self.config.validate.require_native_size:
                check_size(image.width, image.height, pre.raw_size, name)
            mono = image_to_mono(image.encoding, image.width, image.height, image.step,
                                 image.data, bool(image.is_bigendian))
        except Rejected as exc:
            self._reject(events, name, exc)
            return self._sync(events, self.sync.add_frame(index, stamp, None, self.clock()))
        t1 = self.clock()
        view = pre.for_raw_size(mono.shape[1], mono.shape[0])(mono)
        self.latency.add('decode_validate', t1 - now)
        self.latency.add('preprocess', self.clock() - t1)
        return self._sync(events, self.sync.add_frame(index, stamp, view, now))

    def add_camera_info_bytes(self, index: int, data: bytes) -> Events:
        """Check a camera's info against the rig (its size, where native size is required)."""
        events, name = Events(), self.names[index]
        self.stats.camera_infos[name] += 1
        if not self.config.validate.require_native_size:
            return events   # images of another size are resized, their info with them
        try:
            info = decode_camera_info_size(data)
            check_size(info.width, info.height, self.preprocessors[index].raw_size,
                       f'{name} camera_info')
        except Rejected as exc:
            self._reject(events, f'{name} camera_info', exc)
        return events

    def add_pose(self, stamp: int, position: np.ndarray, quat: np.ndarray,
                 now: float) -> Events:
        """Validate a headset pose (its source's convention), convert it, synchronize it."""
        events = Events()
        self.stats.poses += 1
        try:
            try:
                position, quat = self.pose_check.check(stamp, position, quat)
            except TimeJump as exc:
                self._time_jump(str(exc), stamp, now, events)
                position, quat = self.pose_check.check(stamp, position, quat)
        except Rejected as exc:
            return self._reject(events, 'pose', exc)
        if self.pose_check.jumped:
            self.twist.reset()
            events.notes.append('headset pose moved for good (recentred?): accepted')
        position, quat = self.convention.pose(position, quat)
        outcome = self.calibration_session.add_pose(stamp, position, quat)
        if outcome is not None:
            self._end_calibration(outcome, events)
        return self._sync(events, self.sync.add_pose(stamp, position, quat, now))

    def replay_jump(self, target_ns: int, label: str, now: float) -> Events:
        """Reset on a replay's time jump, unless the streams already did for this jump."""
        events = Events()
        if self._last_jump is not None:
            jump_stamp, at = self._last_jump
            if 0 <= jump_stamp - target_ns <= NANO and now - at < _SAME_JUMP_S:
                self._last_jump = None
                return events
        self.reset(f'time jump ({label or "jump"}) to {target_ns / 1e9:.3f} s', events)
        return events

    def poll(self, now: float) -> Events:
        """Let overdue sets leave and a waiting calibration time out."""
        events = self._sync(Events(), self.sync.poll(now))
        outcome = self.calibration_session.poll(now)
        if outcome is not None:
            self._end_calibration(outcome, events)
        return events

    @property
    def wants_polling(self) -> bool:
        """Return whether a poll can change anything (a set is open or a calibration waits)."""
        return bool(self.sync.open_sets) or self.calibration_session.active or \
            not self.config.poll_only_open

    # ---- state -------------------------------------------------------------------------
    def reset(self, why: str, events: Optional[Events] = None) -> Events:
        """Forget every open set, pose and stamp; restart the sequence."""
        events = Events() if events is None else events
        self.sync.reset()
        self.pose_check.reset()
        for order in self.orders:
            order.reset()
        self.calibration_session.reset()
        self.twist.reset()
        self.sequence = 0
        self._last_jump = None
        self.stats.resets += 1
        events.resets.append(why)
        return events

    def start_calibration(self, now: float, timeout_s: float, user: str = '',
                          session: str = '', save: bool = True) -> None:
        """Start waiting for the wearer to stand still (the outcome comes in ``Events``)."""
        self.calibration_session.start(now, timeout_s, user, session, save)

    def apply_calibration(self, result: CalibrationResult) -> None:
        """Use ``result`` from now on (floor offset on the output z, height scale)."""
        self.calibration = result
        self.floor_offset = result.floor_offset_m
        self.height_scale = result.height_scale
        self.twist.reset()

    def clear_calibration(self) -> None:
        """Drop the calibration (offset 0, the configured height scale)."""
        self.calibration = None
        self.floor_offset = 0.0
        self.height_scale = self.config.calibration.height_scale

    def diagnostic_values(self, now: float, callback_errors: int) -> tuple[bool, str, dict]:
        """Return (ok, message, values) of one /diagnostics report since the last one."""
        sync = self.sync.stats
        rate, new_problems = self._problems.update(now, self.stats.published,
                                                   self.stats.rejected, sync.drops)
        values: dict[str, Any] = {
            'rig': self.rig.name, 'pose_convention': self.convention.name,
            'observations': self.stats.published, 'observation_rate_hz': f'{rate:.2f}',
            'sequence': self.sequence, 'complete_sets': sync.complete,
            'overdue_sets': sync.overdue, 'open_sets': self.sync.open_sets,
            'poses_received': self.stats.poses, 'resets': self.stats.resets,
            'callback_errors': callback_errors, 'floor_offset_m': f'{self.floor_offset:.4f}',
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
        for stage, (p50, p99, n) in self.latency.summary().items():
            values[f'latency_ms.{stage}.p50'] = f'{p50:.3f}'
            values[f'latency_ms.{stage}.p99'] = f'{p99:.3f}'
        ok, message = problem_message(new_problems)
        return ok, message, values

    def published(self, ready: ReadyObservation, assembled_at: float, sent_at: float) -> None:
        """Count an observation the node published and time its stages."""
        self.stats.published += 1
        self.latency.add('sync_wait', max(0.0, assembled_at - ready.obs.opened))
        self.latency.add('assemble_publish', sent_at - assembled_at)
        self.latency.add('end_to_end', sent_at - ready.obs.last_input)

    # ---- helpers -----------------------------------------------------------------------
    def _check_order(self, order: StampOrder, stamp: int, now: float, events: Events) -> None:
        try:
            order.check(stamp)
        except TimeJump as exc:
            self._time_jump(str(exc), stamp, now, events)
            order.check(stamp)

    def _time_jump(self, why: str, stamp: int, now: float, events: Events) -> None:
        """Reset because a stream's stamps went back (remembered for the replay's ~/loop)."""
        self.reset(why, events)
        self._last_jump = (stamp, now)

    def _reject(self, events: Events, stream: str, exc: Rejected) -> Events:
        self.stats.rejected[(stream, exc.reason)] += 1
        events.rejected.append((stream, exc))
        return events

    def _end_calibration(self, outcome: CalibrationOutcome, events: Events) -> None:
        if outcome.result is not None:
            self.apply_calibration(outcome.result)
        events.calibration = outcome

    def _sync(self, events: Events, outputs: list) -> Events:
        """Turn the synchronizer's outputs into observations (pose, twist) and drops."""
        for out in outputs:
            if isinstance(out, Dropped):
                if out.reason == 'stale_pose':
                    self.stats.stale += 1
                events.dropped.append(out)
            elif isinstance(out, Observation):
                position = np.array(out.position, dtype=np.float64)
                position[2] += self.floor_offset
                quat = np.asarray(out.quat_wxyz, dtype=np.float64)
                linear, angular = self.twist.update(out.stamp_ns, position, quat)
                events.observations.append(ReadyObservation(
                    out, position, quat, np.asarray(linear), np.asarray(angular),
                    self.sequence))
                self.sequence += 1
        return events
