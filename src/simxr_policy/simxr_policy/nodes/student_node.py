"""
Student policy node: the headset's views and pose + the humanoid's state -> PD targets.

Subscriptions: ``headset_observation`` (simxr_msgs/HeadsetObservation, from the headset
ingestion node) and ``humanoid_state`` (from the sim node). The headset's velocity is
computed here from successive poses, with the finite differences of training.
Publication: ``pd_target`` for
the state's tick, stamped with the camera stamp of the observation it was computed from.
Which observation answers which state, and in real time whether an observation or a state
triggers a command (``realtime_trigger``), is ``core.student.gate``'s rule (lockstep or real
time); in lockstep the node asks a bag player in lockstep for its frames on ``ack_topic``:
an std_msgs/UInt64 counting the frames asked for in all (``lockstep_window`` when ready,
one more per consumed observation), repeated every 0.5 s, so an early or lost ack is made
good and a repeat never releases a frame twice. Stale inputs stop the
commands (logged, counted, on /diagnostics) until fresh ones come; a missing camera is an
invalid view the network was trained to do without; a NaN pose or state is rejected and
counted. Inference time per tick and input age are on /diagnostics (p50 / p99).
With ``checkpoint_topic`` set, the node follows a training node's announcements: each
announced student is loaded in the background and swapped in before the next tick, so no
tick goes unanswered during a reload.
"""

from __future__ import annotations

import time

from geometry_msgs.msg import TransformStamped
import numpy as np
from simxr_msgs.msg import HeadsetObservation
from simxr_policy.core.student.gate import GateConfig, ObservationGate, RealtimeTrigger
from simxr_policy.core.student.node_config import StudentNodeConfig
from simxr_policy.core.student.policy import load_student
from simxr_policy.core.student.runtime import StudentRuntime
from simxr_policy.errors import CheckpointError, PolicyError
from simxr_policy.nodes.checkpoint_follower import CheckpointFollower
from simxr_policy.nodes.convert import state_arrays
from simxr_policy.nodes.policy_node import PolicyNode
from simxr_ros.params import declare_config
from simxr_ros.qos import observation_qos, sensor_qos
from simxr_ros.runtime import spin_node
from simxr_ros.stamps import stamp_msg, stamp_ns
from simxr_ros.tf import StaticTransformBroadcaster
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.state_cdr import StateWire
from simxr_sim.errors import SimError
from std_msgs.msg import UInt64


def observation_arrays(msg: HeadsetObservation) -> dict:
    """
    Core arrays of a HeadsetObservation.

    A wxyz quaternion and (V, H, W) uint8 views; the velocities are the runtime's, see
    ``StudentRuntime.add_velocities``.
    """
    p, q = msg.headset_pose.position, msg.headset_pose.orientation
    views = np.stack([np.asarray(v.data, dtype=np.uint8).reshape(v.height, v.width)
                      for v in msg.views]) if msg.views else np.zeros((0, 1, 1), np.uint8)
    return {'stamp_ns': stamp_ns(msg.header.stamp),
            'pos': np.array([p.x, p.y, p.z]), 'quat': np.array([q.w, q.x, q.y, q.z]),
            'views': views, 'valid': np.asarray(msg.view_valid, dtype=bool),
            'camera_names': tuple(msg.camera_names)}


class StudentNode(PolicyNode):
    """Publish the student's PD targets (see the module docstring)."""

    policy_name = 'student'

    def __init__(self, **kwargs) -> None:
        super().__init__('student', **kwargs)
        self.config = declare_config(self, StudentNodeConfig)
        self.runtime = StudentRuntime.load(self.config)
        self.policy_name = f'student:{self.runtime.name}'
        self.gate: ObservationGate = ObservationGate(GateConfig(
            mode=self.config.mode, stale_after_s=self.config.stale_after_s))
        self.pending: StateWire | None = None
        self.trigger = RealtimeTrigger(self.config.realtime_trigger, self.config.stale_after_s)
        self.latest_state: StateWire | None = None
        self.triggered = {'observation': 0, 'state': 0}
        self._by_observation = False
        self.last_answer: tuple[int, list[float]] | None = None
        self.source_stamp_ns: int | None = None   # the camera stamp of the last command
        self.ack = self.create_publisher(UInt64, self.config.ack_topic, 10) \
            if self.config.ack_topic and self.config.mode == 'lockstep' else None
        # Lockstep: frames asked of the player in all; ready: the first frame and the window.
        self.frames_asked = self.config.lockstep_window
        self.create_subscription(HeadsetObservation, 'headset_observation',
                                 self._on_observation, self._observation_qos())
        self.tf_static = StaticTransformBroadcaster(self)
        self.tf_static.send([self._mount_transform()])
        self.follower = CheckpointFollower(self, self.config.checkpoint_topic, self._load) \
            if self.config.checkpoint_topic else None
        self.start()
        if self.ack is not None:
            self.create_timer(0.5, self._send_ack)
        self.get_logger().info(f'student {self.runtime.name} ({self.runtime.describe()}), '
                               f'{self.config.mode}, backend {self.config.backend}')

    def _mount_transform(self) -> TransformStamped:
        """Head -> headset_mount: where the rig puts the headset on the avatar's head."""
        t = TransformStamped()
        t.header.stamp = self.get_clock().now().to_msg()
        t.header.frame_id, t.child_frame_id = smpl.HEAD_BODY, 'headset_mount'
        pos, quat = self.runtime.mount_pose()
        tr, q = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z = (float(v) for v in pos)
        q.w, q.x, q.y, q.z = (float(v) for v in quat)
        return t

    def _observation_qos(self):
        """Lockstep: the replay's kept frames (frames sent before the match are not lost)."""
        if self.config.mode == 'lockstep' and not self.config.observation_depth:
            return observation_qos(replay=True)
        return sensor_qos(self.config.observation_depth or 1, reliable=True)

    def _now(self) -> float:
        return time.monotonic()

    def _send_ack(self) -> None:
        """Lockstep: say how many frames this node has asked for in all (a repeat is free)."""
        self.ack.publish(UInt64(data=self.frames_asked))

    def _ask_next_frame(self) -> None:
        if self.ack is not None:
            self.frames_asked += 1
            self._send_ack()

    def _on_observation(self, msg: HeadsetObservation) -> None:
        try:
            obs = observation_arrays(msg)
            self.runtime.check_observation(obs)
            obs = self.runtime.add_velocities(obs)
        except PolicyError as exc:
            self._reject(f'observation rejected: {exc}')
            return
        self.runtime.observations_seen += 1
        dropped = self.gate.dropped
        self.gate.observe(obs, self._now())
        if self.gate.dropped > dropped:
            self.get_logger().warning(
                f'lockstep: more than {self.gate.config.max_queued} observations waiting for '
                'the sim, the oldest dropped; whatever sends frames sends them before they are '
                'asked for (ack_topic)', throttle_duration_sec=5.0)
        if self.gate.waiting == 0:
            self._ask_next_frame()   # the starting frame: ask for the next one
        if self.pending is not None:
            state, self.pending = self.pending, None
            self._on_state(state)
        if self.config.mode == 'realtime' and \
                self.trigger.on_observation(self._now(), self._compute_s()):
            self.triggered['observation'] += 1
            self._by_observation = True
            self._answer(self.latest_state)
            self._by_observation = False

    def _compute_s(self) -> float:
        """Return the recent median inference time (s): how long a command takes."""
        times = self.runtime.infer_ms
        return float(np.median(times)) * 1e-3 if times else 0.0

    def _load(self, path, ann) -> StudentRuntime:
        """Background thread: an announced student, for the same rig and views."""
        new = StudentRuntime(load_student(path), f'{ann.run}:v{ann.version}',
                             self.config.backend)
        old = self.runtime.policy
        if new.policy.rig.name != old.rig.name or new.policy.config != old.config:
            raise CheckpointError(f'{path} is a {new.describe()} student, this node runs '
                                  f'{self.runtime.describe()}: not swapped')
        return new

    def _swap_announced(self) -> None:
        """Between ticks: swap in the announced student loaded meanwhile."""
        new = self.follower.take() if self.follower is not None else None
        if new is not None:
            self.runtime.adopt(new)
            self.policy_name = f'student:{new.name}'
            self.get_logger().info(f'now acting with announced student {new.name}')

    def act(self, state: StateWire):
        """Answer ``state`` with the gate's observation, or raise to skip it."""
        self._swap_announced()
        if self.config.mode == 'lockstep' and self.last_answer is not None and \
                self.last_answer[0] == state.tick:
            return self.last_answer[1]   # the sim re-sent a tick we answered
        obs, age = self.gate.take(self._now())
        if obs is None:
            if self.config.mode == 'lockstep':
                self.pending = state
                raise _Wait()
            raise PolicyError(f'inputs stale ({age:.2f} s old, limit '
                              f'{self.config.stale_after_s} s): not commanding until fresh '
                              'headset observations come')
        targets = self.runtime.state_targets(state_arrays(state), obs, age).tolist()
        self.last_answer = (state.tick, targets)
        self.source_stamp_ns = obs['stamp_ns']
        self.trigger.acted(self._by_observation)
        self._ask_next_frame()
        return targets

    def command_stamp(self, state: StateWire):
        """Return the camera stamp of the observation the command was computed from."""
        if self.source_stamp_ns is None:
            return stamp_msg(state.stamp_ns)
        return stamp_msg(self.source_stamp_ns)

    def _on_state(self, state: StateWire) -> None:
        if self.config.mode == 'realtime':
            self.latest_state = state
            if not self.trigger.on_state(int(state.tick), float(state.sim_time), self._now()):
                return
            self.triggered['state'] += 1
        self._answer(state)

    def _answer(self, state: StateWire) -> None:
        try:
            super()._on_state(state)
        except _Wait:
            pass

    def _reject(self, text: str) -> None:
        self.errors += 1
        self.last_error = text
        self.get_logger().error(text, throttle_duration_sec=1.0)

    def diagnostic_values(self) -> dict:
        """Inference time, input age, staleness and the gate's counts."""
        return {**self.runtime.stats(), 'stale': self.gate.stale,
                'stale_episodes': self.gate.stale_count, 'queued': self.gate.waiting,
                'dropped_observations': self.gate.dropped, 'policy': self.policy_name,
                'checkpoint_errors': self.follower.errors if self.follower else 0,
                'realtime_trigger': self.config.realtime_trigger,
                'triggered_by_observation': self.triggered['observation'],
                'triggered_by_state': self.triggered['state']}


class _Wait(Exception):
    """Lockstep: the state waits for its observation (not an error)."""


def main(args=None) -> None:
    """Run the student until SIGINT/SIGTERM."""
    spin_node(StudentNode, 'student_node', args, startup_errors=(PolicyError, SimError))


if __name__ == '__main__':
    main()
