"""
Every node executable as its users run it: typed parameters, and a clean SIGINT shutdown.

The shutdown test starts the whole set of nodes together per round, in one graph (the sim in
lockstep with both policies, the teleop bridge driving the simulated robot, a bag playing in
a loop, a recorder taking every topic and the Foxglove viewer recording to MCAP), so that
messages are in flight when the signal lands, and sends each node one SIGINT as soon as all
of them are in the graph (the last one may still be starting). ``SIMXR_SHUTDOWN_ROUNDS``
sets the rounds (default 2: 18 shutdowns, about two minutes on 2 busy cores); the README
quotes a run of 100.
"""

import os
from pathlib import Path
import subprocess

import pytest
from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from simxr_bringup.core.ament_index import executable_path

ROUNDS = int(os.environ.get('SIMXR_SHUTDOWN_ROUNDS', '2'))

#: node name: (package, executable, a parameter declared as a string).
NODES = {
    'sim_node': ('simxr_sim', 'sim_node', 'mode'),
    'pd_baseline': ('simxr_policy', 'pd_baseline_node', 'motions'),
    'imitator': ('simxr_policy', 'imitator_node', 'checkpoint'),
    'headset_ingest': ('simxr_sensors', 'headset_ingest', 'rig'),
    'teleop_bridge': ('simxr_teleop', 'teleop_bridge', 'robot'),
    'sim_robot': ('simxr_teleop', 'sim_robot', 'robot'),
    'bag_player': ('simxr_sensors', 'bag_player', 'uri'),
    'bag_recorder': ('simxr_sensors', 'bag_recorder', 'output'),
    'viz': ('simxr_viz', 'viz_node', 'host'),
}

pytestmark = pytest.mark.graph


def _argv(name: str, *ros_args: str, suffix: str = '') -> list[str]:
    package, executable, _ = NODES[name]
    return [str(executable_path(package, executable)), '--ros-args', '-r',
            f'__node:={name}{suffix}', *ros_args]


def _write_bag(path: Path) -> Path:
    """Write a bag of 50 std_msgs/String on /chatter, 20 ms apart."""
    store = get_typestore(Stores.ROS2_JAZZY)
    string = store.types['std_msgs/msg/String']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=store)
        for i in range(50):
            writer.write(chatter, 1_700_000_000_000_000_000 + i * 20_000_000, bytes(
                store.serialize_cdr(string(data=f'message {i}'), 'std_msgs/msg/String')))
    return path


def _ros_args(name: str, bag: Path, out: Path) -> list[str]:
    """Each node's arguments: an integer for a declared double where it has one."""
    args = {
        'sim_node': ['humanoid.control_rate_hz:=30', 'lockstep_resend_s:=1'],
        'pd_baseline': ['control_rate_hz:=30'],
        'imitator': ['control_rate_hz:=30'],
        'headset_ingest': ['diagnostics_period_s:=1'],
        'teleop_bridge': ['autostart:=true', 'rate_hz:=50'],
        'sim_robot': ['rate_hz:=100'],
        'bag_player': [f'uri:={bag}', 'loop:=true', 'rate:=2'],
        'bag_recorder': [f'output:={out}', 'all:=true', 'flush_interval:=1'],
        'viz': ['port:=0', f'mcap:={out}_viz.mcap', 'diagnostics_period_s:=1'],
    }[name]
    return [word for arg in args for word in ('-p', arg)]


def _output(proc, timeout: float = 60.0) -> str:
    """Wait for the process to end by itself; kill it (and say so) if it hangs."""
    try:
        output = proc.wait_output(timeout=timeout)
    except subprocess.TimeoutExpired:
        return proc.stop(timeout=5.0) + '\n[test] the node did not end within 60 s of SIGINT'
    return output


def test_a_wrong_parameter_type_is_one_line_and_exit_2(processes):
    procs = {name: processes.start(_argv(name, '-p', f'{NODES[name][2]}:=3'))
             for name in NODES}
    for name, proc in procs.items():
        output = _output(proc)
        parameter = NODES[name][2]
        assert proc.process.returncode == 2, f'{name}: {output}'
        assert 'Traceback' not in output, f'{name}: {output}'
        lines = [line for line in output.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith(
            f'{NODES[name][1]}: parameter {parameter} takes '), f'{name}: {output}'


def test_sigint_ends_every_node_cleanly(spinner, processes, wait_for, tmp_path):
    bag = _write_bag(tmp_path / 'bag')
    probe = spinner.add(Node('shutdown_probe', context=spinner.executor.context))
    failures, shutdowns = [], 0
    for round_ in range(ROUNDS):
        out = tmp_path / f'recorded{round_}'
        # Names of this round only: the graph still lists the last round's nodes for a while,
        # and a signal that reached a node still importing would test nothing of ours.
        suffix = f'_{round_}'
        procs = {name: processes.start(_argv(name, *_ros_args(name, bag, out), suffix=suffix))
                 for name in NODES}

        def all_up() -> bool:
            dead = [n for n, p in procs.items() if p.process.poll() is not None]
            assert not dead, f'round {round_}: {dead} ended before SIGINT: ' + ''.join(
                _output(procs[n]) for n in dead)
            return {n + suffix for n in NODES} <= set(probe.get_node_names())
        wait_for(all_up, timeout=180, message=f'every node of round {round_} in the graph')
        for proc in procs.values():
            proc.process.send_signal(2)  # SIGINT, once
        for name, proc in procs.items():
            output = _output(proc)
            shutdowns += 1
            if proc.process.returncode != 0 or 'Traceback' in output:
                failures.append(f'round {round_} {name}: exit {proc.process.returncode}\n'
                                f'{output[-3000:]}')
    print(f'clean SIGINT shutdowns: {shutdowns - len(failures)} of {shutdowns} '
          f'({ROUNDS} rounds of {len(NODES)} nodes)')
    assert not failures, '\n'.join(failures)
