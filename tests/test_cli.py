"""The simxr command line: subcommands, graph files, and a launched graph of real nodes."""

import json
import signal
import subprocess
import sys
import threading

import pytest
from rclpy.node import Node
from simxr_bringup.cli import build_parser
from simxr_bringup.core.graph import load_graph
from simxr_bringup.errors import GraphFileError
from simxr_msgs.msg import HumanoidState
from simxr_ros.qos import STATE_QOS
import yaml


def _simxr(*args: str, timeout: float = 120.0, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'simxr_bringup.cli', *args],
                          capture_output=True, text=True, timeout=timeout, **kwargs)


def test_every_package_subcommand_is_registered():
    subcommands = build_parser()._subparsers._group_actions[0].choices
    assert {'launch', 'demo', 'motion', 'bag', 'dataset', 'data', 'train', 'eval',
            'teleop'} <= set(subcommands)


def test_help_lists_subcommands():
    result = _simxr('--help')
    assert result.returncode == 0
    assert 'launch' in result.stdout and 'motion' in result.stdout


def test_launch_print_shows_the_resolved_graph():
    result = _simxr('launch', 'avatar_pd_baseline', 'motion:=procedural:wave:3', '--print',
                    '--namespace', '/a')
    assert result.returncode == 0, result.stderr
    graph = yaml.safe_load(result.stdout)
    assert graph['namespace'] == '/a' and graph['arguments']['motion'] == 'procedural:wave:3'
    sim = graph['nodes'][0]
    assert sim['name'] == '/a/sim_node' and sim['executable'] == 'sim_node'
    # sim.yaml's values, then the graph's inline ones (the argument) over them.
    assert sim['parameters']['humanoid']['control_rate_hz'] == 30.0
    assert sim['parameters']['motions'] == ['procedural:wave:3']
    assert '/tf:=tf' in sim['remappings']


def test_launch_argument_errors_are_one_line():
    for args, message in ((['colour:=red'], 'avatar_pd_baseline has no argument colour'),
                          (['mode:=fast'], 'mode:=fast is not one of lockstep, realtime'),
                          (['--namespace', '/a b'], "namespace '/a b' is not a ROS")):
        result = _simxr('launch', 'avatar_pd_baseline', *args)
        assert result.returncode == 2
        assert result.stderr.count('\n') == 1 and message in result.stderr, result.stderr


@pytest.mark.parametrize('text, message', [
    ('nodes: 3', 'top-level list "nodes"'),
    ('nodes: [{package: simxr_sim}]', "needs a string 'executable'"),
    ('nodes: [{package: a, executable: b, colour: red}]', 'unknown keys'),
    ('nodes: [{package: a, executable: b}, {package: c, executable: b}]', 'names nodes twice'),
    ('nodes: [', 'not valid YAML'),
])
def test_bad_graph_files_are_explained(tmp_path, text, message):
    graph = tmp_path / 'graph.yaml'
    graph.write_text(text)
    with pytest.raises(GraphFileError, match=message):
        load_graph(graph)


def test_launch_of_unknown_executable_starts_nothing(tmp_path):
    graph = tmp_path / 'graph.yaml'
    graph.write_text('nodes: [{package: simxr_sim, executable: no_such_node}]')
    result = _simxr('launch', str(graph))
    assert result.returncode == 2
    assert 'has no executable' in result.stderr and 'sim_node' in result.stderr


@pytest.mark.graph
@pytest.mark.parametrize('graph, policy', [('avatar_pd_baseline', 'pd_baseline'),
                                           ('avatar_imitator', 'imitator')])
def test_launched_graph_runs_and_stops_on_sigint(spinner, ros_domain, wait_for, graph, policy):
    launch = subprocess.Popen(
        [sys.executable, '-m', 'simxr_bringup.cli', 'launch', graph],
        env=ros_domain, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        node = spinner.add(Node('launch_probe', context=spinner.executor.context))
        states: list[HumanoidState] = []
        node.create_subscription(HumanoidState, 'humanoid_state', states.append, STATE_QOS)
        # The launched sim (lockstep) and baseline answer each other: ticks advance.
        wait_for(lambda: any(s.tick >= 5 for s in states), timeout=60,
                 message='ticks from the launched graph')
    finally:
        launch.send_signal(signal.SIGINT)
        output, _ = launch.communicate(timeout=30)
    assert launch.returncode == 0, output
    assert '[sim_node]' in output and f'[{policy}]' in output


@pytest.mark.graph
def test_launch_reports_a_node_that_ends_badly(tmp_path, ros_domain, wait_for):
    graph = tmp_path / 'graph.yaml'
    graph.write_text(
        'nodes:\n'
        '  - {package: simxr_sim, executable: sim_node}\n'
        '  - {package: simxr_policy, executable: pd_baseline_node, required: false,\n'
        '     arguments: [--ros-args, -p, "motions:=3"]}\n')
    launch = subprocess.Popen([sys.executable, '-m', 'simxr_bringup.cli', 'launch', str(graph)],
                              env=ros_domain, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(launch.stdout), daemon=True)
    reader.start()
    try:
        # The baseline is not required: the graph goes on without it, but remembers.
        wait_for(lambda: any('node pd_baseline_node ended badly: exit status 2' in line
                             for line in lines), timeout=60, message='the report of the exit')
        # The sim logs once it runs, after its stop-signal handlers are set: a SIGINT before
        # that would kill a node still importing (a race of the test, not of the launcher).
        wait_for(lambda: any('sim of the SMPL humanoid' in line for line in lines),
                 timeout=60, message='the sim node running')
        assert launch.poll() is None
    finally:
        launch.send_signal(signal.SIGINT)
        launch.wait(timeout=30)
        reader.join(timeout=10)
    output = ''.join(lines)
    assert launch.returncode == 2, output
    assert '1 node(s) ended badly: pd_baseline_node' in output
    assert 'parameter motions takes a list of strings' in output


@pytest.mark.graph
def test_demo_runs_the_headset_graph_and_writes_its_report(tmp_path, ros_domain):
    # The whole demo (render, graph, video): ~1 min on idle cores, ~3 min beside a training.
    result = _simxr('demo', '--out', str(tmp_path), env=ros_domain, timeout=420.0)
    log = tmp_path / 'graph.log'
    assert result.returncode == 0, result.stderr[-2000:] + (
        f'\ngraph.log:\n{log.read_text()[-4000:]}' if log.is_file() else '')
    assert 'quest2_eval graph (lockstep)' in result.stdout and 'G-MPJPE' in result.stdout
    report = json.loads((tmp_path / 'report.json').read_text())
    assert report['policy'] == 'quest2' and report['rig'] == 'quest2'
    assert report['policy_inputs'] == ['headset_pose', 'views', 'proprioception']
    assert report['evaluated'] == 'through ROS, lockstep'
    assert report['motions'][0]['frames'] >= 220     # the shipped clip's frames (226) scored
    # The trained student keeps the head within 0.5 m of the headset to the last frame (the
    # paper's rule; its largest head error on this clip is ~70 mm, far from the threshold).
    assert report['summary']['success_rate'] == 1.0
    for key in ('success_rate', 'g_mpjpe_mm', 'mpjpe_mm', 'pa_mpjpe_mm', 'acc_mm', 'vel_mm'):
        assert key in report['summary']
    assert (tmp_path / 'report.md').is_file()
    assert (tmp_path / 'demo.png').stat().st_size > 10_000
    assert (tmp_path / 'demo.mp4').stat().st_size > 1_000
