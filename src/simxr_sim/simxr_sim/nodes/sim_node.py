"""
The simulation node: the physics-simulated humanoid avatar.

Subscribes ``pd_target`` (simxr_msgs/PDTarget); publishes ``humanoid_state``
(simxr_msgs/HumanoidState), ``reference_pose`` (simxr_msgs/ReferencePose), ``/joint_states``,
``/tf`` and ``/tf_static``, ``avatar_markers`` (MarkerArray), ``/clock`` (when
``publish_clock``) and ``/diagnostics`` at 1 Hz. Services ``~/reset``, ``~/step`` and
``~/set_paused``. The physics and the episode logic live in ``simxr_sim.core.sim_loop``.

In real time /diagnostics also says how old each command's input is (now minus the
PDTarget's stamp, which a sensor-driven policy sets to its input's sensor stamp; p50/p99
over the last ``latency_window`` inputs): when the command is applied
(``command_input_age_ms.applied``) and when the physics first steps with it
(``command_input_age_ms.stepped``), counted once per input (``command_inputs_applied``).
"""

from dataclasses import dataclass
import time

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from simxr_msgs.msg import HumanoidState, PDTarget, ReferencePose
from simxr_msgs.srv import ResetEpisode, SetPaused, StepSim
from simxr_ros import diagnostics
from simxr_ros.core.guard import CallbackGuard
from simxr_ros.core.latency import LatencyStats
from simxr_ros.params import declare_config
from simxr_ros.qos import COMMAND_QOS, STATE_HISTORY_QOS, STATE_QOS
from simxr_ros.runtime import spin_node
from simxr_ros.stamps import seconds_msg, stamp_ns
from simxr_ros.tf import TransformBroadcaster
from simxr_sim.core.humanoid.accessors import HumanoidStateArrays
from simxr_sim.core.reference import build_library
from simxr_sim.core.sim_loop import Mode, RealTimeFactor, SimLoop, SimLoopConfig
from simxr_sim.core.task import FallConfig
from simxr_sim.errors import SimError
from simxr_sim.nodes import convert
from visualization_msgs.msg import MarkerArray

#: The node's own fall default: falling down, not straying from the reference.
NODE_LOOP_DEFAULTS = SimLoopConfig(fall=FallConfig(max_reference_distance=None))


@dataclass(frozen=True)
class SimNodeConfig:
    """
    Settings of the sim node around its loop (parameters of the same names).

    Fields:
        frame_id: the world frame of states, poses, /tf and markers.
        publish_clock: publish /clock with the simulated time and stamp with it.
        publish_markers: publish the avatar as a stick figure on ``avatar_markers``.
        publish_tf: publish the bodies on /tf and the hinges on /joint_states (for RViz-style
            viewers; nothing in the project reads them: an evaluation graph turns them off,
            about a fifth of the node's CPU per tick).
        lockstep_resend_s: lockstep: re-send the state when no command answered it for this
            long (s), so that a policy that joined late or lost a message resumes the loop
            instead of deadlocking; <= 0: never.
        motions: motion specs of the reference library (the README's motion specs).
        lockstep_max_rate_hz: lockstep: tick at most this often (Hz). The tick an answer
            releases waits out the rest of the period, so the avatar plays in real time
            (30) while its policy keeps up and slower, never on a late command, when it
            does not (a loaded CPU); 0: as fast as the answers come.
        latency_window: real time: inputs over which the command input ages are reported.

    Where the headset sits on the head is the rig's (``head_offset`` of the rig YAML): the
    student node, which knows the rig, publishes that mount on /tf_static.

    """

    frame_id: str = 'world'
    publish_clock: bool = True
    publish_markers: bool = True
    publish_tf: bool = True
    lockstep_resend_s: float = 0.5
    motions: tuple[str, ...] = ('procedural:walk',)
    lockstep_max_rate_hz: float = 0.0
    latency_window: int = 600


class SimNode(Node):
    """Runs the humanoid in lockstep with its commands, or in real time on a timer."""

    def __init__(self, **kwargs) -> None:
        super().__init__('sim_node', **kwargs)
        self.node_config = declare_config(self, SimNodeConfig)
        self.config = declare_config(self, SimLoopConfig, defaults=NODE_LOOP_DEFAULTS)
        humanoid = self.config.humanoid
        library = build_library(list(self.node_config.motions), humanoid.control_rate_hz,
                                humanoid.height_scale)
        self.loop = SimLoop(self.config, library)
        self.paused = False
        self.guard = CallbackGuard(self.get_logger())

        # Every state kept a while: an evaluation node discovered late misses none.
        self.state_pub = self.create_publisher(HumanoidState, 'humanoid_state',
                                               STATE_HISTORY_QOS)
        self.reference_pub = self.create_publisher(ReferencePose, 'reference_pose', STATE_QOS)
        self.joint_pub = self.create_publisher(JointState, '/joint_states', 10)
        self.marker_pub = self.create_publisher(MarkerArray, 'avatar_markers', 1)
        # Only a sim that publishes its clock offers /clock: a node with use_sim_time must not
        # find a silent publisher there.
        self.clock_pub = (self.create_publisher(Clock, '/clock', 10)
                          if self.node_config.publish_clock else None)
        self.diagnostics = diagnostics.DiagnosticsPublisher(self)
        self.tf = TransformBroadcaster(self)

        self.create_subscription(PDTarget, 'pd_target', self.guard(self._on_target),
                                 COMMAND_QOS)
        for name, srv, handler in (('~/reset', ResetEpisode, self._on_reset),
                                   ('~/step', StepSim, self._on_step),
                                   ('~/set_paused', SetPaused, self._on_set_paused)):
            self.create_service(srv, name, self.guard.service(handler, refusals=(SimError,)))
        resend_s = self.node_config.lockstep_resend_s
        if self.loop.mode is Mode.REALTIME:
            self.create_timer(humanoid.control_dt, self.guard(self._on_timer))
        elif resend_s > 0:
            self.create_timer(min(0.1, resend_s), self.guard(self._on_resend))
        self._last_publish = time.monotonic()
        self._last_tick_s = time.monotonic()
        self._pace_timer = None   # lockstep_max_rate_hz: the tick waiting out its period
        self._last_state = None
        self._rtf = RealTimeFactor(time.monotonic())
        self.command_latency = LatencyStats(('applied', 'stepped'),
                                            self.node_config.latency_window)
        self.command_inputs = 0
        self._last_input = self._unstepped_input = None
        self.create_timer(1.0, self.guard(self._publish_diagnostics))
        self._publish(self.loop.physics.read_state())
        self.get_logger().info(
            f'{self.loop.mode.value} sim of the SMPL humanoid at '
            f'{humanoid.control_rate_hz:g} Hz ({humanoid.substeps} substeps); motions: '
            f'{", ".join(library.names)}')

    @property
    def callback_errors(self) -> int:
        """Exceptions caught in callbacks (on /diagnostics)."""
        return self.guard.errors

    def reset_episode(self, motion_name: str = '', frame: int = 0,
                      paused: bool = False) -> None:
        """Start an episode at ``frame`` of ``motion_name`` ('' : the current one); publish it."""
        with self.guard.lock:
            self._cancel_pace()   # the answer it waited on was the old episode's
            state = self.loop.reset(motion_name, frame)
            self.paused = paused
            self._publish(state)

    # --- commands and ticks -----------------------------------------------------------------
    def _on_target(self, msg: PDTarget) -> None:
        reason = self.loop.command(msg.targets, msg.tick, msg.joint_names)
        if reason is not None:
            self.get_logger().warning(f'rejected PD target from {msg.policy!r}: {reason}',
                                      throttle_duration_sec=1.0)
            return
        if self.loop.mode is Mode.LOCKSTEP and not self.paused:
            self._tick_when_due()
        elif self.loop.mode is Mode.REALTIME:
            self._note_input(stamp_ns(msg.header.stamp))

    def _note_input(self, stamp: int) -> None:
        """Real time: the age of a command's input when applied, once per input."""
        if stamp == self._last_input:
            return
        self._last_input = self._unstepped_input = stamp
        self.command_inputs += 1
        self.command_latency.add('applied', (time.time_ns() - stamp) * 1e-9)

    def _on_resend(self) -> None:
        idle = time.monotonic() - self._last_publish
        if not self.paused and self._last_state is not None and \
                idle > self.node_config.lockstep_resend_s:
            self.loop.stats.state_resends += 1
            self._publish(self._last_state)

    def _on_timer(self) -> None:
        if not self.paused:
            if self._unstepped_input is not None:
                self.command_latency.add('stepped', (time.time_ns() - self._unstepped_input)
                                         * 1e-9)
                self._unstepped_input = None
            self._tick()

    def _tick_when_due(self) -> None:
        """Lockstep: tick now, or once the period of ``lockstep_max_rate_hz`` has passed."""
        rate = self.node_config.lockstep_max_rate_hz
        wait = self._last_tick_s + 1.0 / rate - time.monotonic() if rate > 0 else 0.0
        if wait <= 0:
            self._tick()
        elif self._pace_timer is None:
            self._pace_timer = self.create_timer(wait, self.guard(self._on_pace))

    def _on_pace(self) -> None:
        self._cancel_pace()
        if not self.paused:
            self._tick()

    def _cancel_pace(self) -> None:
        if self._pace_timer is not None:
            self.destroy_timer(self._pace_timer)
            self._pace_timer = None

    def _tick(self) -> None:
        self._last_tick_s = time.monotonic()
        state = self.loop.step()
        if self.loop.diverged:
            self.get_logger().error('physics diverged; the episode was reset to the reference')
        self._publish(state)

    # --- services ---------------------------------------------------------------------------
    def _on_reset(self, request: ResetEpisode.Request, response: ResetEpisode.Response):
        self.reset_episode(request.motion_name, int(request.frame), bool(request.paused))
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
        if self.node_config.publish_clock:
            return seconds_msg(self.loop.elapsed)
        return self.get_clock().now().to_msg()

    def _publish(self, state: HumanoidStateArrays) -> None:
        self._last_publish, self._last_state = time.monotonic(), state
        stamp = self._stamp()
        loop, track = self.loop, self.loop.track
        frame_id = self.node_config.frame_id
        frame = loop.reference_frame
        if self.node_config.publish_clock:
            self.clock_pub.publish(Clock(clock=stamp))
        self.state_pub.publish(convert.humanoid_state_bytes(
            state, stamp=stamp, frame_id=frame_id, tick=loop.tick,
            sim_time=loop.physics.time, fallen=loop.fallen, diverged=loop.diverged,
            motion_name=track.name, motion_frame=frame))
        self.reference_pub.publish(convert.reference_pose_bytes(
            stamp=stamp, frame_id=frame_id, motion_name=track.name, frame=frame,
            body_pos=track.body_pos[frame], body_quat=track.body_quat[frame],
            lin_vel=track.body_lin_vel[frame], ang_vel=track.body_ang_vel[frame]))
        if self.node_config.publish_tf:
            self.joint_pub.publish(convert.joint_state_msg(state, stamp))
            self.tf.send(convert.body_transforms(state, stamp, frame_id))
        if self.node_config.publish_markers:
            self.marker_pub.publish(convert.avatar_markers(state, stamp, frame_id, loop.fallen))

    def _publish_diagnostics(self) -> None:
        stats = self.loop.stats
        rtf = self._rtf.read(time.monotonic(), self.loop.elapsed)
        ok = stats.healthy and not self.guard.errors
        values = {
            'mode': self.loop.mode.value, 'paused': self.paused, 'tick': self.loop.tick,
            'ticks_total': stats.ticks, 'real_time_factor': f'{rtf:.3f}',
            'commands_applied': stats.commands_applied,
            'commands_rejected': stats.commands_rejected,
            'commands_duplicate': stats.commands_duplicate,
            'state_resends': stats.state_resends, 'late_ticks': stats.late_ticks,
            'resets': stats.resets, 'falls': stats.falls, 'divergences': stats.divergences,
            'callback_errors': self.guard.errors, 'last_rejection': stats.last_rejection,
            'motion': self.loop.track.name,
        }
        if self.loop.mode is Mode.REALTIME:
            values['command_inputs_applied'] = self.command_inputs
            for stage, (p50, p99, _) in self.command_latency.summary().items():
                values[f'command_input_age_ms.{stage}.p50'] = f'{p50:.3f}'
                values[f'command_input_age_ms.{stage}.p99'] = f'{p99:.3f}'
        self.diagnostics.publish(diagnostics.status(
            f'{self.get_name()}: humanoid simulation', 'simxr_sim',
            diagnostics.OK if ok else diagnostics.WARN,
            'running' if ok else 'running with rejected commands or divergences', values))


def main(args=None) -> None:
    """Run the sim node until SIGINT/SIGTERM."""
    spin_node(SimNode, 'sim_node', args, startup_errors=(SimError,))


if __name__ == '__main__':
    main()
