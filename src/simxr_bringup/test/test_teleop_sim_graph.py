"""
The teleop_sim graph with its default driver: the shipped imitator on a shipped real clip.

The avatar must stay up through the whole clip and the hold of its last frame, and the
bridge's safety layer must ramp in once and then track: its intervention counters (every
hold and every ramp-in is one) do not move after tracking starts, and the simulated robot
follows. The PD-only avatar, by contrast, falls every 1-2 s and the bridge flips between
hold and ramp-in each time.
"""

import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from simxr_bringup.core.clips import resolve_clip
from simxr_bringup.graph import Graph
from simxr_msgs.msg import HumanoidState
from simxr_ros.qos import STATE_HISTORY_QOS
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library

pytestmark = pytest.mark.graph
CLIP = 'dataset-2_raise-up-both-hands_elderly_022'   # the graph's default motion
HELD_TICKS = 45                                       # 1.5 s on its last frame
COUNTERS = ('ramp_in', 'avatar_fall', 'deadman_hold', 'deadman_safe_pose', 'estop')
#: A gap between avatar states longer than this (s) is a deadman hold the bridge must make
#: (its deadman_timeout is 0.25 s; a little less here, for the probe's own latency).
DATA_GAP_S = 0.2


class Probe:
    """Every avatar state, the robot's joint states and the bridge's latest diagnostics."""

    def __init__(self, spinner) -> None:
        self.node = spinner.add(Node('teleop_probe', context=spinner.executor.context))
        self.states: list[tuple[int, bool, float]] = []
        self.arrivals: list[float] = []
        self.robot: list[list[float]] = []
        self.bridge: dict[str, str] = {}
        self.bridge_updates = 0
        head = smpl.body_index(smpl.HEAD_BODY)

        def on_state(m: HumanoidState) -> None:
            self.states.append((m.tick, m.fallen, m.body_poses[head].position.z))
            self.arrivals.append(time.monotonic())
        self.node.create_subscription(HumanoidState, 'humanoid_state', on_state,
                                      STATE_HISTORY_QOS)
        self.node.create_subscription(JointState, 'robot/joint_states',
                                      lambda m: self.robot.append(list(m.position)), 10)
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, 50)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith('teleop bridge'):
                self.bridge = {kv.key: kv.value for kv in status.values}
                self.bridge_updates += 1

    def counters(self) -> dict[str, int]:
        """Return the hold and ramp-in counters and the stalls of the latest diagnostics."""
        return {**{c: int(self.bridge.get(f'interventions.{c}', 0)) for c in COUNTERS},
                'stalled_cycles': int(self.bridge.get('stalled_cycles', 0))}


def test_the_imitator_avatar_stays_up_and_the_robot_tracks_without_flipping(
        spinner, wait_for):
    clip_frames = _clip_frames()
    probe = Probe(spinner)
    with Graph('teleop_sim', output=None) as graph:
        wait_for(lambda: probe.bridge.get('mode') == 'tracking' or not graph.running,
                 timeout=240, message='the bridge tracking the avatar')
        assert graph.running, graph.exits
        tracking = probe.counters()
        tracked_from = len(probe.arrivals)
        wait_for(lambda: len(probe.states) and probe.states[-1][0] >= clip_frames + HELD_TICKS
                 or not graph.running, timeout=240, message='the clip played and held')
        # What the clip and its hold produced, up to the first state past the hold: on a
        # loaded machine this test's polling can lag the lockstep graph by seconds, and the
        # states after the hold (the avatar holding on, or falling and reset to tick 0) are
        # not what is judged.
        played = _through_hold(probe.states, clip_frames + HELD_TICKS)
        seen = probe.bridge_updates
        wait_for(lambda: probe.bridge_updates > seen + 1, timeout=30,
                 message='the bridge diagnostics after the clip')
        final = probe.counters()
        assert graph.running, graph.exits
    assert played[-1][0] >= clip_frames + HELD_TICKS, played[-1]
    fallen = [tick for tick, is_fallen, _ in played if is_fallen]
    assert not fallen, f'the avatar was fallen at ticks {fallen[:5]}... of {len(played)}'
    low_tick, _, low_head = min(played, key=lambda s: s[2])
    assert low_head > 1.2, f'the head fell to {low_head:.2f} m at tick {low_tick}'
    # One ramp-in (activation, maybe after a start-up hold), then no hold and no ramp-in but
    # the deadman's own: on a loaded machine the avatar's states can pause longer than the
    # deadman timeout, or the bridge itself be starved (its stalled cycles), and holding then
    # is the bridge's job; a flip without such a gap or stall is not.
    assert 1 <= tracking['ramp_in'] <= 2 and tracking['avatar_fall'] == 0, tracking
    gaps = sum(b - a > DATA_GAP_S for a, b in zip(probe.arrivals[tracked_from:],
                                                  probe.arrivals[tracked_from + 1:]))
    stalls = final['stalled_cycles'] - tracking['stalled_cycles']
    holds = final['deadman_hold'] - tracking['deadman_hold']
    assert holds <= gaps + stalls, (tracking, final, gaps)
    assert final['ramp_in'] - tracking['ramp_in'] <= holds, (tracking, final)
    assert {c: final[c] for c in ('deadman_safe_pose', 'estop')} == \
        {c: tracking[c] for c in ('deadman_safe_pose', 'estop')}
    # A fall the bridge counted after the clip and its hold belongs to the loop that follows
    # (the graph restarts the clip, and the counters are read once the bridge reports again):
    # it must show in the states after the played ones, never in the played ones.
    if final['avatar_fall'] > tracking['avatar_fall']:
        later = probe.states[len(played):]
        assert any(fallen or head < 1.2 for _, fallen, head in later), (tracking, final)
    assert probe.bridge['mode'] == 'tracking' and probe.bridge['estop_latched'] == 'False'
    assert float(probe.bridge['key_point_error_mm_median']) < 60.0
    moved = max(max(q) - min(q) for q in zip(*probe.robot))
    assert moved > 0.3, moved                              # the robot raised its arms


def _through_hold(states: list, last_tick: int) -> list:
    """Return ``states`` up to the first one at ``last_tick`` or later (all if none is)."""
    for index, (tick, _, _) in enumerate(states):
        if tick >= last_tick:
            return states[:index + 1]
    return list(states)


def _clip_frames() -> int:
    library = build_library([str(resolve_clip(CLIP))], 30.0)
    return library[library.names[0]].num_frames
