"""
Bag playback and recording throughput on a 4 x 160x120 mono8 + PoseStamped bag (30 Hz).

Prints medians of 3 runs:
- rosbags raw read (baseline) vs the playback engine at an unlimited rate (no ROS);
- the bag_player node in lockstep-free max-rate mode into an in-process subscriber (ROS);
- BagWriter (MCAP) write throughput;
and replay timing accuracy at rate 1.0 (one run of --timing-seconds each): the absolute
error of every inter-message interval against the recorded one (median and p99, ms), for
all messages in recorded order and for the 30 Hz /pose topic alone, measured where the
engine publishes (no ROS) and where a subscriber of the bag_player node receives (ROS,
same process, MultiThreadedExecutor), beside the maximum replay throughput.
Run: python bench/bench_bag.py [frames] [--timing-seconds 10]   (workspace sourced)
"""

import argparse
from functools import partial
from pathlib import Path
import statistics
import tempfile
import threading
import time

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from simxr_sensors.core.bag import BagSource, BagWriter, PlaybackEngine, PlayerConfig

T0 = 1_700_000_000_000_000_000
CAMERAS = 4


def frame_messages(store, frames):
    """Yield (topic, msgtype, stamp, cdr) for `frames` frames at 30 Hz."""
    image_t = store.types['sensor_msgs/msg/Image']
    pose_t = store.types['geometry_msgs/msg/PoseStamped']
    header_t = store.types['std_msgs/msg/Header']
    time_t = store.types['builtin_interfaces/msg/Time']
    pose = store.types['geometry_msgs/msg/Pose'](
        position=store.types['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
        orientation=store.types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    pixels = np.random.default_rng(0).integers(0, 255, 160 * 120, dtype=np.uint8)
    for i in range(frames):
        stamp = T0 + i * 33_333_333
        header = header_t(stamp=time_t(sec=stamp // 10 ** 9, nanosec=stamp % 10 ** 9),
                          frame_id='cam')
        for cam in range(CAMERAS):
            msg = image_t(header=header, height=120, width=160, encoding='mono8',
                          is_bigendian=0, step=160, data=pixels)
            yield (f'/cam{cam}/image', 'sensor_msgs/msg/Image', stamp + cam,
                   bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/Image')))
        yield ('/pose', 'geometry_msgs/msg/PoseStamped', stamp + CAMERAS,
               bytes(store.serialize_cdr(pose_t(header=header, pose=pose),
                                         'geometry_msgs/msg/PoseStamped')))


def write_bag(path, messages):
    """Write messages with BagWriter; return seconds taken."""
    start = time.perf_counter()
    writer = BagWriter(path)
    for topic, msgtype, _, _ in messages[:CAMERAS + 1]:
        writer.add_topic(topic, msgtype)
    for topic, _, stamp, data in messages:
        writer.write(topic, stamp, data)
    writer.close()
    return time.perf_counter() - start


def raw_read(path):
    start = time.perf_counter()
    with Reader(path) as reader:
        count = sum(1 for _ in reader.messages())
    return time.perf_counter() - start, count


def engine_read(path):
    source = BagSource(str(path))
    count = [0]

    def publish(topic, data, stamp):
        count[0] += 1
    engine = PlaybackEngine(source, list(source.topics), PlayerConfig(uri=str(path),
                                                                      rate=1e9), publish)
    start = time.perf_counter()
    engine.run()
    elapsed = time.perf_counter() - start
    source.close()
    return elapsed, count[0]


def ros_play(path, frames, rate=1000.0, arrivals=None, sent=None):
    """
    Play through rclpy into a subscriber of /pose and the images; frames/s received.

    ``arrivals`` (a list) receives (topic, perf_counter_ns) of every message received,
    ``sent`` the same just before the node's publish call.
    """
    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Image
    from simxr_sensors.nodes.bag_player import BagPlayerNode
    context = rclpy.Context()
    rclpy.init(context=context)
    got = [0]
    done = threading.Event()
    sink = Node('sink', context=context)

    def on_msg(topic, _):
        if arrivals is not None:
            arrivals.append((topic, time.perf_counter_ns()))
        got[0] += 1
        if got[0] == frames * (CAMERAS + 1):
            done.set()
    for cam in range(CAMERAS):
        sink.create_subscription(Image, f'/cam{cam}/image', partial(on_msg, f'/cam{cam}/image'),
                                 1000, raw=True)
    from geometry_msgs.msg import PoseStamped
    sink.create_subscription(PoseStamped, '/pose', partial(on_msg, '/pose'), 1000, raw=True)
    player = BagPlayerNode(context=context, parameter_overrides=[
        Parameter('uri', value=str(path)), Parameter('rate', value=float(rate)),
        Parameter('start_paused', value=True)])
    if sent is not None:  # time the node's publish calls (the engine holds the callback)
        node_publish = player.engine._publish

        def timed_publish(topic, data, stamp):
            sent.append((topic, time.perf_counter_ns()))
            node_publish(topic, data, stamp)
        player.engine._publish = timed_publish
    executor = MultiThreadedExecutor(context=context)
    executor.add_node(sink)
    executor.add_node(player)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    deadline = time.monotonic() + 10
    while player.count_subscribers('/pose') < 1 and time.monotonic() < deadline:
        done.wait(0.01)
    start = time.perf_counter()
    player.engine.resume()
    done.wait(60 + frames / 30.0 / rate)
    elapsed = time.perf_counter() - start
    received = got[0]
    executor.shutdown()
    player.destroy_node()
    sink.destroy_node()
    context.try_shutdown()
    return elapsed, received


def engine_timing(path):
    """Play at rate 1.0 through the engine; return [(topic, perf_counter_ns)] published."""
    source = BagSource(str(path))
    published = []

    def publish(topic, data, stamp):
        published.append((topic, time.perf_counter_ns()))
    engine = PlaybackEngine(source, list(source.topics), PlayerConfig(uri=str(path)), publish)
    engine.run()
    source.close()
    return published


def interval_errors_ms(messages, times, topics=None):
    """
    Return |replayed interval - recorded interval| (ms) of consecutive messages.

    ``messages`` are the bag's (topic, msgtype, stamp, data) in recorded order, ``times`` the
    (topic, ns) of their replay in any order; the k-th replay of a topic is its k-th message.
    """
    per_topic = {}
    for topic, ns in times:
        per_topic.setdefault(topic, []).append(ns)
    seen = {}
    pairs = []
    for topic, _, stamp, _ in messages:
        k = seen.get(topic, 0)
        seen[topic] = k + 1
        if (topics is None or topic in topics) and k < len(per_topic.get(topic, ())):
            pairs.append((stamp, per_topic[topic][k]))
    pairs.sort()
    stamps = np.array([p[0] for p in pairs], dtype=np.int64)
    wall = np.array([p[1] for p in pairs], dtype=np.int64)
    return np.abs(np.diff(wall) - np.diff(stamps)) / 1e6


def _timing_line(label, messages, times):
    every = interval_errors_ms(messages, times)
    pose = interval_errors_ms(messages, times, {'/pose'})
    return (f'{label:26s} all msgs median {np.median(every):6.3f} p99 '
            f'{np.percentile(every, 99):6.3f} ms | /pose median {np.median(pose):6.3f} p99 '
            f'{np.percentile(pose, 99):6.3f} max {pose.max():6.3f} ms  '
            f'({len(times)} messages)')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('frames', nargs='?', type=int, default=600)
    parser.add_argument('--timing-seconds', type=float, default=10.0,
                        help='bag length of the rate 1.0 timing runs (0: skip them)')
    args = parser.parse_args()
    frames = args.frames
    store = get_typestore(Stores.ROS2_JAZZY)
    messages = list(frame_messages(store, frames))
    mbytes = sum(len(m[3]) for m in messages) / 1e6
    timing_frames = int(round(args.timing_seconds * 30))
    timing = []
    with tempfile.TemporaryDirectory() as tmp:
        writes = [write_bag(Path(tmp) / f'w{i}', messages) for i in range(3)]
        path = Path(tmp) / 'w0'
        raw = [raw_read(path)[0] for _ in range(3)]
        eng = [engine_read(path)[0] for _ in range(3)]
        ros = [ros_play(path, frames) for _ in range(3)]
        if timing_frames > 1:
            timed = list(frame_messages(store, timing_frames))
            write_bag(Path(tmp) / 'timing', timed)
            timing.append(_timing_line('PlaybackEngine (publish)', timed,
                                       engine_timing(Path(tmp) / 'timing')))
            arrivals, sent = [], []
            ros_play(Path(tmp) / 'timing', timing_frames, rate=1.0, arrivals=arrivals,
                     sent=sent)
            timing.append(_timing_line('bag_player publish calls', timed, sent))
            timing.append(_timing_line('bag_player -> subscriber', timed, arrivals))
    n = len(messages)
    print(f'bag: {frames} frames, {n} messages, {mbytes:.1f} MB')
    w = statistics.median(writes)
    print(f'BagWriter write:          {n / w:9.0f} msg/s  {mbytes / w:7.1f} MB/s')
    r, e = statistics.median(raw), statistics.median(eng)
    print(f'rosbags raw read (base):  {n / r:9.0f} msg/s  {frames / r:7.0f} frames/s')
    print(f'PlaybackEngine max rate:  {n / e:9.0f} msg/s  {frames / e:7.0f} frames/s  '
          f'ratio to base {r / e:.2f}')
    t = statistics.median(x[0] for x in ros)
    lost = n - min(x[1] for x in ros)
    print(f'bag_player -> subscriber: {n / t:9.0f} msg/s  {frames / t:7.0f} frames/s  '
          f'(rate 1000, lost at worst {lost})')
    if timing:
        print(f'\nreplay timing at rate 1.0 ({timing_frames} frames = {args.timing_seconds:g} '
              f's, {CAMERAS + 1} messages per frame): |replayed - recorded interval|')
        for line in timing:
            print(line)
        print(f'max replay throughput (above): engine {n / e:.0f} msg/s = {frames / e:.0f} '
              f'frames/s ({frames / e / 30:.0f}x real time); node -> subscriber {n / t:.0f} '
              f'msg/s = {frames / t:.0f} frames/s ({frames / t / 30:.0f}x real time)')


if __name__ == '__main__':
    main()
