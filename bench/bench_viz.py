"""
The Foxglove viewer's cost per message, beside what every consumer of the state pays anyway.

Run from the repository root (after ``source scripts/env.sh``):
    python bench/bench_viz.py [--frames 300]

Real ``simxr_msgs/ReferencePose`` messages of a procedural walk (30 Hz, made by the sim's own
converter) and quest2 headset views at the policy's size go through, per frame and
interleaved so that all three share the machine's load at that instant:

- ``baseline``: the body poses out of the message (``body_arrays``), what the evaluation
  node does with every state;
- ``unwatched``: the viewer's path with no client and no file: the check that skips the
  conversion, all the node does then;
- ``recorded``: the viewer's full path into an MCAP file: the bodies as a SceneUpdate, and
  the four views as RawImages.

Times are the process's CPU time (``time.process_time``, the SDK's threads included): on
a shared machine the wall time of a step mostly measures the other processes. Prints
medians and p99 (ms of CPU), the ratio to the baseline, the share of one core at 30 Hz and
the MCAP bytes a second of the graph costs.
"""

import argparse
from pathlib import Path
import tempfile
import time

import numpy as np
from simxr_ros.stamps import stamp_msg
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.reference import build_library
from simxr_sim.nodes.convert import body_arrays, reference_pose_msg
from simxr_viz.core.relay import Relay, RelayConfig

RATE_HZ = 30.0


def _messages(frames: int) -> list:
    library = build_library([f'procedural:walk:{frames / RATE_HZ + 1:.0f}'], RATE_HZ)
    track = library[library.names[0]]
    return [reference_pose_msg(stamp=stamp_msg(int(f * 1e9 / RATE_HZ)), frame_id='world',
                               motion_name=track.name, frame=f, body_pos=track.body_pos[f],
                               body_quat=track.body_quat[f], lin_vel=track.body_lin_vel[f],
                               ang_vel=track.body_ang_vel[f])
            for f in range(min(frames, track.num_frames))]


def _stats(name: str, ms: np.ndarray, baseline: np.ndarray) -> str:
    median, p99 = np.median(ms), np.percentile(ms, 99)
    return (f'{name:<26} CPU median {median:6.3f} ms  p99 {p99:6.3f} ms  '
            f'x{median / np.median(baseline):6.2f} of baseline  '
            f'{100 * median * RATE_HZ / 1e3:5.1f}% of a core at {RATE_HZ:g} Hz')


def main() -> None:
    """Run the three paths side by side and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--frames', type=int, default=300)
    args = parser.parse_args()
    messages = _messages(args.frames)
    rig = find_rig('quest2')
    width, height = rig.training_size
    rng = np.random.default_rng(0)
    views = {c: rng.integers(0, 256, width * height, dtype=np.uint8).tobytes()
             for c in rig.camera_names}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'bench.mcap'
        unwatched = Relay(RelayConfig(port=0))
        recorded = Relay(RelayConfig(port=0, mcap=str(path), max_rate_hz=0))  # each one
        times = {k: [] for k in ('baseline', 'unwatched', 'recorded', 'views')}
        for msg in messages:
            stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            t0 = time.process_time()
            body_arrays(msg.body_poses)
            t1 = time.process_time()
            if unwatched.wants('avatar'):  # the node's whole cost when nobody watches
                raise AssertionError('an unwatched relay must skip the conversion')
            t2 = time.process_time()
            if recorded.wants('avatar'):
                pos, quat = body_arrays(msg.body_poses)
                recorded.log_bodies('avatar', 'world', stamp, smpl.BODY_NAMES, pos, quat,
                                    label=f'{msg.motion_name} frame {msg.frame}')
            t3 = time.process_time()
            for camera, data in views.items():
                recorded.log_view(camera, stamp, width, height, 'mono8', width, data)
            t4 = time.process_time()
            for key, (a, b) in zip(times, ((t0, t1), (t1, t2), (t2, t3), (t3, t4))):
                times[key].append(1e3 * (b - a))
        unwatched.close()
        recorded.close()
        size = path.stat().st_size
    ms = {k: np.asarray(v) for k, v in times.items()}
    seconds = len(messages) / RATE_HZ
    print(f'{len(messages)} frames of a procedural walk at {RATE_HZ:g} Hz '
          f'({seconds:.1f} s of graph time); quest2 views {width} x {height} x '
          f'{len(views)}')
    print(_stats('baseline (body_arrays)', ms['baseline'], ms['baseline']))
    print(_stats('unwatched viewer', ms['unwatched'], ms['baseline']))
    print(_stats('recorded: avatar scene', ms['recorded'], ms['baseline']))
    print(_stats('recorded: 4 views', ms['views'], ms['baseline']))
    print(f'MCAP (zstd): {size / 1e3:.0f} kB, {size / seconds / 1e3:.0f} kB per second of '
          'graph time')


if __name__ == '__main__':
    main()
