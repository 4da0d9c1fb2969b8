"""The bridge core's own counters (without ROS)."""

from simxr_teleop.core.bridge import BridgeConfig, TeleopCore


def test_cycles_started_late_count_as_the_bridges_own_stalls():
    core = TeleopCore(BridgeConfig())
    timeout = core.config.safety.deadman_timeout
    now = 100.0
    for gap in (0.0, core.dt, core.dt, 0.6 * timeout, core.dt, 2.0 * timeout, 0.4 * timeout):
        now += gap
        core.cycle(now)
    assert core.stats.cycles == 7 and core.stats.stalled_cycles == 2


def test_good_states_that_end_a_period_without_operator_data_count_as_late():
    import numpy as np
    from simxr_sim.core.reference import build_library
    track = build_library(['procedural:stand:1'], 30.0)['procedural:stand:1']
    core = TeleopCore(BridgeConfig())
    timeout = core.config.safety.deadman_timeout
    pos, quat = track.body_pos[0], track.body_quat[0]
    bad = pos.copy()
    bad[7, 2] = np.nan
    now = 100.0
    for gap, body in ((0.0, pos), (0.5 * timeout, pos), (1.5 * timeout, pos),
                      (0.5 * timeout, bad), (0.7 * timeout, pos), (0.1, pos)):
        now += gap
        core.on_avatar(now, body, quat, fallen=False)
    # late: the first (no data before it), the third (1.5 timeouts after the second) and the
    # fifth (1.2 timeouts after the last good one)
    assert core.stats.states_rejected == 1 and core.stats.late_states == 3
