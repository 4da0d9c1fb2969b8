"""
The sim node's CPU per control tick, before and after, side by side in one run.

A ``SimNode`` (lockstep, default outputs: /clock, humanoid_state, reference_pose,
/joint_states, /tf and avatar_markers) is built in each of two processes, one running the
code of git revision ``--before`` and one the working tree, on a private ROS domain with no
subscriber. Each round steps ``--ticks`` ticks and publishes every state as the node does;
the rounds alternate between the two processes, so other load on the machine falls on both
alike. Per tick it prints the median and p99 of the thread CPU time (``time.thread_time``,
the figure least bent by other load) of the physics step and of the outputs (conversion to
messages and publishing), and the ratio of the medians to ``--before``. Each
``--variant LABEL=NAME=VALUE[,NAME=VALUE...]`` adds a working-tree process with those node
parameters (booleans as true/false), e.g. ``quiet=publish_tf=false,publish_markers=false``.

Usage: python bench/bench_sim_outputs.py [--before REV] [--ticks 200] [--rounds 6]
           [--variant LABEL=NAME=VALUE,...]
"""

import argparse
import os
from pathlib import Path
import statistics
import tempfile

import numpy as np
from side_by_side import source_tree, TreeProcess

_CHILD = r"""
import json, os, sys, time
import rclpy
from rclpy.parameter import Parameter
from simxr_sim.nodes.sim_node import SimNode

rclpy.init()
params = json.loads(sys.argv[1])['params']
node = SimNode(parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
state = node.loop.physics.read_state()
print(json.dumps({'ready': True}), flush=True)
for line in sys.stdin:
    ticks = json.loads(line)['ticks']
    if not ticks:
        break
    step, outputs = [], []
    for _ in range(ticks):
        t0 = time.thread_time()
        state = node.loop.step()
        t1 = time.thread_time()
        node._publish(state)
        t2 = time.thread_time()
        step.append(t1 - t0)
        outputs.append(t2 - t1)
    print(json.dumps({'step': step, 'outputs': outputs}), flush=True)
node.destroy_node()
rclpy.shutdown()
"""


def _variant(text: str) -> tuple[str, dict]:
    """Return (label, parameters) of ``LABEL=NAME=VALUE[,NAME=VALUE...]``."""
    label, _, sets = text.partition('=')
    params = {}
    for item in filter(None, sets.split(',')):
        name, _, value = item.partition('=')
        if not name or not value:
            raise SystemExit(f'--variant {text!r}: write LABEL=NAME=VALUE[,NAME=VALUE...]')
        params[name] = {'true': True, 'false': False}.get(value.lower(), value)
    return label, params


def _ms(values: list[float], q: float) -> float:
    return 1e3 * float(np.quantile(values, q))


def main() -> int:
    """Run both trees in alternating rounds; print the table."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--before', default='HEAD', help='git revision of the baseline')
    p.add_argument('--ticks', type=int, default=200, help='ticks per round')
    p.add_argument('--rounds', type=int, default=6, help='rounds per tree (first dropped)')
    p.add_argument('--variant', action='append', default=[],
                   help='LABEL=NAME=VALUE,...: the working tree with node parameters')
    args = p.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', '87')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / 'child.py'
        script.write_text(_CHILD)
        before, after = source_tree(args.before, Path(tmp)), source_tree('worktree', Path(tmp))
        rows = [(f'before ({args.before})', before, {}), ('after', after, {})]
        rows += [(label, after, params) for label, params in map(_variant, args.variant)]
        labels = [label for label, _, _ in rows]
        children = [TreeProcess(script, tree, {'params': params}) for _, tree, params in rows]
        results = [{'step': [], 'outputs': []} for _ in children]
        try:
            for r in range(args.rounds):
                for child, acc in zip(children, results):
                    out = child.run(args.ticks)
                    if r:
                        for key in acc:
                            acc[key] += out[key]
        finally:
            for child in children:
                child.close()
    print(f'{args.ticks} ticks x {args.rounds - 1} rounds per tree, interleaved; load average '
          f'{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; thread CPU ms per tick')
    print(f'| {"tree":<18} | {"step p50":>8} | {"step p99":>8} | {"outputs p50":>11} | '
          f'{"outputs p99":>11} | {"outputs x":>9} |')
    print('|' + '|'.join('-' * (w + 2) for w in (18, 8, 8, 11, 11, 9)) + '|')
    base = statistics.median(results[0]['outputs'])
    for label, acc in zip(labels, results):
        print(f'| {label:<18} | {_ms(acc["step"], 0.5):8.2f} | {_ms(acc["step"], 0.99):8.2f} '
              f'| {_ms(acc["outputs"], 0.5):11.2f} | {_ms(acc["outputs"], 0.99):11.2f} | '
              f'{base / statistics.median(acc["outputs"]):8.2f}x |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
