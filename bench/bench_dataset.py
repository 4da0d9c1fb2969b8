"""
Dataset generation: wall time and disk per hour of motion, MCAP chunk compression, read-back.

Generates the same quest2 dataset (training resolution, default randomization, one process)
from an evenly spread subset of the shared Bandai BVH clips once per MCAP chunk compression
('none', 'zstd', 'lz4'; ``DatasetConfig.compression``), into a temporary folder, and prints
per compression: generation wall time (s, and hours of wall time per hour of motion), disk
(MB per frame, GB per hour of motion at the rig's 30 Hz), the write-only cost (the bags'
messages rewritten through BagWriter, ms per frame), and reading speed back (frames/s:
rosbags AnyReader raw messages, and with every image deserialized to numpy), with ratios to
the uncompressed run side by side. A frame is one set of the rig's four images, their
CameraInfo, the headset pose, /tf and the reference pose.

Usage: python bench/bench_dataset.py [--bandai DIR] [--clips 4] [--max-frames 150]
"""

import argparse
from pathlib import Path
import statistics
import sys
import tempfile
import time

import numpy as np
from rosbags.highlevel import AnyReader
from simxr_data.core.dataset import BAGS_DIR, DatasetConfig, generate
from simxr_sensors.core.bag import BagSource, BagWriter
from simxr_sensors.core.bag.writer import CHUNK_COMPRESSIONS

DEFAULT_BANDAI = Path(__file__).resolve().parents[2] / 'shared' / 'motions' / 'bandai'


def bag_dirs(out):
    """Return the bag folders of a dataset."""
    return sorted(p for p in (out / BAGS_DIR).iterdir() if (p / 'metadata.yaml').is_file())


def disk_bytes(out):
    """Return the bytes of every bag file of a dataset."""
    return sum(f.stat().st_size for b in bag_dirs(out) for f in b.iterdir() if f.is_file())


def read_rate(out, frames, decode):
    """Read every bag of a dataset; return frames/s (images deserialized if ``decode``)."""
    start = time.perf_counter()
    for bag in bag_dirs(out):
        with AnyReader([bag]) as reader:
            for conn, _, raw in reader.messages():
                if decode and conn.topic.endswith('/image_raw'):
                    msg = reader.deserialize(raw, conn.msgtype)
                    np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.width)
    return frames / (time.perf_counter() - start)


def rewrite_ms_per_frame(out, frames, compression, tmp):
    """Rewrite a dataset's messages through BagWriter; return ms per frame (write only)."""
    elapsed = 0.0
    for k, bag in enumerate(bag_dirs(out)):
        with BagSource(str(bag)) as source:
            topics = source.topics
            messages = list(source.messages(list(topics)))
            store = source.typestore  # holds the bag's own simxr_msgs definitions
        start = time.perf_counter()
        writer = BagWriter(tmp / f'{compression}_{k}', typestore=store,
                           compression=compression)
        for name, meta in topics.items():
            writer.add_topic(name, meta.msgtype, meta.qos)
        for topic, stamp, data in messages:
            writer.write(topic, stamp, data)
        writer.close()
        elapsed += time.perf_counter() - start
    return 1e3 * elapsed / frames


def main() -> int:
    """Print the generation / disk / compression / read-back table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--bandai', type=Path, default=DEFAULT_BANDAI)
    ap.add_argument('--clips', type=int, default=4, help='clips, evenly spread over all')
    ap.add_argument('--max-frames', type=int, default=150, help='frames per clip (0: all)')
    ap.add_argument('--rig', default='quest2')
    ap.add_argument('--repeats', type=int, default=5, help='read-back and rewrite repeats')
    args = ap.parse_args()
    clips = sorted(args.bandai.glob('*/*.bvh'))
    if not clips:
        print(f'no BVH clips under {args.bandai}; pass --bandai DIR (the Bandai Namco '
              'Research Motion Dataset, not part of the repository)', file=sys.stderr)
        return 0
    picked = [str(clips[int(i)]) for i in
              np.linspace(0, len(clips) - 1, min(args.clips, len(clips))).round()]
    rows = {}
    with tempfile.TemporaryDirectory(prefix='bench_dataset_') as tmp_name:
        tmp = Path(tmp_name)
        # Warm up (imports, GL context, shaders, file cache) outside the timed runs.
        generate(picked[:1], tmp / 'warmup', DatasetConfig(rig=args.rig, max_frames=10))
        for compression in CHUNK_COMPRESSIONS:
            config = DatasetConfig(rig=args.rig, resolution='training',
                                   max_frames=args.max_frames, compression=compression)
            out = tmp / compression
            start = time.perf_counter()
            manifest = generate(picked, out, config)
            wall = time.perf_counter() - start
            frames = manifest['frames']
            seconds = sum(e['duration_s'] for e in manifest['sequences'])
            size = disk_bytes(out)
            rows[compression] = {
                'frames': frames, 'seconds': seconds, 'wall': wall, 'bytes': size,
                'write_ms': statistics.median(
                    rewrite_ms_per_frame(out, frames, compression, tmp / f'rw{r}')
                    for r in range(args.repeats)),
                'read_raw': statistics.median(read_rate(out, frames, False)
                                              for _ in range(args.repeats)),
                'read_decode': statistics.median(read_rate(out, frames, True)
                                                 for _ in range(args.repeats))}
            for r in range(args.repeats):
                for bag in (tmp / f'rw{r}').glob('*'):
                    for f in bag.iterdir():
                        f.unlink()
                    bag.rmdir()
    base = rows['none']
    print(f'{args.rig} training resolution, default randomization, 1 process; '
          f'{len(picked)} Bandai clips x <= {args.max_frames} frames = {base["frames"]} '
          f'frames ({base["seconds"]:.1f} s of motion) per run')
    print(f'| {"compression":<11} | {"gen wall s":>10} | {"wall h / motion h":>17} | '
          f'{"MB/frame":>8} | {"GB / motion h":>13} | {"size ratio":>10} | '
          f'{"write ms/frame":>14} | {"read frames/s":>13} | {"+decode frames/s":>16} |')
    print('|' + '|'.join('-' * (w + 2) for w in (11, 10, 17, 8, 13, 10, 14, 13, 16)) + '|')
    for name, r in rows.items():
        per_frame = r['bytes'] / r['frames'] / 1e6
        per_hour = per_frame * r['frames'] / r['seconds'] * 3600 / 1e3
        print(f'| {name:<11} | {r["wall"]:10.1f} | {r["wall"] / r["seconds"]:17.2f} | '
              f'{per_frame:8.4f} | {per_hour:13.2f} | {r["bytes"] / base["bytes"]:10.3f} | '
              f'{r["write_ms"]:14.3f} | {r["read_raw"]:13.0f} | {r["read_decode"]:16.0f} |')
    print('\nwall h / motion h: generation hours per hour of motion; write ms/frame: the '
          "bags' messages rewritten through BagWriter with that compression (median of "
          f'{args.repeats}); read: rosbags AnyReader over every bag, raw and with images '
          'deserialized (median of repeats).')
    return 0


if __name__ == '__main__':
    sys.exit(main())
