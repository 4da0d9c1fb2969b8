"""
The live graph on a headset's budget, and lockstep bag evaluation per network (issue 13).

Live: the ``live`` graph (``simxr_bringup.graph.Graph``: headset ingestion -> student <-> sim
in real time -> evaluation) with the shipped quest2 student (light network), fed at 30 Hz by a
feeder process that plays the four 640x480 mono8 views and the pose of a quest2 bag rendered
at native resolution by ``simxr dataset generate``, stamped with the wall clock at publication
(as a headset driver stamps its exposures), pose first. After a warm-up the feeder pauses,
then feeds ``--seconds`` of frame sets; the figures are over those sets:

- sustained rate: sets fed, observations and commands received per second;
- through: the share of sets whose PD target the sim applied (the sim's count of distinct
  command inputs) and the share whose command a probe saw;
- latency from the camera stamp, p50 / p99 (ms): the observation received (a probe in this
  process), the student's command received (the probe; a PDTarget carries its input's camera
  stamp), the target applied and first stepped with (the sim's /diagnostics, over the last
  ``latency_window`` inputs); and the nodes' own stage figures;
- CPU per process (% of one core, utime + stime from /proc/PID/stat over the window).

Each ``--variant`` is a graph variant (node parameters over live.yaml, and environment
variables of every process); variants alternate in one run (``--repeats``) so that a baseline
and a change meet the same load. Built in, each adding one change to the one before:
``baseline`` (the graph before issue 13's live-budget work: Fast DDS' 512 KB shared-memory
segment, the student acting on each sim state with a 10-deep observation queue, a 100 Hz
ingestion poll, torch, the SingleThreadedExecutor), ``shm16MB`` (the shipped Fast DDS
profile), ``trigger`` (the student acts on each observation, 1 deep), ``poll`` (the
ingestion polls only while a set is open), ``onnx`` (ONNX Runtime), ``depth2`` (2 frames per
camera), ``auto`` (the EventsExecutor: ``simxr_ros.runtime``) and ``default`` (live.yaml as
shipped). ``[window] start/end`` lines on stdout mark each measurement, for a script that
quiets the machine meanwhile.

Lockstep: the ``quest2_eval`` graph on a training-resolution bag per network (the shipped
light student; headset_only and the paper's resnet18 with random weights, since none is
trained), per executor (``--executors single,auto``) and per frame window (``--windows 1,4``,
the graph's ``window:=N``): frames/s from the sim's ticks once
the loop runs (and the sim's own real-time factor, median of its 1 s readings), x real time
(30 FPS), and CPU per frame of each process.

Usage: python bench/bench_live_graph.py [--part live|lockstep|all] [--seconds 20]
       [--data DIR] [--variant NAME:node.param=value,...] [--repeats 1]
"""

import argparse
import copy
import itertools
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

CLIP = 'dataset-2_wave-left-hand_active_017'
FPS = 30.0
PAPER_FPS = 30.0
NETWORKS = ('light', 'headset_only', 'resnet18')
#: The variants of the live graph: node -> parameters over live.yaml's; 'env': variables of
#: every process (a profile of 'builtin': Fast DDS' defaults, a 512 KB shared-memory segment).
BUILTIN = {'env': {'FASTRTPS_DEFAULT_PROFILES_FILE': 'builtin'}}
VARIANTS = {
    'baseline': {'env': {**BUILTIN['env'], 'SIMXR_EXECUTOR': 'single'},
                 'student': {'realtime_trigger': 'state', 'observation_depth': 10},
                 'headset_ingest': {'poll_only_open': False}},
    'shm16MB': {'env': {'SIMXR_EXECUTOR': 'single'},
                'student': {'realtime_trigger': 'state', 'observation_depth': 10},
                'headset_ingest': {'poll_only_open': False}},
    'trigger': {'env': {'SIMXR_EXECUTOR': 'single'}, 'headset_ingest': {'poll_only_open': False}},
    'poll': {'env': {'SIMXR_EXECUTOR': 'single'}},
    'onnx': {'env': {'SIMXR_EXECUTOR': 'single'}, 'student': {'backend': 'onnx'}},
    'depth2': {'env': {'SIMXR_EXECUTOR': 'single'}, 'student': {'backend': 'onnx'},
               'headset_ingest': {'queue_depth': 2}},
    'auto': {'student': {'backend': 'onnx'}, 'headset_ingest': {'queue_depth': 2}},
    'auto_depth10': {'student': {'backend': 'onnx'}},
    'default': {},
}
BUILTIN_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profile">
  <participant profile_name="builtin" is_default_profile="true"><rtps/></participant>
</profiles>
"""


# --- data ------------------------------------------------------------------------------------
def generate(motion: str, folder: Path, resolution: str, frames: int) -> Path:
    """Render a quest2 bag with the project's generator (once per folder); return the bag."""
    if not (folder / 'manifest.json').is_file():
        print(f'rendering {motion} ({resolution}, {frames or "all"} frames) into {folder}',
              flush=True)
        subprocess.run(['simxr', 'dataset', 'generate', motion, '-o', str(folder), '--rig',
                        'quest2', '--resolution', resolution, '--max-frames', str(frames),
                        '--splits', '0,1,0', '--jobs', '1'], check=True,
                       stdout=subprocess.DEVNULL)
    return next((folder / 'bags').iterdir())


def random_student(network: str, path: Path) -> Path:
    """Write a quest2 student checkpoint of ``network`` with random weights."""
    from simxr_policy.core.student.checkpoint import save_student
    from simxr_policy.core.student.networks import StudentNet, StudentNetConfig
    from simxr_sensors.core.rig_file import find_rig
    from simxr_sim.core.humanoid.model import HumanoidConfig
    import torch
    torch.manual_seed(0)
    config = {'headset_only': StudentNetConfig(name='headset_only', num_views=0),
              'resnet18': StudentNetConfig(name='resnet18', view_height=120, view_width=160)
              }[network]
    return save_student(path, StudentNet(config), find_rig('quest2').to_dict(),
                        HumanoidConfig(), 'none (random weights, benchmark)', {})


# --- the feeder process ----------------------------------------------------------------------
def read_frames(bag: Path) -> list:
    """Return per frame [(topic, message)] of the pose, images and camera infos, pose first."""
    from geometry_msgs.msg import PoseStamped
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import CameraInfo, Image
    types = {'sensor_msgs/msg/Image': Image, 'sensor_msgs/msg/CameraInfo': CameraInfo,
             'geometry_msgs/msg/PoseStamped': PoseStamped}
    frames: dict = {}
    with open(next(bag.glob('*.mcap')), 'rb') as handle:
        for schema, channel, message in make_reader(handle).iter_messages():
            topic = channel.topic
            if not topic.startswith('/headset/'):
                continue
            msg = deserialize_message(message.data, types[schema.name])
            frames.setdefault(message.log_time, []).append((topic, msg))
    return [sorted(items, key=lambda item: item[0] != '/headset/pose')
            for _, items in sorted(frames.items())]


def feed(args: argparse.Namespace) -> None:
    """Publish the bag's frames at ``args.rate`` Hz: warm-up, pause, measured sets."""
    import rclpy
    from simxr_ros.qos import sensor_qos
    from simxr_ros.stamps import stamp_msg
    frames = read_frames(Path(args.bag))
    rclpy.init()
    node = rclpy.create_node('bench_headset_driver')
    qos = sensor_qos(10, reliable=False)
    pubs = {topic: node.create_publisher(type(msg), topic, qos) for topic, msg in frames[0]}
    image_pubs = [p for t, p in pubs.items() if t.endswith('image_raw')]
    while not all(p.get_subscription_count() for p in image_pubs):
        time.sleep(0.05)
    period = 1.0 / args.rate

    def play(count: int, k0: int) -> tuple[int, int]:
        next_t, late = time.monotonic(), 0
        first = None
        for k in range(k0, k0 + count):
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                late += 1
            stamp = stamp_msg(time.time_ns())
            first = first if first is not None else stamp
            for topic, msg in frames[bounce(k, len(frames))]:
                msg.header.stamp = stamp
                pubs[topic].publish(msg)
            next_t += period
        return late, first.sec * 10 ** 9 + first.nanosec

    warm = int(args.warmup_s * args.rate)
    play(warm, 0)
    time.sleep(args.pause_s)
    print(json.dumps({'phase': 'measure', 'wall': time.monotonic()}), flush=True)
    sets = int(args.seconds * args.rate)
    t0 = time.monotonic()
    late, first = play(sets, warm)
    wall = time.monotonic() - t0
    print(json.dumps({'phase': 'done', 'sets': sets, 'late': late, 'first_stamp': first,
                      'rate': sets / wall, 'wall': time.monotonic()}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def bounce(k: int, n: int) -> int:
    """Frame ``k`` of a clip of ``n`` played forth and back (the pose never jumps)."""
    k %= max(2 * n - 2, 1)
    return k if k < n else 2 * n - 2 - k


# --- measuring -------------------------------------------------------------------------------
def cpu_seconds(pid: int) -> float:
    """Return utime + stime of a process, all its threads (s); nan once it has ended."""
    try:
        with open(f'/proc/{pid}/stat') as handle:
            fields = handle.read().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def cpu_table(pids: dict) -> dict:
    """CPU seconds so far of each named process."""
    return {name: cpu_seconds(pid) for name, pid in pids.items()}


class Probe:
    """Receipt times of observations and commands by camera stamp; the latest diagnostics."""

    def __init__(self, ticks: bool = False) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from diagnostic_msgs.msg import DiagnosticArray
        from simxr_msgs.msg import HeadsetObservation, HumanoidState, PDTarget
        from simxr_ros.qos import COMMAND_QOS, sensor_qos, STATE_QOS
        from simxr_ros.stamps import stamp_ns
        rclpy.init()
        self.node = rclpy.create_node('bench_live_probe')
        self.obs, self.cmd, self.diag, self.ticks, self.rtf = {}, {}, {}, [], []
        first = self._first
        if ticks:
            self.node.create_subscription(
                HumanoidState, 'humanoid_state',
                lambda m: self.ticks.append((int(m.tick), time.monotonic())), STATE_QOS)
        else:
            self.node.create_subscription(
                HeadsetObservation, 'headset_observation',
                lambda m: first(self.obs, stamp_ns(m.header.stamp)), sensor_qos(10, True))
            self.node.create_subscription(
                PDTarget, 'pd_target', lambda m: first(self.cmd, stamp_ns(m.header.stamp)),
                COMMAND_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    @staticmethod
    def _first(table: dict, stamp: int) -> None:
        table.setdefault(stamp, time.time_ns())

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            values = {v.key: v.value for v in status.values}
            name = status.name.split(':')[0]
            self.diag[name] = values
            if name == 'sim_node' and 'real_time_factor' in values:
                self.rtf.append((int(values['ticks_total']), float(values['real_time_factor'])))

    def wait_diagnostics(self, names: tuple, timeout_s: float) -> None:
        """Wait until each node has published its status (it has finished starting)."""
        deadline = time.monotonic() + timeout_s
        while not all(n in self.diag for n in names):
            if time.monotonic() > deadline:
                raise RuntimeError(f'no /diagnostics from {set(names) - set(self.diag)}')
            time.sleep(0.1)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.shutdown()


def pct(values, q: float) -> float:
    """Percentile ``q`` of ``values`` (ms), nan if none."""
    return float(np.percentile(values, q)) if len(values) else float('nan')


def variant_env(env: dict, folder: Path) -> dict:
    """Return the variant's environment: the shipped profile unless it names another."""
    from simxr_ros.transport import PROFILE
    out = {'FASTRTPS_DEFAULT_PROFILES_FILE': str(PROFILE), **env}
    if out['FASTRTPS_DEFAULT_PROFILES_FILE'] == 'builtin':
        path = folder / 'fastdds_builtin.xml'
        path.write_text(BUILTIN_PROFILE)
        out['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(path)
    return out


def variant_graph(name: str, params: dict, folder: Path, window: int) -> Path:
    """live.yaml with the variant's node parameters (and the sim's latency window)."""
    from simxr_bringup.core.graph import find_graph_file
    import yaml
    spec = yaml.safe_load(Path(find_graph_file('live')).read_text())
    params = {**params, 'sim_node': {'latency_window': window, **params.get('sim_node', {})}}
    for node in spec['nodes']:
        extra = params.get(node['name'])
        if extra:
            node['parameters'].append(extra)
    path = folder / f'live_{name}.yaml'
    path.write_text(yaml.safe_dump(spec))
    return path


def live_run(name: str, params: dict, bag: Path, args: argparse.Namespace,
             folder: Path) -> dict:
    """Run the live graph of one variant under the feeder; return its figures."""
    from simxr_bringup.graph import Graph
    sets = int(args.seconds * FPS)
    params = dict(params)
    env = variant_env(params.pop('env', {}), folder)
    graph_file = variant_graph(name, params, folder, sets)
    saved = dict(os.environ)
    os.environ.update(env)
    probe = Probe()
    try:
        with open(folder / f'live_{name}.log', 'w') as log, \
                Graph(graph_file, args={'policy': 'quest2', 'rig': 'quest2'},
                      output=log) as graph:
            graph.wait_ready(timeout_s=300, topics=['headset_observation', 'pd_target'])
            probe.wait_diagnostics(('headset_ingest', 'sim_node', 'student', 'eval'), 300)
            window(f'start live {name}')
            feeder = subprocess.Popen(
                [sys.executable, __file__, 'feed', str(bag), '--seconds', str(args.seconds),
                 '--warmup-s', '3', '--pause-s', '2.5'], stdout=subprocess.PIPE, text=True)
            pids = {n: p.pid for n, p in graph.processes.items()}
            pids.update(feeder=feeder.pid, probe=os.getpid())
            start = feeder_line(feeder)
            before = cpu_table(pids)
            applied0 = int(probe.diag.get('sim_node', {}).get('command_inputs_applied', 0))
            done = feeder_line(feeder)
            cpu = {n: (cpu_seconds(p) - before[n]) / (done['wall'] - start['wall']) * 100
                   for n, p in pids.items()}
            feeder.wait()
            time.sleep(2.5)  # the pipeline drains; one more /diagnostics of every node
            diag = dict(probe.diag)
            window(f'end live {name}')
            if os.environ.get('BENCH_LIVE_DUMP'):
                print(json.dumps(diag, indent=1))
    except RuntimeError:
        print((folder / f'live_{name}.log').read_text()[-3000:], file=sys.stderr)
        raise
    finally:
        probe.close()
        os.environ.clear()
        os.environ.update(saved)
    stamps = [s for s in probe.obs if s >= done['first_stamp']]
    return summarize(name, done, stamps, probe, diag, cpu, applied0)


def window(what: str) -> None:
    """
    Mark the start or end of a measurement window on stdout.

    A script around the benchmark can quiet the machine meanwhile (pause a training run).
    """
    print(f'[window] {what} {time.strftime("%H:%M:%S")}', flush=True)


def feeder_line(feeder: subprocess.Popen) -> dict:
    """Return the feeder's next report (it failed if there is none)."""
    line = feeder.stdout.readline()
    if not line:
        raise RuntimeError(f'the feeder ended with {feeder.wait()}')
    return json.loads(line)


def summarize(name, done, stamps, probe, diag, cpu, applied0) -> dict:
    """Per-set latencies (ms) and the nodes' figures of one live run."""
    sets = done['sets']
    first = done['first_stamp']
    obs = [(probe.obs[s] - s) / 1e6 for s in stamps]
    cmd_stamps = [s for s in probe.cmd if s >= first]
    cmd = [(probe.cmd[s] - s) / 1e6 for s in cmd_stamps]
    student = [(probe.cmd[s] - probe.obs[s]) / 1e6 for s in cmd_stamps if s in probe.obs]
    sim, ingest = diag.get('sim_node', {}), diag.get('headset_ingest', {})
    applied = int(sim.get('command_inputs_applied', 0)) - applied0
    return {
        'variant': name, 'sets': sets, 'feed_rate': done['rate'], 'late': done['late'],
        'observations': len(stamps), 'commands': len(cmd_stamps), 'applied': applied,
        'obs': obs, 'cmd': cmd, 'student': student, 'sim': sim, 'ingest': ingest,
        'policy': diag.get('student', {}), 'cpu': cpu,
    }


def print_live(rows: list) -> None:
    """Print the live table: one column per run."""
    def line(label, fn):
        print(f'  {label:44s}' + ''.join(f'{fn(r):>18s}' for r in rows))

    def both(values):
        return f'{pct(values, 50):.1f} / {pct(values, 99):.1f}'

    def diag(table, key):
        return lambda r: f'{r[table].get(key + ".p50", "-")} / {r[table].get(key + ".p99", "-")}'
    print('\nlive graph, quest2 4 x 640x480 mono8 at 30 Hz, light student (shipped quest2)')
    line('variant', lambda r: r['variant'])
    line('sets fed (achieved feed rate, Hz)', lambda r: f'{r["sets"]} ({r["feed_rate"]:.1f})')
    line('observations / commands seen (probe)', lambda r: f'{r["observations"]} / '
         f'{r["commands"]}')
    line('sets through to an applied PD target',
         lambda r: f'{100 * r["applied"] / r["sets"]:.1f}%')
    print('  latency from the camera stamp, p50 / p99 ms')
    line('  observation received (probe)', lambda r: both(r['obs']))
    line('  student command received (probe)', lambda r: both(r['cmd']))
    line('  PD target applied (sim)', diag('sim', 'command_input_age_ms.applied'))
    line('  first physics step with it (sim)', diag('sim', 'command_input_age_ms.stepped'))
    print('  stages, p50 / p99 ms')
    line('  observation -> command (probe)', lambda r: both(r['student']))
    for stage in ('decode_validate', 'preprocess', 'sync_wait', 'assemble_publish',
                  'end_to_end'):
        line(f'  ingest {stage}', diag('ingest', f'latency_ms.{stage}'))
    line('  student inference', lambda r: f'{r["policy"].get("inference_ms_p50", "-")} / '
         f'{r["policy"].get("inference_ms_p99", "-")}')
    line('  student input age at use', lambda r: f'{r["policy"].get("input_age_ms_p50", "-")} / '
         f'{r["policy"].get("input_age_ms_p99", "-")}')
    line('ingest drops (stale pose / overdue sets)',
         lambda r: '{} / {}'.format(r['ingest'].get('dropped.stale_pose', '0'),
                                    r['ingest'].get('overdue_sets', '-')))
    line('sim late ticks (no fresh command)', lambda r: r['sim'].get('late_ticks', '-'))
    print('  CPU, % of one core')
    for proc in rows[0]['cpu']:
        line(f'  {proc}', lambda r, p=proc: f'{r["cpu"].get(p, float("nan")):.0f}')


# --- lockstep --------------------------------------------------------------------------------
def lockstep_run(network: str, policy: str, bag: Path, motion: str, folder: Path,
                 frame_window: int) -> dict:
    """Run quest2_eval on ``bag`` with ``policy``; frames/s from the sim's ticks."""
    from simxr_bringup.graph import Graph
    probe = Probe(ticks=True)
    window(f'start lockstep {network}')
    start = end = None
    try:
        with Graph('quest2_eval', args={'bag': str(bag), 'motion': motion, 'policy': policy,
                                        'report_dir': str(folder / network),
                                        'window': frame_window},
                   output=None) as graph:
            deadline = time.monotonic() + 300
            while graph.running and time.monotonic() < deadline:
                time.sleep(0.2)
                tick, now = probe.ticks[-1] if probe.ticks else (0, time.monotonic())
                if start is None and tick > 10:  # the loop runs: every node is up
                    pids = {n: p.pid for n, p in graph.processes.items()}
                    pids['probe'] = os.getpid()
                    start = (tick, now, cpu_table(pids))
                elif start is not None and tick != end[0]:
                    end = (tick, now, cpu_table(pids))
                if start is not None and end is None:
                    end = start
                if probe.ticks and time.monotonic() - now > 5.0:
                    break  # the bag has ended: no tick for 5 s
    finally:
        window(f'end lockstep {network}')
        probe.close()
    if start is None or end[0] <= start[0]:
        return {'network': network, 'fps': float('nan'), 'frames': 0, 'cpu': {}}
    frames = end[0] - start[0]
    cpu = {n: (end[2][n] - start[2][n]) / frames * 1e3 for n in start[2]}
    # The sim's own real-time factor over each second of ticking (its /diagnostics).
    rtf = [f for (n0, _), (n1, f) in zip(probe.rtf, probe.rtf[1:]) if n1 > n0 > 10]
    return {'network': network, 'fps': frames / (end[1] - start[1]), 'frames': frames,
            'cpu': cpu, 'rtf_p50': pct(rtf, 50) if rtf else float('nan')}


def main() -> None:
    """Run the parts asked for and print their tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    sub = parser.add_subparsers(dest='command')
    feeder = sub.add_parser('feed')
    feeder.add_argument('bag')
    feeder.add_argument('--rate', type=float, default=FPS)
    feeder.add_argument('--seconds', type=float, default=20.0)
    feeder.add_argument('--warmup-s', type=float, default=3.0)
    feeder.add_argument('--pause-s', type=float, default=2.5)
    parser.add_argument('--part', choices=('live', 'lockstep', 'all'), default='all')
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--data', help='folder of the rendered bags (kept); default: temp')
    parser.add_argument('--variant', action='append', default=[],
                        help='NAME or NAME:node.param=value,... (default: every built-in)')
    parser.add_argument('--repeats', type=int, default=1)
    parser.add_argument('--networks', default=','.join(NETWORKS))
    parser.add_argument('--executors', default='single',
                        help='lockstep: SIMXR_EXECUTOR values to compare (single,events)')
    parser.add_argument('--windows', default='1,4',
                        help="lockstep: the graph's frame windows to compare (window:=N)")
    args = parser.parse_args()
    if args.command == 'feed':
        feed(args)
        return
    os.environ.setdefault('ROS_DOMAIN_ID', str(120 + os.getpid() % 100))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with tempfile.TemporaryDirectory(prefix='bench_live_') as tmp:
        data = Path(args.data) if args.data else Path(tmp)
        clip = str(Path(__file__).resolve().parents[1] / 'src' / 'simxr_bringup' / 'clips' /
                   f'{CLIP}.npz')
        if args.part in ('live', 'all'):
            bag = generate(clip, data / 'native', 'native', 60)
            rows = []
            for _ in range(args.repeats):
                for name, params in parse_variants(args.variant).items():
                    rows.append(live_run(name, params, bag, args, Path(tmp)))
                    print(json.dumps({k: v for k, v in rows[-1].items()
                                      if k not in ('obs', 'cmd', 'student')}), flush=True)
            print_live(rows)
        if args.part in ('lockstep', 'all'):
            lockstep_table(args, generate(clip, data / 'training', 'training', 0), clip,
                           Path(tmp))


def lockstep_table(args: argparse.Namespace, bag: Path, clip: str, tmp: Path) -> None:
    """Run and print the lockstep evaluation per network and executor."""
    print(f'\nlockstep bag evaluation (quest2_eval, training-resolution bag of {CLIP})')
    print(f'  {"network":14s} {"executor":9s} {"window":>6s} {"frames/s":>9s} '
          f'{"x real time":>12s} {"x paper (~30 FPS)":>18s} {"sim RTF p50":>11s}  '
          'CPU ms per frame')
    for network in args.networks.split(','):
        policy = 'quest2' if network == 'light' else str(random_student(
            network, tmp / f'{network}.safetensors'))
        runs = itertools.product(args.executors.split(','), map(int, args.windows.split(',')))
        for executor, frame_window in runs:
            os.environ['SIMXR_EXECUTOR'] = executor
            row = lockstep_run(network, policy, bag, clip, tmp, frame_window)
            note = '' if network == 'light' else ' (random weights)'
            print(f'  {network:14s} {executor:9s} {frame_window:6d} {row["fps"]:9.1f} '
                  f'{row["fps"] / FPS:12.2f} {row["fps"] / PAPER_FPS:18.2f} '
                  f'{row.get("rtf_p50", 0):11.2f}  '
                  + ', '.join(f'{n} {v:.1f}' for n, v in row['cpu'].items())
                  + note, flush=True)
    os.environ.pop('SIMXR_EXECUTOR', None)


def parse_variants(specs: list) -> dict:
    """``NAME`` (built in) or ``NAME:node.param=value,...`` -> {name: {node: params}}."""
    import yaml
    if not specs:
        return dict(VARIANTS)
    out = {}
    for spec in specs:
        name, _, rest = spec.partition(':')
        params = copy.deepcopy(VARIANTS.get(name, {}))
        for item in filter(None, rest.split(',')):
            key, value = item.split('=', 1)
            node, param = key.split('.', 1)
            target = params.setdefault(node, {})
            *path, leaf = param.split('.')
            for part in path:
                target = target.setdefault(part, {})
            target[leaf] = yaml.safe_load(value)
        out[name] = params
    return out


if __name__ == '__main__':
    main()
