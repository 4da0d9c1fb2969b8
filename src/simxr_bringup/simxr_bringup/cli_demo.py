"""
``simxr demo``: the mission end to end, from a headset stream to a scored simulated avatar.

1. Renders (once, cached in ``OUT/cache/<rig>/<clip>-<digest>/``) a headset bag of a short
   real clip shipped with the package (``clips/``, Bandai val split, CC BY-NC 4.0) with the rig's
   cameras: monochrome fisheye views, the headset pose, the ground truth.
2. Runs the ``<rig>_eval`` graph in lockstep: bag player -> headset ingestion -> the shipped
   student <-> sim node -> evaluation node (``--policy imitator`` or ``pd_baseline``, which
   need the reference motion instead of the headset, are scored on the same bag by the same
   code without ROS).
3. Prints the metrics and writes ``report.json`` (``policy``, ``policy_inputs``, ``rig``,
   ``summary``), ``report.md``, ``demo.png`` (error per joint, head trajectory avatar vs
   headset, error over time) and ``demo.mp4`` (the views, the avatar, the reference).

Ctrl-C stops the graph cleanly; the evaluation node still writes what it scored.
"""

import argparse
import hashlib
import json
from pathlib import Path
import sys
import time

import numpy as np
from simxr_bringup.core import demo_report
from simxr_bringup.core.clips import DEMO_CLIP, resolve_clip
from simxr_bringup.errors import BringupError
from simxr_bringup.eval_graph import RIG_GRAPHS, run_bag
from simxr_eval.core.criteria import headset_on_head

OFFLINE = ('imitator', 'pd_baseline')


def render_bag(clip: Path, rig: str, cache: Path) -> Path:
    """
    Return the clip's headset bag for ``rig`` (rendered on first use, then cached).

    The cache is keyed by the clip's bytes, so a clip that changed (a re-import, a new
    release of the shipped clips) is rendered again instead of served stale.
    """
    from simxr_data.core.dataset import DatasetConfig, generate
    digest = hashlib.sha256(clip.read_bytes()).hexdigest()[:12]
    folder = cache / rig / f'{clip.stem}-{digest}'
    bag = folder / 'bags' / clip.stem
    if not bag.is_dir():
        print(f'demo: rendering the {rig} headset views of {clip.stem} (once; cached in '
              f'{folder})', flush=True)
        generate([str(clip)], folder, DatasetConfig(rig=rig, splits=(0.0, 1.0, 0.0)))
    return bag


def run_graph(rig: str, bag: Path, clip: Path, policy: str, frames: int, out: Path) -> None:
    """Run the rig's eval graph on ``bag`` until the evaluation has every frame."""
    print(f'demo: {RIG_GRAPHS[rig]} graph (lockstep): bag player -> headset ingestion -> '
          f'student {policy} <-> sim -> evaluation, {frames} frames; its output: '
          f'{out / "graph.log"}', flush=True)
    start = time.monotonic()
    run_bag(rig, bag, str(clip.resolve()), policy, frames, out)
    print(f'demo: graph done in {time.monotonic() - start:.0f} s', flush=True)


def run(args: argparse.Namespace) -> int:
    """Render (cached), evaluate and report; 0, 2 on a user error, 1 if the graph failed."""
    from simxr_policy.core.student.bag_eval import evaluate_bags, INPUTS, resolve_policy
    from simxr_policy.core.student.data import read_bag
    from simxr_sensors.core.rig_file import find_rig
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    policy = args.policy or args.rig
    clip = resolve_clip(args.clip)
    kind, student, _ = resolve_policy(policy)
    bag = render_bag(clip, args.rig, out / 'cache')
    rig = find_rig(args.rig)
    seq = read_bag(bag, rig, (60, 80) if rig.name == 'quest2' else (80, 60), clip.stem,
                   str(clip))
    (out / 'results.json').unlink(missing_ok=True)
    if policy in OFFLINE:
        mode = 'without ROS (the policy reads the reference motion, not the headset)'
        report = evaluate_bags([bag.parent.parent], policy)
        results = {k: report[k] for k in ('summary', 'per_joint', 'motions')}
        trajectory = None
    else:
        mode = 'through ROS, lockstep'
        try:
            run_graph(args.rig, bag, clip, policy, seq.num_frames, out)
        except KeyboardInterrupt:
            print('demo: interrupted; reporting what was scored', file=sys.stderr)
        if not (out / 'results.json').is_file():
            raise BringupError('the evaluation wrote no results; the output of the graph is '
                               f'in {out / "graph.log"}')
        results = json.loads((out / 'results.json').read_text())
        with np.load(out / 'trajectories.npz') as z:
            trajectory = {k[:-2]: z[k] for k in z.files if k.endswith('_0')}
    paths = _outputs(results, trajectory, seq, rig, out, policy, INPUTS[kind], clip.stem,
                     mode, args.no_video)
    print('demo: wrote ' + ', '.join(str(p) for p in paths))
    return 0


def _outputs(results, trajectory, seq, rig, out, policy, inputs, clip, mode, no_video):
    json_path, md_path, table = demo_report.write_report(results, out, policy, inputs,
                                                         rig.name, clip, mode)
    print()
    demo_report.print_tables(results, table)
    paths = [json_path, md_path]
    if trajectory is not None:
        n = len(trajectory['sim_pos'])
        mount = np.asarray(rig.head_offset.translation)
        sim_head = headset_on_head(trajectory['sim_pos'], trajectory['sim_quat'], mount)
        paths.append(demo_report.plot(trajectory['sim_pos'], seq.ref_pos[:n],
                                      seq.headset.pos[:n], sim_head, results['per_joint'],
                                      out / 'demo.png', f'{policy} on {clip} ({rig.name})'))
        if not no_video:
            from simxr_policy.core.student.video import write_videos
            traj = {seq.name: {'root_pos': trajectory['sim_pos'][:, 0],
                               'root_quat': trajectory['sim_quat'][:, 0],
                               'hinges': trajectory['hinges']}}
            video = write_videos([seq], traj, _humanoid(), rig, out, policy)[0]
            paths.append(video.rename(out / 'demo.mp4'))
    return paths


def _humanoid():
    from simxr_sim.core.humanoid.model import HumanoidConfig
    return HumanoidConfig()


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``demo`` to the simxr command line."""
    parser = subparsers.add_parser('demo', help='a headset stream in, a scored avatar out')
    parser.add_argument('--rig', choices=sorted(RIG_GRAPHS), default='quest2',
                        help='the headset: quest2 (four views) or aria (two)')
    parser.add_argument('--policy', default='',
                        help="the rig's shipped student (default), headset_only, imitator, "
                        'pd_baseline, or a student checkpoint')
    parser.add_argument('--clip', default=DEMO_CLIP,
                        help='a shipped clip (see clips/README.md) or a motion .npz')
    parser.add_argument('--out', default='out/demo', help='folder of the report')
    parser.add_argument('--no-video', action='store_true', help='skip the video')
    parser.set_defaults(run=run)
