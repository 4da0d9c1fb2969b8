"""
Headset ingestion latency per stage, quest2 rig at native resolution (4 x 640x480 mono8).

Prints medians (and p99) of:
- the core stages without ROS, per camera frame: decode + validate, preprocess, synchronize,
  beside a baseline that only copies the image bytes (ratio = stage / baseline);
- the preprocessing of a training-size bag's views (what ``simxr eval bags --graph`` and the
  demo feed the node), per camera frame: before, enlarged to the native size and reduced
  again; now, ``Preprocessor.for_raw_size`` (masked only); with the ratio, and whether the
  views are equal;
- the headset_ingest node (its own process) fed at 30 Hz by an in-process publisher: per
  stage and end to end (last input received to observation published) from its
  /diagnostics, and the node process' CPU use.
Run: python bench/bench_ingest.py [seconds]   (needs the workspace sourced)
"""

import os
import statistics
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Image
from simxr_msgs.msg import HeadsetObservation
from simxr_sensors.core.preprocess import rig_preprocessors
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.core.sync import Synchronizer
from simxr_sensors.core.validate import image_to_mono, StampOrder

PERIOD_NS = 33_333_333
T0 = 1_700_000_000_000_000_000


def median_ms(values):
    return statistics.median(values) * 1e3


def p99_ms(values):
    return float(np.percentile(values, 99)) * 1e3


def core_stages(rig, frames=300):
    """Time the core stages per camera frame; return {stage: [seconds]}."""
    pres = rig_preprocessors(rig)
    sync = Synchronizer(rig.camera_names)
    orders = [StampOrder(n) for n in rig.camera_names]
    rng = np.random.default_rng(0)
    raws = [rng.integers(0, 256, (c.height, c.width), dtype=np.uint8).tobytes()
            for c in rig.cameras]
    out = {'baseline_copy': [], 'decode_validate': [], 'preprocess': [], 'sync': []}
    for k in range(frames):
        stamp = T0 + k * PERIOD_NS
        sync.add_pose(stamp, np.zeros(3), np.array([1.0, 0, 0, 0]), 0.0)
        for c, cam in enumerate(rig.cameras):
            t0 = time.perf_counter()
            np.frombuffer(raws[c], np.uint8).copy()
            t1 = time.perf_counter()
            orders[c].check(stamp)
            mono = image_to_mono('mono8', cam.width, cam.height, cam.width, raws[c])
            t2 = time.perf_counter()
            view = pres[c](mono)
            t3 = time.perf_counter()
            sync.add_frame(c, stamp, view, 0.0)
            t4 = time.perf_counter()
            for key, dt in zip(out, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
                out[key].append(dt)
    return out


def bag_view_stages(rig, frames=200):
    """Time a training-size view's preprocessing, before and now; return (times, equal)."""
    import cv2
    rng = np.random.default_rng(2)
    out = {'before_enlarge_and_reduce': [], 'now_for_raw_size': []}
    equal = True
    for pre in rig_preprocessors(rig):
        sized = pre.for_raw_size(*pre.size)
        views = [pre(rng.integers(0, 256, (pre.raw_size[1], pre.raw_size[0]), np.uint8))
                 for _ in range(4)]
        for k in range(frames):
            view = views[k % len(views)]
            t0 = time.perf_counter()
            before = pre(cv2.resize(view, pre.raw_size, interpolation=cv2.INTER_AREA))
            t1 = time.perf_counter()
            now = sized(view)
            t2 = time.perf_counter()
            out['before_enlarge_and_reduce'].append(t1 - t0)
            out['now_for_raw_size'].append(t2 - t1)
            equal = equal and np.array_equal(before, now)
    return out, equal


class Feeder(Node):
    """Publishes the rig's four images and the pose at 30 Hz; counts observations."""

    def __init__(self, rig):
        super().__init__('ingest_bench_feeder')
        qos = QoSProfile(depth=10)
        self.pubs = [self.create_publisher(Image, f'/headset/{n}/image_raw', qos)
                     for n in rig.camera_names]
        self.pose_pub = self.create_publisher(PoseStamped, '/headset/pose', qos)
        rng = np.random.default_rng(1)
        self.images = []
        for cam in rig.cameras:
            img = Image(height=cam.height, width=cam.width, encoding='mono8', step=cam.width)
            img.header.frame_id = cam.frame_id
            img.data = rng.integers(0, 256, cam.height * cam.width, dtype=np.uint8).tobytes()
            self.images.append(img)
        self.k = 0
        self.observations = 0
        self.diagnostics = []
        self.create_subscription(HeadsetObservation, 'headset_observation', self._on_obs,
                                 QoSProfile(depth=10))
        self.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append, 10)
        self.running = False
        self.create_timer(1.0 / 30.0, self._tick)

    def _on_obs(self, msg):
        self.observations += 1

    def _tick(self):
        if not self.running:
            return
        stamp = T0 + self.k * PERIOD_NS
        sec, nsec = stamp // 10 ** 9, stamp % 10 ** 9
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nsec
        pose.pose.position.z = 1.6
        pose.pose.orientation.w = 1.0
        self.pose_pub.publish(pose)
        for pub, img in zip(self.pubs, self.images):
            img.header.stamp.sec, img.header.stamp.nanosec = sec, nsec
            pub.publish(img)
        self.k += 1


def cpu_seconds(pid):
    with open(f'/proc/{pid}/stat') as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def ros_run(rig, seconds):
    """Run the node in a process at 30 Hz; return (latency values, CPU %, observations)."""
    import subprocess
    env = dict(os.environ, ROS_DOMAIN_ID=str(50 + os.getpid() % 40),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ.update(env)
    proc = subprocess.Popen([sys.executable, '-m', 'simxr_sensors.nodes.headset_ingest',
                             '--ros-args', '-p', 'reliable:=true', '-p',
                             'diagnostics_period_s:=0.5', '-p', f'rig:={rig.name}',
                             '-p', 'latency_window:=100000'], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    feeder = Feeder(rig)
    executor = SingleThreadedExecutor()
    executor.add_node(feeder)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 30.0
        while not all(p.get_subscription_count() for p in feeder.pubs) or \
                feeder.count_publishers('headset_observation') == 0:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError('the headset_ingest node did not come up')
            time.sleep(0.05)
        time.sleep(0.5)
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        feeder.running = True
        time.sleep(seconds)
        feeder.running = False
        cpu = (cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
        time.sleep(1.2)
        values = {v.key: v.value for v in feeder.diagnostics[-1].status[0].values}
        return values, cpu, feeder.observations, feeder.k
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        executor.shutdown()
        thread.join(timeout=5.0)  # the spin thread ends before its node is destroyed
        feeder.destroy_node()
        rclpy.shutdown()


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    rig = find_rig('quest2')
    print(f'headset ingestion, rig {rig.name}: {len(rig.cameras)} x '
          f'{rig.cameras[0].width}x{rig.cameras[0].height} mono8 -> '
          f'{rig.training_size[0]}x{rig.training_size[1]}')
    stages = core_stages(rig)
    base = statistics.median(stages['baseline_copy'])
    print('core, per camera frame         median ms    p99 ms   x baseline (bytes copy)')
    for key, values in stages.items():
        print(f'  {key:28s} {median_ms(values):9.4f} {p99_ms(values):9.4f} '
              f'{statistics.median(values) / base:10.1f}')
    bag, equal = bag_view_stages(rig)
    now = statistics.median(bag['now_for_raw_size'])
    print(f'training-size bag view ({rig.training_size[0]}x{rig.training_size[1]}), per '
          f'camera frame   median ms    p99 ms   x now')
    for key, values in bag.items():
        print(f'  {key:28s} {median_ms(values):9.4f} {p99_ms(values):9.4f} '
              f'{statistics.median(values) / now:10.1f}')
    print(f'  views equal: {equal}')
    values, cpu, observations, sent = ros_run(rig, seconds)
    print(f'node at 30 Hz for {seconds:g} s: {sent} frame sets sent, {observations} '
          f'observations, node CPU {cpu:.0f} % of one core')
    print('node stages (from /diagnostics)  p50 ms    p99 ms')
    for stage in ('decode_validate', 'preprocess', 'sync_wait', 'assemble_publish',
                  'end_to_end'):
        p50 = values.get(f'latency_ms.{stage}.p50', 'n/a')
        p99 = values.get(f'latency_ms.{stage}.p99', 'n/a')
        print(f'  {stage:28s} {p50:>8s} {p99:>9s}')
    problems = {k: v for k, v in values.items() if v not in ('0', '0.0') and (
        k.startswith(('dropped.', 'rejected.')) or k.endswith(('missing_views', 'late_frames'))
        or k in ('overdue_sets', 'complete_sets'))}
    listed = ', '.join(f'{k} {v}' for k, v in sorted(problems.items()))
    print('  counters: ' + (listed or 'no drops or rejections'))


if __name__ == '__main__':
    main()
