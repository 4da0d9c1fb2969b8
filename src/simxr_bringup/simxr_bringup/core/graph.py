"""
Graph descriptions: which nodes to start, with which parameters and remappings.

A graph is a YAML file (the project's stand-in for a ROS 2 launch file, since ``launch`` is
not on PyPI)::

    nodes:
      - name: sim                    # node name (overrides the executable's default)
        package: simxr_sim
        executable: sim_node
        parameters: [sim.yaml]       # files: absolute, or relative to <share>/config/
        arguments: []                # extra argv before --ros-args
        remappings: {state: /humanoid/state}
        required: true               # when it exits, the whole graph stops (default true)
"""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from simxr_bringup.errors import GraphFileError
import yaml


@dataclass(frozen=True)
class NodeSpec:
    """One node of a graph."""

    name: str
    package: str
    executable: str
    parameters: tuple[str, ...] = ()
    arguments: tuple[str, ...] = ()
    remappings: tuple[tuple[str, str], ...] = ()
    required: bool = True


@dataclass(frozen=True)
class Graph:
    """The nodes to start, in order."""

    nodes: tuple[NodeSpec, ...] = field(default_factory=tuple)


_NODE_KEYS = {'name', 'package', 'executable', 'parameters', 'arguments', 'remappings',
              'required'}


def _node_from_dict(index: int, raw: Any, source: str) -> NodeSpec:
    where = f'{source}: nodes[{index}]'
    if not isinstance(raw, dict):
        raise GraphFileError(f'{where} must be a mapping with package and executable')
    unknown = set(raw) - _NODE_KEYS
    if unknown:
        raise GraphFileError(f'{where} has unknown keys {sorted(unknown)}; allowed: '
                             f'{sorted(_NODE_KEYS)}')
    for key in ('package', 'executable'):
        if not isinstance(raw.get(key), str) or not raw[key]:
            raise GraphFileError(f'{where} needs a string {key!r}')
    remappings = raw.get('remappings') or {}
    if not isinstance(remappings, dict):
        raise GraphFileError(f'{where}.remappings must map old names to new names')
    return NodeSpec(
        name=str(raw.get('name') or raw['executable']),
        package=raw['package'],
        executable=raw['executable'],
        parameters=tuple(str(p) for p in raw.get('parameters') or ()),
        arguments=tuple(str(a) for a in raw.get('arguments') or ()),
        remappings=tuple((str(k), str(v)) for k, v in remappings.items()),
        required=bool(raw.get('required', True)),
    )


def load_graph(path: Path) -> Graph:
    """Read and validate a graph file."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise GraphFileError(f'graph file {path} does not exist') from None
    except yaml.YAMLError as exc:
        raise GraphFileError(f'graph file {path} is not valid YAML: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), list):
        raise GraphFileError(f'graph file {path} needs a top-level list "nodes"')
    nodes = tuple(_node_from_dict(i, raw, str(path)) for i, raw in enumerate(data['nodes']))
    names = [n.name for n in nodes]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise GraphFileError(f'graph file {path} names nodes twice: {duplicates}')
    return Graph(nodes=nodes)
