"""``simxr launch GRAPH``: start a graph of nodes and stop them together."""

import argparse
from pathlib import Path
import signal
import sys
import threading

from simxr_bringup.core.ament_index import package_share
from simxr_bringup.core.graph import load_graph
from simxr_bringup.core.launcher import Launcher, node_argv
from simxr_bringup.errors import BringupError


def resolve_graph(name_or_path: str) -> Path:
    """Return the graph file for a path, or for a name shipped in simxr_bringup/launch/."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or path.exists():
        return path
    return package_share('simxr_bringup') / 'launch' / f'{name_or_path}.yaml'


def run(args: argparse.Namespace) -> int:
    """Launch the graph until a required node exits or SIGINT/SIGTERM arrives."""
    try:
        graph = load_graph(resolve_graph(args.graph))
        if args.print:
            for spec in graph.nodes:
                print(' '.join(node_argv(spec)))
            return 0
        launcher = Launcher(graph)
        launcher.start()
    except BringupError as exc:
        print(f'simxr launch: {exc}', file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return launcher.wait(should_stop=stop.is_set)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``launch`` to the simxr command line."""
    parser = subparsers.add_parser(
        'launch', help='start a graph of nodes (a YAML graph file or a shipped graph name)')
    parser.add_argument('graph', help='graph file, or the name of one in simxr_bringup/launch')
    parser.add_argument('--print', action='store_true',
                        help='print the command line of each node and exit')
    parser.set_defaults(run=run)
