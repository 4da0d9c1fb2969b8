"""
Graph tests: recorded avatar states -> teleop bridge -> simulated robot, through ROS.

A replay node publishes HumanoidState messages recorded from a reference motion at 30 Hz
(with faults injected on demand); the bridge (autostarted) retargets and commands the
simulated robot; a recorder keeps every command actually sent and every robot joint state.
Tolerances: after the ramp-in, the robot's hands, feet and head follow the avatar's
retargeted key points within 25 mm on average and 60 mm in 95 % of the samples (pelvis
frame, best lag), and within 10 mm once the avatar holds still (samples right after a
scheduling gap of a loaded test machine are left out, and counted); no command leaves a
joint range or exceeds the velocity or acceleration limit.
"""

import gc
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from simxr_msgs.msg import HumanoidState
from simxr_ros.qos import COMMAND_QOS, STATE_QOS
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library
from simxr_sim.nodes.convert import poses
from simxr_teleop.core.retarget import Retargeter, RobotKinematics
from simxr_teleop.core.safety import Mode
from simxr_teleop.nodes.sim_robot_node import SimRobotNode
from simxr_teleop.nodes.teleop_bridge import TeleopBridge
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

pytestmark = pytest.mark.graph
MOTION = 'procedural:reach:3'
KEY_SITES = ('left_hand', 'right_hand', 'left_foot', 'right_foot', 'head')


@pytest.fixture(autouse=True)
def collect_ros_garbage():
    """Collect the test's rclpy objects now, not in a later forked process (flake8's pool)."""
    yield
    gc.collect()


@pytest.fixture(scope='module')
def track():
    """Return the recorded avatar: a reaching motion at 30 Hz."""
    return build_library([MOTION], 30.0)[MOTION]


def state_msg(track, frame: int, tick: int, fallen: bool = False) -> HumanoidState:
    """Return the HumanoidState of one recorded frame."""
    msg = HumanoidState(tick=tick, fallen=fallen, motion_name=MOTION, motion_frame=frame)
    msg.header.frame_id = 'world'
    msg.body_names = list(smpl.BODY_NAMES)
    msg.body_poses = poses(track.body_pos[frame], track.body_quat[frame])
    return msg


class Replay:
    """Publish the recorded frames at 30 Hz; hold the last; faults on demand."""

    def __init__(self, spinner, track) -> None:
        self.node = spinner.add(Node('replay', context=spinner.executor.context))
        self.track = track
        self.pub = self.node.create_publisher(HumanoidState, 'humanoid_state', STATE_QOS)
        self.frame = 0
        self.tick = 0
        self.running = True
        self.playing = True      # False: keep publishing the current frame (standing still)
        self.fallen = False
        self.nan_next = False
        self.resend = False      # True: re-send the last tick (a lockstep sim left waiting)
        self.frame_offset = 0
        self.published: list[tuple[float, int]] = []
        self.node.create_timer(1.0 / 30.0, self._on_timer)

    def _on_timer(self) -> None:
        if not self.running:
            return
        frame = min(self.frame + self.frame_offset, self.track.num_frames - 1)
        msg = state_msg(self.track, frame, self.tick, self.fallen)
        if self.nan_next:
            msg.body_poses[7].position.z = float('nan')
            self.nan_next = False
        self.pub.publish(msg)
        self.published.append((time.monotonic(), frame))
        if self.resend:
            return
        self.tick += 1
        if self.playing:
            self.frame += 1


class Recorder:
    """Keep every command sent and every robot joint state, with receipt times."""

    def __init__(self, spinner) -> None:
        self.node = spinner.add(Node('recorder', context=spinner.executor.context))
        self.commands: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.trajectories: list[JointTrajectory] = []
        self.robot: list[tuple[float, np.ndarray]] = []
        self.node.create_subscription(JointState, 'robot/joint_command', self._on_command,
                                      COMMAND_QOS)
        self.node.create_subscription(JointTrajectory, 'robot/joint_trajectory',
                                      self.trajectories.append, COMMAND_QOS)
        self.node.create_subscription(JointState, 'robot/joint_states', self._on_robot, 10)
        self.estop_pub = self.node.create_publisher(Bool, 'teleop/estop', COMMAND_QOS)

    def _on_command(self, msg: JointState) -> None:
        self.commands.append((time.monotonic(), np.array(msg.position), np.array(msg.velocity)))

    def _on_robot(self, msg: JointState) -> None:
        self.robot.append((time.monotonic(), np.array(msg.position)))

    def call(self, name: str, wait_for) -> Trigger.Response:
        client = self.node.create_client(Trigger, f'/teleop_bridge/{name}')
        wait_for(client.service_is_ready, message=f'service {name}')
        future = client.call_async(Trigger.Request())
        wait_for(future.done, message=f'answer of {name}')
        return future.result()


def start_graph(spinner, wait_for, track, playing=True, **bridge_params):
    """Start the simulated robot, the bridge (autostart) and the replay; wait for tracking."""
    context = spinner.executor.context
    robot = spinner.add(SimRobotNode(context=context, parameter_overrides=[
        Parameter('initial_pose', value='zero')]))
    params = {'autostart': True, 'safety.ramp_duration': 1.0, 'diagnostics_period': 0.2,
              **bridge_params}
    bridge = spinner.add(TeleopBridge(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))
    recorder = Recorder(spinner)
    replay = Replay(spinner, track)
    replay.playing = playing
    wait_for(lambda: bridge.lifecycle_state() == 'active', message='bridge active')
    return robot, bridge, recorder, replay


def check_commands(bridge, commands) -> None:
    """Every command within the joint ranges, the velocity and the acceleration limits."""
    core = bridge.core
    lower, upper = core.limits.lower, core.limits.upper
    vmax = core.safety.max_velocity
    amax = core.config.safety.max_acceleration
    dt = core.dt
    assert commands, 'no command was sent'
    prev_q, prev_v = None, None
    for _, q, v in commands:
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
        assert np.all(np.abs(v) <= vmax + 1e-9)
        if prev_q is not None:
            assert np.all(np.abs(q - prev_q) <= vmax * dt + 1e-9)
            assert np.all(np.abs(v - prev_v) <= amax * dt + 1e-6)
        prev_q, prev_v = q, v


def key_point_errors(robot_samples, published, frames_q, kin, lag):
    """Per-sample max over KEY_SITES of |robot site - retargeted avatar site| (m, pelvis)."""
    times = np.array([t for t, _ in published])
    errors = []
    for t, q in robot_samples:
        k = np.searchsorted(times, t - lag, side='right') - 1
        if k < 0:
            continue
        robot_sites = kin.sites(q)
        avatar_sites = kin.sites(frames_q[published[k][1]])
        errors.append(max(np.linalg.norm(robot_sites[s] - avatar_sites[s]) for s in KEY_SITES))
    return np.array(errors)


def test_robot_follows_recorded_avatar_within_tolerance(spinner, wait_for, track):
    # The deadman is tested elsewhere; here a loaded machine must not trip it.
    robot, bridge, recorder, replay = start_graph(spinner, wait_for, track, playing=False,
                                                  **{'safety.deadman_timeout': 1.0})
    start_pose = robot.robot.positions.copy()
    wait_for(lambda: bridge.core.safety.mode is Mode.TRACKING, timeout=15,
             message='the ramp-in to end')
    tracking_from = time.monotonic()
    replay.playing = True   # the avatar stood still during the ramp-in; now it moves
    wait_for(lambda: replay.frame >= track.num_frames + 30, timeout=20,
             message='the motion to play and the avatar to hold still for 1 s')
    end = time.monotonic()
    commands = list(recorder.commands)
    check_commands(bridge, commands)
    # Ramp-in from the robot's pose: the first command is next to it, no jump after.
    ramp_v = bridge.core.safety.max_velocity * bridge.config.safety.ramp_velocity_scale
    assert np.all(np.abs(commands[0][1] - start_pose) <= ramp_v * bridge.core.dt + 1e-6)
    # Key points during tracking, against the avatar retargeted offline (best lag).
    desc = bridge.core.desc
    retargeter = Retargeter(desc)
    frames_q = [retargeter.retarget(track.body_pos[f], track.body_quat[f]).joint_positions
                for f in range(track.num_frames)]
    kin = RobotKinematics(desc)
    samples = [(t, q) for t, q in recorder.robot if tracking_from <= t <= end - 1.0]
    # A starved process (a loaded machine) delays commands, and the rate limiter then lags
    # by design: leave out the 0.5 s after any gap of more than 3 command periods.
    times = np.array([t for t, _, _ in commands])
    gaps = times[1:][np.diff(times) > 3 * bridge.core.dt]
    kept = [(t, q) for t, q in samples if not np.any((gaps <= t) & (t <= gaps + 0.5))]
    print(f'{len(gaps)} command gaps > 3 periods; {len(samples) - len(kept)} samples left out')
    samples = kept
    published = list(replay.published)
    results = {lag: key_point_errors(samples, published, frames_q, kin, lag)
               for lag in np.arange(0.0, 0.32, 0.04)}
    lag = min(results, key=lambda k: results[k].mean())
    errors = results[lag]
    print(f'key-point error while tracking: mean {1e3 * errors.mean():.1f} mm, p95 '
          f'{1e3 * np.percentile(errors, 95):.1f} mm, max {1e3 * errors.max():.1f} mm at lag '
          f'{1e3 * lag:.0f} ms over {len(errors)} samples')
    assert len(errors) > 10
    assert errors.mean() < 0.025 and np.percentile(errors, 95) < 0.060
    # Holding still: the robot settles on the avatar's last pose.
    final = kin.sites(recorder.robot[-1][1])
    last = kin.sites(frames_q[-1])
    settled = max(np.linalg.norm(final[s] - last[s]) for s in KEY_SITES)
    print(f'settled key-point error: {1e3 * settled:.1f} mm')
    assert settled < 0.010
    assert bridge.core.stats.states_rejected == 0


def _explained_holds(core) -> int:
    """
    Return the deadman holds, after checking that each has a cause the bridge could see.

    A cause: a good state that ended a period without fresh operator data (the first one,
    the replay paused, a run of NaN states, delivery held up on a loaded machine), or a bridge
    cycle that itself started late (the bridge starved).
    """
    holds = core.safety.counts.get('deadman_hold', 0)
    causes = core.stats.late_states + core.stats.stalled_cycles
    assert holds <= causes, (holds, core.stats.late_states, core.stats.stalled_cycles)
    return holds


def test_estop_and_nan_state(spinner, wait_for, track):
    robot, bridge, recorder, replay = start_graph(spinner, wait_for, track)
    core = bridge.core
    wait_for(lambda: len(recorder.commands) > 10, message='commands')
    # A NaN in the avatar state is rejected; commanding goes on.
    rejected = core.stats.states_rejected

    def nan_rejected() -> bool:
        if core.stats.states_rejected > rejected:
            return True
        # Arm (again): a state can be overwritten unread in a busy bridge's keep-last queue.
        replay.nan_next = True
        return False
    wait_for(nan_rejected, message='the NaN rejection')
    sent = len(recorder.commands)
    wait_for(lambda: len(recorder.commands) > sent + 10, message='commands after the NaN')
    assert core.safety.counts['rejected_input'] >= 1
    # E-stop by the topic: nothing is sent after it, even on 'false', until cleared.
    recorder.estop_pub.publish(Bool(data=True))
    wait_for(lambda: core.safety.estopped, message='e-stop latched')
    sent_at_estop = core.stats.commands_sent
    wait_for(lambda: len(recorder.commands) == sent_at_estop, message='in-flight commands')
    recorder.estop_pub.publish(Bool(data=False))
    cycles = core.stats.cycles
    wait_for(lambda: core.stats.cycles > cycles + 25, message='25 cycles under e-stop')
    assert core.stats.commands_sent == sent_at_estop
    assert len(recorder.commands) == sent_at_estop
    # The service also presses it; clearing resumes with a ramp from the robot's pose.
    assert recorder.call('estop', wait_for).success
    answer = recorder.call('clear_estop', wait_for)
    assert answer.success and not core.safety.estopped
    wait_for(lambda: len(recorder.commands) > sent_at_estop + 10, message='commands resumed')
    resumed = recorder.commands[sent_at_estop:]
    # Two ramp-ins (activation, the clear), plus one after each deadman hold a loaded machine
    # may cause; a hold needs a cause: a pause in the replay's states or a stalled bridge.
    assert core.safety.counts['estop'] == 1
    assert 0 <= core.safety.counts['ramp_in'] - 2 <= _explained_holds(core)
    check_commands(bridge, recorder.commands[:sent_at_estop])
    check_commands(bridge, resumed)
    assert recorder.call('clear_estop', wait_for).success is False   # nothing to clear


def test_diagnostics_name_the_estop_first_while_the_avatar_is_down(spinner, wait_for, track):
    # A name of its own: /diagnostics is shared with the robot (and any bridge in the domain).
    name = 'teleop_bridge_diagnostics_test'
    context = spinner.executor.context
    spinner.add(SimRobotNode(context=context))
    bridge = spinner.add(TeleopBridge(
        context=context, cli_args=['--ros-args', '-r', f'__node:={name}'],
        parameter_overrides=[Parameter('autostart', value=True),
                             Parameter('diagnostics_period', value=0.2)]))
    recorder = Recorder(spinner)
    replay = Replay(spinner, track)
    diagnostics: list[DiagnosticStatus] = []

    def keep(msg: DiagnosticArray) -> None:
        diagnostics.extend(s for s in msg.status if s.name == f'{name}: teleop bridge')
    recorder.node.create_subscription(DiagnosticArray, '/diagnostics', keep, 10)
    wait_for(lambda: bridge.lifecycle_state() == 'active', message='bridge active')
    wait_for(lambda: recorder.estop_pub.get_subscription_count() > 0, message='estop topic')
    recorder.estop_pub.publish(Bool(data=True))
    wait_for(lambda: bridge.core.safety.estopped, message='e-stop latched')
    replay.fallen = True   # the avatar falls during the e-stop: a later, milder reason

    def after_fall() -> list[DiagnosticStatus]:   # published once the fall was counted
        return [d for d in diagnostics
                if {v.key: v.value for v in d.values}['interventions.avatar_fall'] != '0']
    wait_for(lambda: len(after_fall()) >= 3, message='diagnostics after the fall')
    for status in after_fall():   # the event's own message and the periodic ones
        assert status.level == DiagnosticStatus.ERROR
        assert status.message.startswith('estop: e-stop: pressed on teleop/estop'), \
            status.message
        assert 'fall' in status.message, status.message   # still named, after the e-stop
        values = {v.key: v.value for v in status.values}
        assert values['reasons_in_force'].startswith('e-stop:')
        assert 'fall' in values['last_reason']   # the latest event, which used to lead


def test_avatar_fall_and_deadman(spinner, wait_for, track):
    robot, bridge, recorder, replay = start_graph(spinner, wait_for, track,
                                                  **{'safety.safe_pose_after': 1.0,
                                                     'safety.deadman_timeout': 0.5})
    core = bridge.core
    wait_for(lambda: core.safety.mode is Mode.TRACKING, timeout=15, message='tracking')
    # The avatar falls and keeps moving: the robot holds instead of following.
    replay.fallen = True
    wait_for(lambda: core.safety.mode is Mode.HOLD, message='hold on the fall')
    wait_for(lambda: np.all(recorder.commands[-1][2] == 0), message='the robot stopped')
    held = len(recorder.commands)
    replay.frame_offset = 40   # the fallen avatar's pose jumps
    cycles = core.stats.cycles
    wait_for(lambda: core.stats.cycles > cycles + 25, message='25 cycles while fallen')
    after = recorder.commands[held - 1:]
    assert len(after) > 20
    assert all(np.array_equal(q, after[0][1]) for _, q, _ in after)
    assert np.max(np.abs(core.target - after[0][1])) > 0.05   # the target did move
    assert core.safety.counts['avatar_fall'] == 1
    # The avatar stands again: ramp back in.
    replay.fallen = False
    wait_for(lambda: core.safety.mode is Mode.TRACKING, timeout=15, message='recovery')
    # Operator data stops: hold (the last command, stopped), then the safe pose.
    replay.running = False
    holds = core.safety.counts['deadman_hold']   # > 0 only if a loaded machine starved us
    wait_for(lambda: core.safety.mode is Mode.HOLD, message='deadman hold')
    assert core.safety.counts['deadman_hold'] == holds + 1
    wait_for(lambda: core.safety.mode is Mode.SAFE_POSE, timeout=5, message='safe pose')
    safe = core.safety.safe_pose
    wait_for(lambda: np.allclose(recorder.commands[-1][1], safe, atol=1e-6), timeout=20,
             message='the safe pose reached')
    check_commands(bridge, recorder.commands)


def test_a_resent_state_is_no_fresh_data(spinner, wait_for, track):
    robot, bridge, recorder, replay = start_graph(spinner, wait_for, track,
                                                  **{'safety.safe_pose_after': 1.0})
    safety = bridge.core.safety
    wait_for(lambda: safety.mode is Mode.TRACKING, timeout=15, message='tracking')
    ramps = safety.counts['ramp_in']
    # The avatar's loop stalls and its last state comes again and again: hold, then the safe
    # pose, instead of a ramp-in at every re-send.
    replay.resend = True
    wait_for(lambda: safety.mode is Mode.SAFE_POSE, timeout=10, message='safe pose')
    resent = len(replay.published)
    wait_for(lambda: len(replay.published) > resent + 15, message='15 more re-sends')
    assert safety.mode is Mode.SAFE_POSE and safety.counts['ramp_in'] == ramps
    # New ticks again: one ramp-in back to tracking.
    replay.resend = False
    wait_for(lambda: safety.mode is Mode.TRACKING, timeout=15, message='tracking again')
    assert safety.counts['ramp_in'] == ramps + 1


def test_lifecycle_and_dry_run(spinner, wait_for, track):
    context = spinner.executor.context
    bridge = spinner.add(TeleopBridge(context=context, parameter_overrides=[
        Parameter('safety.dry_run', value=True), Parameter('diagnostics_period', value=0.2)]))
    recorder = Recorder(spinner)
    replay = Replay(spinner, track)
    assert bridge.lifecycle_state() == 'unconfigured'
    bridge.trigger_configure()
    assert bridge.lifecycle_state() == 'inactive'
    # No robot joint state yet: activation refuses (no ramp-in start).
    bridge.trigger_activate()
    assert bridge.lifecycle_state() == 'inactive'
    robot = spinner.add(SimRobotNode(context=context))
    wait_for(lambda: bridge.core.robot_pose is not None, message='robot joint states')
    bridge.trigger_activate()
    assert bridge.lifecycle_state() == 'active'
    wait_for(lambda: bridge.core.safety.counts['dry_run'] > 25, message='dry-run cycles')
    assert bridge.core.stats.commands_sent == 0 and not recorder.commands
    assert robot.robot.trajectories == 0
    assert bridge.core.stats.latency_ms   # computed all the same
    bridge.trigger_deactivate()
    assert bridge.lifecycle_state() == 'inactive'
    bridge.trigger_cleanup()
    assert bridge.lifecycle_state() == 'unconfigured' and bridge.core is None
    assert replay.tick > 0
