"""
The simulation node: the physics-simulated humanoid avatar.

Subscribes ``pd_target`` (simxr_msgs/PDTarget); publishes ``humanoid_state``
(simxr_msgs/HumanoidState), ``reference_pose`` (simxr_msgs/ReferencePose), ``/joint_states``,
``/tf`` and ``/tf_static``, ``avatar_markers`` (MarkerArray), ``/clock`` (when
``publish_clock``) and ``/diagnostics`` at 1 Hz. Services ``~/reset``, ``~/step`` and
``~/set_paused``. The physics and the episode logic live in ``simxr_sim.core.sim_loop``.
"""

import threading
import time
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from simxr_msgs.msg import HumanoidState, PDTarget, ReferencePose
from simxr_msgs.srv import ResetEpisode, SetPaused, StepSim
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.reference import build_library
from simxr_sim.core.sim_loop import Mode, SimLoop, SimLoopConfig
from simxr_sim.core.task import FallConfig
from simxr_sim.errors import SimError
from simxr_sim.nodes import convert
from simxr_sim.nodes.params import declare_config
from simxr_sim.nodes.runtime import spin_node
from simxr_sim.nodes.tf_broadcast import StaticTransformBroadcaster, TransformBroadcaster
from visualization_msgs.msg import MarkerArray

# Latest state, reliable, kept for late joiners: a lockstep client that starts after the
# reset still gets the state it must answer.
STATE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class SimNode(Node):
    """Runs the humanoid in lockstep with its commands, or in real time on a timer."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        self.frame_id = self.declare_parameter('frame_id', 'world').value
        self.publish_clock = self.declare_parameter('publish_clock', True).value
        self.publish_markers = self.declare_parameter('publish_markers', True).value
        # Lockstep: re-send the state when no command answered it for this long (s), so that
        # a policy that joined late or lost a message resumes the loop instead of deadlocking.
        self.lockstep_resend_s = float(self.declare_parameter('lockstep_resend_s', 0.5).value)
        motions = list(self.declare_parameter('motions', ['procedural:walk']).value)
        headset_offset = list(self.declare_parameter(
            'headset_offset', [0.09, 0.0, 0.07]).value)  # m, in the Head frame
        humanoid = declare_config(self, HumanoidConfig, 'humanoid')
        # The node's own fall default: falling down, not straying from the reference.
        fall = declare_config(self, FallConfig, 'fall', FallConfig(max_reference_distance=None))
        self.config = SimLoopConfig(
            mode=self.declare_parameter('mode', Mode.LOCKSTEP.value).value,
            humanoid=humanoid, fall=fall,
            reset_on_fall=self.declare_parameter('reset_on_fall', False).value,
            loop_reference=self.declare_parameter('loop_reference', True).value)
        library = build_library(motions, humanoid.control_rate_hz, humanoid.height_scale)
        self.loop = SimLoop(self.config, library)
        self.paused = False
        self.callback_errors = 0
        self._lock = threading.Lock()

        self.state_pub = self.create_publisher(HumanoidState, 'humanoid_state', STATE_QOS)
        self.reference_pub = self.create_publisher(ReferencePose, 'reference_pose', STATE_QOS)
        self.joint_pub = self.create_publisher(JointState, '/joint_states', 10)
        self.marker_pub = self.create_publisher(MarkerArray, 'avatar_markers', 1)
        self.clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.tf = TransformBroadcaster(self)
        self.tf_static = StaticTransformBroadcaster(self)
        self.tf_static.send([self._headset_mount(headset_offset)])

        self.create_subscription(PDTarget, 'pd_target', self._guard(self._on_target),
                                 COMMAND_QOS)
        self.create_service(ResetEpisode, '~/reset', self._guard_srv(self._on_reset))
        self.create_service(StepSim, '~/step', self._guard_srv(self._on_step))
        self.create_service(SetPaused, '~/set_paused', self._guard_srv(self._on_set_paused))
        if self.loop.mode is Mode.REALTIME:
            self.create_timer(self.config.humanoid.control_dt, self._guard(self._on_timer))
        elif self.lockstep_resend_s > 0:
            self.create_timer(min(0.1, self.lockstep_resend_s), self._guard(self._on_resend))
        self._last_publish = time.monotonic()
        self._last_state = None
        self.resends = 0
        self._diag_wall, self._diag_sim = time.monotonic(), 0.0
        self._sim_elapsed = 0.0
        self.create_timer(1.0, self._guard(self._publish_diagnostics))
        self._publish(self.loop.physics.read_state())
        self.get_logger().info(
            f'{self.loop.mode.value} sim of the SMPL humanoid at '
            f'{humanoid.control_rate_hz:g} Hz ({humanoid.substeps} substeps); motions: '
            f'{", ".join(library.names)}')

    # --- callback boundaries: log, count, keep running --------------------------------------
    def _guard(self, callback: Callable) -> Callable:
        def guarded(*args):
            try:
                with self._lock:
                    callback(*args)
            except Exception as exc:  # noqa: B902 - a callback must never kill the node
                self.callback_errors += 1
                self.get_logger().error(f'{callback.__name__} failed: {exc}')
        return guarded

    def _guard_srv(self, callback: Callable) -> Callable:
        def guarded(request, response):
            try:
                with self._lock:
                    return callback(request, response)
            except SimError as exc:
                response.success, response.message = False, str(exc)
            except Exception as exc:  # noqa: B902 - a service must always answer
                self.callback_errors += 1
                response.success, response.message = False, f'internal error: {exc}'
                self.get_logger().error(f'{callback.__name__} failed: {exc}')
            self.get_logger().warning(f'{callback.__name__} refused: {response.message}')
            return response
        return guarded

    # --- commands and ticks -----------------------------------------------------------------
    def _on_target(self, msg: PDTarget) -> None:
        targets = np.asarray(msg.targets, dtype=np.float64)
        if msg.joint_names and list(msg.joint_names) != list(smpl.HINGE_NAMES):
            targets = self._reorder(msg.joint_names, targets)
            if targets is None:
                return
        reason = self.loop.command(targets, msg.tick)
        if reason is not None:
            self.get_logger().warning(f'rejected PD target from {msg.policy!r}: {reason}',
                                      throttle_duration_sec=1.0)
            return
        if self.loop.mode is Mode.LOCKSTEP and not self.paused:
            self._tick()

    def _reorder(self, names, targets: np.ndarray):
        index = {n: i for i, n in enumerate(names)}
        missing = [n for n in smpl.HINGE_NAMES if n not in index]
        if missing or len(names) != len(targets):
            self.loop.stats.commands_rejected += 1
            self.loop.stats.last_rejection = (
                f'joint_names lacks {missing[:3]}' if missing else
                'joint_names and targets differ in length')
            self.get_logger().warning(f'rejected PD target: {self.loop.stats.last_rejection}',
                                      throttle_duration_sec=1.0)
            return None
        return targets[[index[n] for n in smpl.HINGE_NAMES]]

    def _on_resend(self) -> None:
        idle = time.monotonic() - self._last_publish
        if not self.paused and self._last_state is not None and idle > self.lockstep_resend_s:
            self.resends += 1
            self._publish(self._last_state)

    def _on_timer(self) -> None:
        if not self.paused:
            self._tick()

    def _tick(self) -> None:
        state = self.loop.step()
        self._sim_elapsed += self.config.humanoid.control_dt
        if self.loop.diverged:
            self.get_logger().error('physics diverged; the episode was reset to the reference')
        self._publish(state)

    # --- services ---------------------------------------------------------------------------
    def _on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        state = self.loop.reset(request.motion_name, int(request.frame))
        self.paused = bool(request.paused)
        self._publish(state)
        response.success, response.tick = True, self.loop.tick
        response.message = (f'reset to {self.loop.track.name!r} frame {request.frame}'
                            f'{" (paused)" if self.paused else ""}')
        return response

    def _on_step(self, request: StepSim.Request, response: StepSim.Response):
        for _ in range(int(request.ticks)):
            self._tick()
        response.success, response.tick = True, self.loop.tick
        response.message = f'stepped {request.ticks} tick(s) to tick {self.loop.tick}'
        return response

    def _on_set_paused(self, request: SetPaused.Request, response: SetPaused.Response):
        self.paused = bool(request.paused)
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # --- outputs ----------------------------------------------------------------------------
    def _stamp(self):
        if self.publish_clock:
            return convert.time_msg(self._sim_elapsed)
        return self.get_clock().now().to_msg()

    def _publish(self, state) -> None:
        self._last_publish, self._last_state = time.monotonic(), state
        stamp = self._stamp()
        loop, track = self.loop, self.loop.track
        frame = loop.reference_frame
        if self.publish_clock:
            self.clock_pub.publish(Clock(clock=stamp))
        self.state_pub.publish(convert.humanoid_state_msg(
            state, stamp=stamp, frame_id=self.frame_id, tick=loop.tick,
            sim_time=loop.physics.time, fallen=loop.fallen, diverged=loop.diverged,
            motion_name=track.name, motion_frame=frame))
        self.reference_pub.publish(convert.reference_pose_msg(
            stamp=stamp, frame_id=self.frame_id, motion_name=track.name, frame=frame,
            body_pos=track.body_pos[frame], body_quat=track.body_quat[frame],
            lin_vel=track.body_lin_vel[frame], ang_vel=track.body_ang_vel[frame]))
        self.joint_pub.publish(convert.joint_state_msg(state, stamp))
        self.tf.send(convert.body_transforms(state, stamp, self.frame_id))
        if self.publish_markers:
            self.marker_pub.publish(convert.avatar_markers(state, stamp, self.frame_id,
                                                           loop.fallen))

    def _headset_mount(self, offset) -> TransformStamped:
        t = TransformStamped()
        t.header.frame_id = smpl.HEAD_BODY
        t.child_frame_id = 'headset_mount'
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
            float(v) for v in offset)
        t.transform.rotation.w = 1.0
        return t

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        stats = self.loop.stats
        rtf = (self._sim_elapsed - self._diag_sim) / max(now - self._diag_wall, 1e-9)
        self._diag_wall, self._diag_sim = now, self._sim_elapsed
        level = DiagnosticStatus.OK
        if stats.divergences or stats.commands_rejected or self.callback_errors:
            level = DiagnosticStatus.WARN
        values = {
            'mode': self.loop.mode.value, 'paused': self.paused, 'tick': self.loop.tick,
            'ticks_total': stats.ticks, 'real_time_factor': f'{rtf:.3f}',
            'commands_applied': stats.commands_applied,
            'commands_rejected': stats.commands_rejected,
            'commands_duplicate': stats.commands_duplicate, 'state_resends': self.resends,
            'late_ticks': stats.late_ticks,
            'resets': stats.resets, 'falls': stats.falls, 'divergences': stats.divergences,
            'callback_errors': self.callback_errors, 'last_rejection': stats.last_rejection,
            'motion': self.loop.track.name,
        }
        status = DiagnosticStatus(
            level=level, name=f'{self.get_name()}: humanoid simulation',
            hardware_id='simxr_sim', message='running' if level == DiagnosticStatus.OK else
            'running with rejected commands or divergences',
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(msg)


def main(args=None) -> None:
    """Run the sim node until SIGINT/SIGTERM."""
    spin_node(SimNode, 'sim_node', args, startup_errors=(SimError,))


if __name__ == '__main__':
    main()
