"""
``simxr eval bags --graph``: the bags of ``simxr eval bags`` scored through the ROS graph.

Each bag runs, one after the other, through its rig's evaluation graph (``quest2_eval`` or
``aria_eval``: bag player -> headset ingestion -> student <-> sim -> evaluation node, in
lockstep), each graph in a namespace of its own so that nothing of one reaches another or
anything else on the ROS domain. The evaluation node writes its episode losslessly
(``episodes.npz``); the episodes of every bag, renamed to their sequence and pooled in bag
order, give the report of ``simxr eval bags`` in the same layout (``summary``, ``per_joint``,
``motions``), so that the two ``results.json`` can be diffed: the figures are equal bit for
bit (``simxr_policy.core.student.bag_eval``'s docstring says how).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import time
from typing import Callable, Optional, Sequence

from simxr_bringup.errors import BringupError
from simxr_eval.core.aggregate import aggregate, per_joint_table, summary_table, TABLE_LEGEND
from simxr_eval.core.episode_io import load_episodes, renamed

#: The evaluation graph of each rig.
RIG_GRAPHS = {'quest2': 'quest2_eval', 'aria': 'aria_eval'}
#: Policy kinds the evaluation graphs run (their policy node is the student node).
GRAPH_KINDS = ('student', 'headset_only')
_POLL_S = 0.2


def bag_paths(paths: Sequence[Path], split: str) -> list[Path]:
    """Return the bag of every sequence ``read_inputs`` reads, in its order."""
    out = []
    for path in paths:
        manifest = Path(path) / 'manifest.json'
        if manifest.is_file():
            entries = json.loads(manifest.read_text()).get('sequences', [])
            out += [Path(path) / e['bag'] for e in entries
                    if not split or e.get('split') == split]
        else:
            out.append(Path(path))
    return out


def _motion_arg(spec: str) -> str:
    """Return a motion file given relative to this directory as an absolute path."""
    return str(Path(spec).resolve()) if Path(spec).is_file() else spec


def evaluate_bags_graph(paths: Sequence[Path], policy_name: str, out: Path, split: str = '',
                        rig_name: str = '',
                        progress: Optional[Callable[[str], None]] = None) -> dict:
    """Score ``policy_name`` on the bags through the graph; return the report (docstring)."""
    from simxr_policy.core.student.bag_eval import INPUTS, read_inputs, resolve_policy
    from simxr_policy.errors import PolicyConfigError
    from simxr_sim.core.reference import build_library
    kind, student, teacher = resolve_policy(policy_name)
    if kind not in GRAPH_KINDS:
        raise PolicyConfigError(f'--graph runs the evaluation graphs, whose policy is a '
                                f'student; {policy_name} ({kind}) is scored without ROS: '
                                'drop --graph')
    sequences, rig = read_inputs(list(paths), (16, 16), split, rig_name, student)
    if rig.name not in RIG_GRAPHS or (student.rig is not None and student.rig.name != rig.name):
        raise PolicyConfigError(f'the bags are {rig.name}, the student is for '
                                f'{student.rig.name if student.rig else "?"}; the graphs run '
                                f'{", ".join(RIG_GRAPHS)} bags with their own student')
    bags = bag_paths(paths, split)
    missing = [s.name for s in sequences if not s.motion]
    if missing:
        raise PolicyConfigError(f'sequences {missing[:3]} name no source motion (the sim '
                                'starts on it); evaluate dataset folders, whose manifests do')
    hum = teacher.env_config.humanoid
    library = build_library([s.motion for s in sequences], hum.control_rate_hz,
                            hum.height_scale)
    results = []
    for i, (seq, bag, name) in enumerate(zip(sequences, bags, library.names)):
        frames = min(seq.num_frames, library[name].num_frames)
        if progress is not None:
            progress(f'graph {i + 1}/{len(sequences)}: {seq.name} ({frames} frames)')
        folder = Path(out) / 'graph' / seq.name
        episodes = run_bag(rig.name, bag, _motion_arg(seq.motion), policy_name, frames,
                           folder, f'/eval_bags_{os.getpid()}_{i}')
        results.append(renamed(episodes[0], seq.name))
    pooled = aggregate(results)
    return {'policy': policy_name, 'policy_kind': kind, 'policy_inputs': INPUTS[kind],
            'rig': rig.name, 'bags': [str(p) for p in paths], 'split': split,
            'mode': 'graph', **pooled.as_dict(),
            'table': summary_table({policy_name: pooled.summary()}) + '\n' + TABLE_LEGEND
            + '\n\nper joint (mm):\n' + per_joint_table(pooled)}


def run_bag(rig: str, bag: Path, motion: str, policy: str, frames: int, folder: Path,
            namespace: Optional[str] = None) -> list:
    """
    Run one bag through the rig's graph in ``namespace``; return its scored episode.

    The graph's output goes to ``folder/graph.log``; every way the graph can end without
    one whole episode (a node's topics not up in time, a node ending badly, frames missing)
    raises ``BringupError`` naming the log.
    """
    from simxr_bringup.graph import Graph
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'episodes.npz').unlink(missing_ok=True)
    log = folder / 'graph.log'
    args = {'bag': str(Path(bag).resolve()), 'motion': motion, 'policy': policy, 'rig': rig,
            'frames': frames, 'report_dir': str(folder.resolve())}
    with open(log, 'w') as output, Graph(RIG_GRAPHS[rig], args=args, namespace=namespace,
                                         output=output) as graph:
        while graph.running:
            time.sleep(_POLL_S)
        bad = {name: code for name, code in graph.exits if code}
        failure = graph.failure
    name = RIG_GRAPHS[rig]
    if failure:
        raise BringupError(f'the {name} graph of {bag} did not come up: {failure}; its output '
                           f'is in {log}')
    if bad or not (folder / 'episodes.npz').is_file():
        raise BringupError(f'the {name} graph of {bag} ended '
                           f'{"badly: " + str(bad) if bad else "without a result"}; its '
                           f'output is in {log}')
    episodes = load_episodes(folder / 'episodes.npz')
    if len(episodes) != 1 or episodes[0].frames != frames:
        raise BringupError(f'the {name} graph of {bag} scored '
                           f'{[e.frames for e in episodes]} frames, not one episode of {frames}; '
                           f'its output is in {log}')
    return episodes
