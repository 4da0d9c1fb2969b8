"""
``simxr dataset``: generate synthetic egocentric datasets, preview renders, inspect, verify.

    simxr dataset generate -o DIR --rig quest2 MOTION... [--seed N] [--resolution training]
    simxr dataset preview -o sheet.png --rig quest2 MOTION... [--video out.mp4]
    simxr dataset inspect DIR [--sheet sheet.png]
    simxr dataset verify DIR
    simxr dataset rigs

``simxr data`` is an alias of ``simxr dataset``.

MOTION is a project .npz, a .bvh file (retargeted on the fly) or ``procedural:<kind>[:<s>
[:<seed>]]``. ``register(subparsers)`` adds the command to the ``simxr`` parser.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
from typing import Any, Callable, Optional, Sequence

from simxr_data.errors import DataError
from simxr_sensors.errors import SensorsError
from simxr_sim.core.progress import ProgressBar


def _add_render_args(p: argparse.ArgumentParser) -> None:
    p.add_argument('--rig', default='quest2', help='rig name (quest2, aria) or a rig .yaml')
    p.add_argument('--resolution', default='training', choices=['training', 'native'])
    p.add_argument('--seed', type=int, default=0, help='dataset / randomization seed')
    p.add_argument('--supersample', type=float, default=1.25)
    p.add_argument('--no-dr', action='store_true', help='switch all randomization off')
    p.add_argument('--dr-off', default='', metavar='FACTORS',
                   help='comma-separated factors to switch off (of: '
                   + ', '.join(_factor_names()) + ')')
    p.add_argument('--texture-bank', type=int, default=None, metavar='N',
                   help='sky and floor textures drawn from N procedural ones each (default '
                   '64; 0: a new one every frame, slower)')


def _factor_names() -> tuple[str, ...]:
    from simxr_data.core.randomization import RandomizationConfig
    return RandomizationConfig.factor_names()


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``dataset`` command, alias ``data`` (generate / preview / inspect / verify)."""
    p = subparsers.add_parser('dataset', aliases=['data'],
                              help='synthetic egocentric datasets (MCAP bags)')
    sub = p.add_subparsers(dest='data_command', required=True)

    gen = sub.add_parser('generate', help='render motions into one MCAP bag per sequence')
    gen.add_argument('motions', nargs='+', help='.npz / .bvh files or procedural:<kind> specs')
    gen.add_argument('-o', '--output', required=True, help='dataset folder (resumable)')
    _add_render_args(gen)
    gen.add_argument('--max-frames', type=int, default=0, help='frames per sequence (0: all)')
    gen.add_argument('--fps', type=float, default=0.0, help='0: the rig camera rate')
    gen.add_argument('--splits', default='0.8,0.1,0.1', help='train,val,test fractions')
    gen.add_argument('--license', default='', help='license of the source motions')
    gen.add_argument('--jobs', type=int, default=0,
                     help='worker processes, each with its own renderer (0: one per CPU core)')
    gen.add_argument('--compression', default='none', choices=['none', 'zstd', 'lz4'],
                     help='MCAP chunk compression of the bags')
    gen.set_defaults(run=_cmd_generate)

    pre = sub.add_parser('preview', help='contact sheet (PNG) and preview video of renders')
    pre.add_argument('motions', nargs='+')
    pre.add_argument('-o', '--output', required=True, help='contact sheet .png')
    _add_render_args(pre)
    pre.add_argument('--frames', type=int, default=4, help='rows per motion')
    pre.add_argument('--video', default='', help='also write a preview video (.mp4 / .avi)')
    pre.add_argument('--video-frames', type=int, default=90)
    pre.set_defaults(run=_cmd_preview)

    ins = sub.add_parser('inspect', help='topics, counts, rates, durations (+ contact sheet)')
    ins.add_argument('dataset', help='dataset folder')
    ins.add_argument('--sheet', default='', help='write a contact sheet of the views (.png)')
    ins.set_defaults(run=_cmd_inspect)

    ver = sub.add_parser('verify', help='every bag opens, stamps monotonic, images match rig')
    ver.add_argument('dataset', help='dataset folder')
    ver.set_defaults(run=_cmd_verify)

    rigs = sub.add_parser('rigs', help='list the rig files found')
    rigs.set_defaults(run=_cmd_rigs)
    return p


def _randomization(args: argparse.Namespace) -> Any:
    from simxr_data.core.randomization import RandomizationConfig
    from simxr_data.errors import RenderConfigError
    if args.no_dr:
        return RandomizationConfig.off()
    off = [f.strip() for f in args.dr_off.split(',') if f.strip()]
    unknown = [f for f in off if f not in _factor_names()]
    if unknown:
        raise RenderConfigError(f'unknown randomization factor(s) {", ".join(unknown)}; '
                                f'choose from {", ".join(_factor_names())}')
    bank = {} if args.texture_bank is None else {'texture_bank': args.texture_bank}
    return RandomizationConfig(**dict.fromkeys(off, False), **bank)


class _Bar:
    """The shared progress line (``simxr_sim.core.progress``) fed by the dataset's progress."""

    def __init__(self) -> None:
        self.bar = ProgressBar(unit='frames', label='generate')

    def __call__(self, p: Any) -> None:
        self.bar.update(p.done_frames, p.total_frames, elapsed_s=p.elapsed_s,
                        detail=f'seq {p.sequence}/{p.sequences} {p.name} '
                        f'frame {p.frame}/{p.frames}')


def _cmd_generate(args: argparse.Namespace) -> int:
    from simxr_data.core.dataset import DatasetConfig, generate
    from simxr_data.errors import DatasetError
    try:
        splits = tuple(float(v) for v in args.splits.split(','))
        config = DatasetConfig(rig=args.rig, resolution=args.resolution, seed=args.seed,
                               splits=splits, randomization=_randomization(args),
                               supersample=args.supersample, fps=args.fps,
                               max_frames=args.max_frames, license=args.license,
                               compression=args.compression)
        if args.jobs < 0:
            raise DatasetError(f'--jobs {args.jobs}: give a number of worker processes, or 0 '
                               'for one per CPU core')
        bar = _Bar()
        with bar.bar:
            manifest = generate(args.motions, Path(args.output), config, progress=bar,
                                jobs=args.jobs or os.cpu_count() or 1)
    except (DataError, SensorsError, OSError, ValueError) as exc:
        print(f'simxr dataset generate: {exc}', file=sys.stderr)
        return 2
    print(f'{len(manifest["sequences"])} sequences, {manifest["frames"]} frames in '
          f'{args.output} (splits: ' + ', '.join(
              f'{k} {len(v)}' for k, v in manifest['splits'].items()) + ')')
    return 0


def _tracks(specs: Sequence[str], fps: float) -> list[tuple[str, Any]]:
    from simxr_data.core.dataset import expand_motions, load_source_motion, sequence_name
    from simxr_sim.core.reference import ReferenceTrack
    return [(sequence_name(s), ReferenceTrack(load_source_motion(s), fps))
            for s in expand_motions(specs)]


def _cmd_preview(args: argparse.Namespace) -> int:
    from simxr_data.core import preview
    from simxr_data.core.egocentric import RenderConfig
    from simxr_sensors.core.rig_file import find_rig
    from simxr_sim.core.render import check_video_path
    try:
        if args.video:
            check_video_path(args.video)   # before any rendering
        preview.check_image_path(Path(args.output))
        rig = find_rig(args.rig)
        tracks = _tracks(args.motions, rig.cameras[0].fps)
        config = RenderConfig(resolution=args.resolution, supersample=args.supersample)
        rand = None if args.no_dr else _randomization(args)
        sheet = preview.contact_sheet(rig, tracks, args.frames, config, rand, args.seed)
        preview.write_png(sheet, Path(args.output))
        print(f'wrote {args.output} ({sheet.shape[1]}x{sheet.shape[0]})')
        if args.video:
            track = tracks[0][1]
            frames = preview.preview_frames(rig, track, config, rand, args.seed,
                                            args.video_frames)
            total = min(track.num_frames, args.video_frames or track.num_frames)
            with ProgressBar(unit='frames', label='video') as bar:
                video = preview.write_video(bar.iterate(frames, total), Path(args.video),
                                            rig.cameras[0].fps)
            print(f'wrote {video}')
    except (DataError, SensorsError, OSError, ValueError) as exc:
        print(f'simxr dataset preview: {exc}', file=sys.stderr)
        return 2
    return 0


def _bags(dataset: Path) -> list[Path]:
    from simxr_data.core.dataset import BAGS_DIR
    folder = dataset / BAGS_DIR
    if not folder.is_dir():
        raise DataError(f'{dataset} has no {BAGS_DIR}/ folder: not a dataset written by '
                        '`simxr dataset generate`')
    return sorted(p for p in folder.iterdir() if (p / 'metadata.yaml').is_file())


def _cmd_inspect(args: argparse.Namespace) -> int:
    from rosbags.highlevel import AnyReader
    from simxr_data.core.dataset import read_manifest
    dataset = Path(args.dataset)
    try:
        manifest = read_manifest(dataset) or {}
        bags = _bags(dataset)
        print(f'{dataset}: {len(bags)} bags, rig {manifest.get("rig", {}).get("name", "?")}, '
              f'complete: {manifest.get("complete")}, frames {manifest.get("frames")}')
        for split, names in manifest.get('splits', {}).items():
            print(f'  {split}: {len(names)} sequences')
        for lic, names in manifest.get('licenses', {}).items():
            print(f'  license {lic!r}: {len(names)} sequences')
        sheet_rows = []
        for bag in bags:
            with AnyReader([bag]) as reader:
                dur = (reader.end_time - reader.start_time) / 1e9
                print(f'{bag.name}: {reader.message_count} messages, {dur:.2f} s')
                for c in sorted(reader.connections, key=lambda c: c.topic):
                    rate = (c.msgcount - 1) / dur if dur > 0 and c.msgcount > 1 else 0.0
                    print(f'  {c.topic:44s} {c.msgtype:32s} {c.msgcount:6d} {rate:6.1f} Hz')
                if args.sheet:
                    sheet_rows.append(_first_views(reader))
        if args.sheet and sheet_rows:
            import numpy as np
            from simxr_data.core.preview import write_png
            width = max(r.shape[1] for r in sheet_rows)
            sheet = np.concatenate([np.pad(r, ((0, 2), (0, width - r.shape[1])))
                                    for r in sheet_rows], axis=0)
            write_png(sheet, Path(args.sheet))
            print(f'wrote {args.sheet}')
    except (DataError, SensorsError, OSError, ValueError) as exc:
        print(f'simxr dataset inspect: {exc}', file=sys.stderr)
        return 2
    return 0


def _first_views(reader: Any) -> Any:
    """Return the middle image of every image topic of a bag, side by side (mono)."""
    import numpy as np
    views = []
    for c in sorted((c for c in reader.connections if c.topic.endswith('/image_raw')),
                    key=lambda c: c.topic):
        msgs = list(reader.messages(connections=[c]))
        conn, _, raw = msgs[len(msgs) // 2]
        msg = reader.deserialize(raw, conn.msgtype)
        views.append(np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.width))
    height = max(v.shape[0] for v in views)
    return np.concatenate([np.pad(v, ((0, height - v.shape[0]), (0, 2))) for v in views], 1)


def verify_dataset(dataset: Path,
                   progress: Optional[Callable[[int, int, str], None]] = None) -> list[str]:
    """Return the problems found in a dataset folder (empty: valid); progress per bag."""
    import numpy as np
    from rosbags.highlevel import AnyReader
    from simxr_data.core.dataset import read_manifest
    from simxr_data.core.egocentric import camera_models, RenderConfig
    from simxr_sensors.core.rig_file import rig_from_dict
    manifest = read_manifest(dataset)
    if manifest is None:
        return [f'{dataset} has no manifest.json']
    rig = rig_from_dict(manifest['rig'])
    settings = manifest['settings']
    models = {c.name: c for c in camera_models(rig, RenderConfig(
        resolution=settings['resolution']))}
    prefix = settings['topic_prefix'].rstrip('/')
    problems = []
    names = {e['name'] for e in manifest['sequences']}
    bags = {b.name: b for b in _bags(dataset)}
    problems += [f'sequence {n} is in the manifest but its bag is missing'
                 for n in sorted(names - set(bags))]
    for k, (name, bag) in enumerate(sorted(bags.items())):
        if progress is not None:
            progress(k, len(bags), name)
        try:
            with AnyReader([bag]) as reader:
                topics = {c.topic: c for c in reader.connections}
                for topic, msgtype in manifest['topics'].items():
                    if topic not in topics or topics[topic].msgtype != msgtype:
                        problems.append(f'{name}: topic {topic} ({msgtype}) missing')
                last: dict[str, int] = {}
                for conn, stamp, raw in reader.messages():
                    if stamp < last.get(conn.topic, -1):
                        problems.append(f'{name}: {conn.topic} stamps go back at {stamp}')
                    last[conn.topic] = stamp
                    cam = conn.topic[len(prefix) + 1:].split('/')[0]
                    if conn.topic.endswith('/image_raw') and cam in models:
                        msg = reader.deserialize(raw, conn.msgtype)
                        m = models[cam]
                        if (msg.width, msg.height, msg.encoding) != (m.width, m.height, 'mono8'):
                            problems.append(f'{name}: {conn.topic} is {msg.width}x{msg.height} '
                                            f'{msg.encoding}, the rig says {m.width}x{m.height}')
                    elif conn.topic.endswith('/camera_info') and cam in models:
                        msg = reader.deserialize(raw, conn.msgtype)
                        info = models[cam].camera_info()
                        if not (np.allclose(msg.k, info.k) and np.allclose(msg.d, info.d)
                                and msg.distortion_model == info.distortion_model):
                            problems.append(f'{name}: {conn.topic} does not match the rig')
        except Exception as exc:  # any reader failure is a finding, not a crash
            problems.append(f'{name}: cannot read the bag: {exc}')
    return problems


def _cmd_verify(args: argparse.Namespace) -> int:
    try:
        bags = _bags(Path(args.dataset))   # not a dataset at all: a user error, not a finding
        with ProgressBar(unit='bags', label='verify') as bar:
            problems = verify_dataset(Path(args.dataset), bar.update)
            bar.update(len(bags), len(bags))
    except (DataError, SensorsError, OSError, ValueError, KeyError) as exc:
        print(f'simxr dataset verify: {exc}', file=sys.stderr)
        return 2
    for p in problems:
        print(p)
    print('OK' if not problems else f'{len(problems)} problem(s)')
    return 0 if not problems else 1


def _cmd_rigs(args: argparse.Namespace) -> int:
    from simxr_sensors.core.rig_file import available_rigs, find_rig, rig_dirs
    for name in available_rigs():
        rig = find_rig(name)
        cams = ', '.join(f'{c.name} {c.width}x{c.height}' for c in rig.cameras)
        print(f'{name}: {rig.description} [{cams}] training {rig.training_size}')
    print('searched: ' + ', '.join(str(d) for d in rig_dirs()))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``simxr dataset`` standalone (``python -m simxr_data.cli_data ...``)."""
    parser = argparse.ArgumentParser(prog='simxr')
    register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    return int(args.run(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
