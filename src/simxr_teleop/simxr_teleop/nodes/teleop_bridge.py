"""
The teleop bridge: a lifecycle (managed) node that streams the retargeted avatar to a robot.

It commands only while active. Subscribes ``humanoid_state`` (simxr_msgs/HumanoidState),
``robot/joint_states`` (sensor_msgs/JointState, the robot's measured pose: the ramp-in start),
``teleop/estop`` (std_msgs/Bool: true latches the e-stop) and, with ``require_headset``,
``headset_observation`` (simxr_msgs/HeadsetObservation, for the deadman). Publishes at
``rate_hz`` ``robot/joint_trajectory`` (trajectory_msgs/JointTrajectory, the topic of a
joint_trajectory_controller; remap it to ``/<controller>/joint_trajectory``),
``robot/joint_command`` (sensor_msgs/JointState), ``robot/base_pose`` (geometry_msgs/
PoseStamped, the IK base pose) and ``/diagnostics``. Services ``~/estop`` and
``~/clear_estop`` (std_srvs/Trigger): the only way to clear the e-stop. With ``autostart``
the node configures and activates itself (once the robot's joint states arrive). A state of
the tick just taken (a lockstep sim re-sends a state no one answered) is not fresh operator
data: a stalled avatar holds, then goes to the safe pose, instead of flipping between hold
and ramp-in at every re-send.
"""

import time
from typing import Optional

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from simxr_msgs.msg import HeadsetObservation, HumanoidState
from simxr_ros import diagnostics
from simxr_ros.core.guard import CallbackGuard
from simxr_ros.params import declare_config, declare_value
from simxr_ros.qos import COMMAND_QOS, STATE_QOS
from simxr_ros.runtime import spin_node
from simxr_teleop.core.bridge import BridgeConfig, TeleopCore
from simxr_teleop.core.safety import CONTINUOUS, Mode, Reason
from simxr_teleop.errors import TeleopError
from simxr_teleop.nodes import convert
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

_ERROR_REASONS = (Reason.ESTOP, Reason.AVATAR_FALL)


class TeleopBridge(LifecycleNode):
    """Retarget the avatar and command the robot, through the safety layer."""

    def __init__(self, **kwargs) -> None:
        super().__init__('teleop_bridge', **kwargs)
        self.config = declare_config(self, BridgeConfig)
        self.autostart = declare_value(self, 'autostart', False)
        self.frame_id = declare_value(self, 'frame_id', 'world')
        self.diagnostics_period = declare_value(self, 'diagnostics_period', 1.0)
        self.core: Optional[TeleopCore] = None
        self._last_tick: Optional[int] = None
        self.guard = CallbackGuard(self.get_logger())
        self._entities: list = []
        self._timers: list = []
        self.diagnostics = diagnostics.DiagnosticsPublisher(self)
        self._autostart_timer = None
        if self.autostart:
            # Configure now; activate from a timer once the robot's joint states arrive.
            self.trigger_configure()
            self._autostart_timer = self.create_timer(0.1, self.guard(self._autostart_step))

    @property
    def callback_errors(self) -> int:
        """Exceptions caught in callbacks (on /diagnostics)."""
        return self.guard.errors

    def destroy_node(self) -> None:
        """Destroy the node, and its lifecycle state machine now (rclpy leaves it to the GC)."""
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    def lifecycle_state(self) -> str:
        """Label of the current lifecycle state ('unconfigured', 'inactive', 'active', ...)."""
        return self._state_machine.current_state[1]

    def _autostart_step(self) -> None:
        state = self.lifecycle_state()
        if state == 'unconfigured':
            self.trigger_configure()
        elif state == 'inactive' and self.core is not None:
            if self.core.robot_pose is None:
                self.get_logger().info('autostart: waiting for the robot joint states',
                                       throttle_duration_sec=2.0)
                return
            self.trigger_activate()
        if self.lifecycle_state() in ('active', 'finalized') and self._autostart_timer:
            self._autostart_timer.cancel()

    # --- lifecycle transitions --------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the robot, build the core, create the topics, services and timers."""
        try:
            self.core = TeleopCore(self.config)
        except TeleopError as exc:
            self.get_logger().error(f'cannot configure: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.traj_pub = self.create_lifecycle_publisher(JointTrajectory,
                                                        'robot/joint_trajectory', COMMAND_QOS)
        self.command_pub = self.create_lifecycle_publisher(JointState, 'robot/joint_command',
                                                           COMMAND_QOS)
        self.base_pub = self.create_lifecycle_publisher(PoseStamped, 'robot/base_pose',
                                                        COMMAND_QOS)
        self._entities = [
            self.create_subscription(HumanoidState, 'humanoid_state',
                                     self.guard(self._on_state), STATE_QOS),
            self.create_subscription(JointState, 'robot/joint_states',
                                     self.guard(self._on_robot_state), 10),
            self.create_subscription(Bool, 'teleop/estop', self.guard(self._on_estop_topic),
                                     COMMAND_QOS),
            self.create_service(Trigger, '~/estop', self.guard.service(self._on_estop_srv)),
            self.create_service(Trigger, '~/clear_estop',
                                self.guard.service(self._on_clear_srv)),
        ]
        if self.config.require_headset:
            self._entities.append(self.create_subscription(
                HeadsetObservation, 'headset_observation', self.guard(self._on_headset), 10))
        self._timers = [self.create_timer(self.core.dt, self.guard(self._on_cycle)),
                        self.create_timer(self.diagnostics_period,
                                          self.guard(self._publish_diagnostics))]
        desc = self.core.desc
        self.get_logger().info(
            f'configured for {desc.name} ({len(self.core.joint_names)} joints, specs from '
            f'{desc.source}) at {self.config.rate_hz:g} Hz'
            f'{"; DRY RUN: nothing is sent" if self.config.safety.dry_run else ""}')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start commanding with a ramp from the robot's measured pose."""
        try:
            self.core.activate(time.monotonic())
        except TeleopError as exc:
            self.get_logger().error(f'cannot activate: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._report(self.core.safety.take_events())
        self.get_logger().info('active: commanding the robot')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop commanding (the robot's controller holds its last goal)."""
        self.core.deactivate()
        self.get_logger().info('inactive: no more commands')
        return super().on_deactivate(state)

    def _teardown(self) -> None:
        for timer in self._timers:
            self.destroy_timer(timer)
        for entity in self._entities:
            if hasattr(entity, 'srv_name'):
                self.destroy_service(entity)
            else:
                self.destroy_subscription(entity)
        for pub in ('traj_pub', 'command_pub', 'base_pub'):
            if hasattr(self, pub):
                self.destroy_lifecycle_publisher(getattr(self, pub))
                delattr(self, pub)
        self._timers, self._entities = [], []
        self.core = None

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything on_configure created."""
        self._teardown()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop and release everything."""
        if self.core is not None:
            self.core.deactivate()
            self._teardown()
        return TransitionCallbackReturn.SUCCESS

    # --- inputs -----------------------------------------------------------------------------
    def _on_state(self, msg: HumanoidState) -> None:
        if self.core is None or msg.tick == self._last_tick:
            return   # not configured, or a re-sent state: nothing new from the operator
        self._last_tick = msg.tick
        now = time.monotonic()
        pos, quat = convert.avatar_arrays(msg)
        why = self.core.on_avatar(now, pos, quat, bool(msg.fallen))
        if why is not None:
            self.get_logger().warning(f'rejected avatar state tick {msg.tick}: {why}',
                                      throttle_duration_sec=1.0)
        self._report(self.core.safety.take_events())

    def _on_headset(self, msg: HeadsetObservation) -> None:
        if self.core is not None:
            self.core.on_headset(time.monotonic())

    def _on_robot_state(self, msg: JointState) -> None:
        if self.core is not None and not self.core.on_robot_state(msg.name, msg.position):
            self.get_logger().warning('robot joint state lacks driven joints or holds NaN',
                                      throttle_duration_sec=5.0)

    def _on_estop_topic(self, msg: Bool) -> None:
        if msg.data:
            self.core.safety.press_estop('pressed on teleop/estop')
            self._flush_events()
        else:
            self.get_logger().info('teleop/estop false ignored: the e-stop is cleared only by '
                                   'the ~/clear_estop service', throttle_duration_sec=5.0)

    def _on_estop_srv(self, request: Trigger.Request, response: Trigger.Response):
        self.core.safety.press_estop('pressed on the ~/estop service')
        self._flush_events()
        response.success, response.message = True, 'e-stop latched'
        return response

    def _on_clear_srv(self, request: Trigger.Request, response: Trigger.Response):
        cleared = self.core.safety.clear_estop(time.monotonic(), self.core.robot_pose)
        response.success = cleared
        response.message = 'e-stop cleared; ramping in' if cleared else 'e-stop was not set'
        if cleared:
            self.get_logger().warning('e-stop cleared by ~/clear_estop')
        self._flush_events()
        return response

    # --- the command cycle ------------------------------------------------------------------
    def _flush_events(self) -> None:
        self._report(self.core.safety.take_events())

    def _report(self, events) -> None:
        for reason, message in events:
            if reason in _ERROR_REASONS:
                self.get_logger().error(f'intervention {reason.value}: {message}')
            else:
                self.get_logger().warning(f'intervention {reason.value}: {message}')
        if events:
            self._publish_diagnostics()

    def _on_cycle(self) -> None:
        core = self.core
        if core is None or self.lifecycle_state() != 'active':
            return
        command = core.cycle(time.monotonic())
        self._report(command.events)
        for reason in command.clamped:
            if reason in CONTINUOUS:
                self.get_logger().info(f'intervention {reason.value} (counted per cycle)',
                                       throttle_duration_sec=5.0)
        if core.config.safety.dry_run and command.mode is not Mode.ESTOP:
            self.get_logger().info(
                f'dry run: would send {command.mode.value} command, max |v| '
                f'{np.max(np.abs(command.velocities)):.3f} rad/s', throttle_duration_sec=2.0)
        if not command.send:
            return
        stamp = self.get_clock().now().to_msg()
        self.traj_pub.publish(convert.trajectory_msg(
            core.joint_names, command.positions, command.velocities, core.point_time))
        self.command_pub.publish(convert.joint_command_msg(
            core.joint_names, command.positions, command.velocities, stamp))
        if core.last_result is not None:
            self.base_pub.publish(convert.pose_stamped(
                core.last_result.base_pos, core.last_result.base_quat, stamp, self.frame_id))

    def _publish_diagnostics(self) -> None:
        core = self.core
        if core is None:
            return
        safety, stats = core.safety, core.stats
        mode = safety.mode
        level = diagnostics.OK
        if mode in (Mode.ESTOP,) or safety.avatar_down:
            level = diagnostics.ERROR
        elif mode in (Mode.HOLD, Mode.SAFE_POSE, Mode.RAMP_IN) or stats.states_rejected:
            level = diagnostics.WARN

        def stat(values, fn):
            return f'{fn(values):.3f}' if values else 'n/a'

        values = {'lifecycle': self.lifecycle_state(), 'mode': mode.value,
                  'robot': core.desc.name, 'dry_run': core.config.safety.dry_run,
                  'estop_latched': safety.estopped, 'states': stats.states,
                  'states_rejected': stats.states_rejected, 'cycles': stats.cycles,
                  'commands_sent': stats.commands_sent, 'stalled_cycles': stats.stalled_cycles,
                  'late_states': stats.late_states,
                  'retarget_ms_median': stat(stats.retarget_ms, np.median),
                  'retarget_ms_max': stat(stats.retarget_ms, np.max),
                  'latency_ms_median': stat(stats.latency_ms, np.median),
                  'latency_ms_max': stat(stats.latency_ms, np.max),
                  'key_point_error_mm_median': stat(stats.key_point_mm, np.median),
                  'callback_errors': self.callback_errors, 'last_reason': safety.last_reason}
        for reason in Reason:
            values[f'interventions.{reason.value}'] = safety.counts.get(reason.value, 0)
        # The most severe reason in force comes first: an e-stop is not hidden by a later fall.
        in_force = [message for _, message in safety.reasons_in_force()]
        values['reasons_in_force'] = ' | '.join(in_force)
        why = '; '.join(in_force) or safety.last_reason
        self.diagnostics.publish(diagnostics.status(
            f'{self.get_name()}: teleop bridge', core.desc.name, level,
            f'{mode.value}' + (f': {why}' if level != diagnostics.OK else ''), values))


def main(args=None) -> None:
    """Run the bridge until SIGINT/SIGTERM."""
    spin_node(TeleopBridge, 'teleop_bridge', args, startup_errors=(TeleopError,))


if __name__ == '__main__':
    main()
