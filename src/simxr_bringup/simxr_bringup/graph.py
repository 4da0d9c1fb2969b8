"""
Start a graph from Python: the graphs, arguments, namespaces and readiness of ``simxr launch``.

::

    from simxr_bringup.graph import Graph

    with Graph('avatar_pd_baseline', args={'motion': 'procedural:walk:10'},
               namespace='/trial_1') as graph:
        graph.wait_ready(timeout_s=60)          # every node started and in the ROS graph
        state_topic = graph.topic('humanoid_state')   # '/trial_1/humanoid_state'
        ...                                     # talk to the graph with your own rclpy node
    # Here every node has stopped: SIGINT, then SIGTERM, then SIGKILL after grace periods,
    # also when the block raised. Nodes also get SIGTERM should this process die (SIGKILL).

``graph`` is a shipped graph's name or a YAML file; ``args`` the graph's arguments
(``simxr launch GRAPH --show-args`` lists them), as text or Python values. Errors are
``simxr_bringup.errors`` classes: ``ArgumentError`` / ``GraphFileError`` when the graph is
resolved (at construction, before anything starts), ``ReadinessError`` when ``wait_ready``
times out (naming the node, topic or node name that is missing), ``GraphExitedError`` when
the graph stopped while being waited for (a required node exited).
"""

from pathlib import Path
import sys
import threading
import time
from typing import Any, Mapping, Optional, Sequence, TextIO, Union

from simxr_bringup.core.graph import find_graph_file, GraphSpec, load_graph
from simxr_bringup.core.launcher import Launcher, LauncherConfig
from simxr_bringup.core.names import expand_topic
from simxr_bringup.core.readiness import graph_timeout_message, missing_nodes, missing_topics
from simxr_bringup.errors import BringupError, GraphExitedError, ReadinessError
from simxr_bringup.nodes.graph_probe import GraphProbe

_POLL_S = 0.05


class Graph:
    """A running graph of node processes, stopped together on ``stop()`` or on leaving ``with``."""

    def __init__(self, graph: Union[str, Path], args: Optional[Mapping[str, Any]] = None,
                 namespace: Optional[str] = None, *, output: Optional[TextIO] = sys.stdout,
                 config: LauncherConfig = LauncherConfig()) -> None:
        """
        Resolve ``graph`` with ``args`` in ``namespace``; nothing starts before ``start()``.

        ``output`` receives the nodes' output, one ``[node] line`` at a time (None: dropped);
        ``config`` the readiness timeout of ``wait_for`` nodes and the stop grace periods.
        """
        self.spec: GraphSpec = load_graph(find_graph_file(str(graph)), args, namespace)
        self._output = output
        self._config = config
        self._launcher: Optional[Launcher] = None
        self._probe: Optional[GraphProbe] = None
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._started = threading.Event()
        self._start_error: Optional[BaseException] = None
        self._status: Optional[int] = None

    # --- names ------------------------------------------------------------------------------
    @property
    def namespace(self) -> str:
        """Namespace of the graph, ``/`` by default."""
        return self.spec.namespace

    @property
    def node_names(self) -> list[str]:
        """Fully qualified names of the graph's nodes."""
        return [spec.fqn for spec in self.spec.nodes]

    def topic(self, name: str) -> str:
        """Return the absolute name of topic ``name`` in the graph's namespace."""
        return expand_topic(name, self.namespace, 'Graph.topic')

    # --- life cycle -------------------------------------------------------------------------
    def start(self) -> 'Graph':
        """Start the nodes (those with ``wait_for`` once their topics are up); return self."""
        if self._thread is not None:
            raise BringupError(f'graph {self.spec.name} was started already; make a new Graph')
        self._probe = GraphProbe()
        self._launcher = Launcher(self.spec, self._config, output=self._output,
                                  publisher_count=self._probe.publisher_count)
        # One thread spawns, supervises and stops every node: the nodes' parent-death signal
        # is tied to the thread that spawned them, and this one outlives them.
        self._thread = threading.Thread(target=self._supervise, name=f'graph {self.spec.name}',
                                        daemon=True)
        self._thread.start()
        self._started.wait()
        if self._start_error is not None:
            self._thread.join()
            self._probe.close()
            raise self._start_error
        return self

    def _supervise(self) -> None:
        try:
            self._launcher.start()
        except BaseException as exc:  # noqa: B902 - handed to the caller of start()
            self._start_error = exc
            self._launcher.stop()
            return
        finally:
            self._started.set()
        self._status = self._launcher.wait(should_stop=self._stop.is_set)

    @property
    def running(self) -> bool:
        """Whether the graph runs: from ``start()`` until it stops (asked to, or a node ended)."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def exits(self) -> list[tuple[str, int]]:
        """(node, return code) of the nodes that have exited, in order."""
        return list(self._launcher.exits) if self._launcher is not None else []

    @property
    def failure(self) -> Optional[str]:
        """Why the graph failed to come up (a node's topics timed out: one line), or None."""
        return self._launcher.failure if self._launcher is not None else None

    @property
    def processes(self) -> dict:
        """Node processes started so far, by node name (``subprocess.Popen``)."""
        return dict(self._launcher.processes) if self._launcher is not None else {}

    def wait_ready(self, timeout_s: float = 60.0, topics: Sequence[str] = ()) -> None:
        """
        Block until the graph is up.

        Up: every node started and in the ROS graph, and each of ``topics`` (relative to the
        namespace) has a publisher. Raise ``ReadinessError`` naming what is missing after
        ``timeout_s``, ``GraphExitedError`` if the graph stops meanwhile.
        """
        if self._launcher is None:
            raise BringupError(f'graph {self.spec.name} is not started; call start() or use '
                               f'"with Graph(...)"')
        wanted = [self.topic(t) for t in topics]
        deadline = time.monotonic() + timeout_s
        while True:
            if not self.running:
                raise GraphExitedError(self._ended_message())
            waiting = self._launcher.waiting
            absent = missing_nodes(self.node_names, self._probe.node_names())
            silent = missing_topics(wanted, self._probe.publisher_count)
            message = graph_timeout_message(timeout_s, waiting, silent, absent)
            if message is None:
                return
            if time.monotonic() > deadline:
                raise ReadinessError(f'graph {self.spec.name}: {message}')
            time.sleep(_POLL_S)

    def _ended_message(self) -> str:
        reason = self._launcher.failure or ', '.join(
            f'{name} exited with {code}' for name, code in self._launcher.exits) or 'stopped'
        return f'graph {self.spec.name} stopped before it was up: {reason}'

    def stop(self) -> int:
        """Stop every node (SIGINT, SIGTERM, SIGKILL) and return the graph's exit status."""
        if self._thread is None:
            return 0
        self._stop.set()
        self._thread.join()
        if self._probe is not None:
            self._probe.close()
        return self._status if self._status is not None else 1

    def __enter__(self) -> 'Graph':
        """Start the graph."""
        return self.start()

    def __exit__(self, *exc) -> None:
        """Stop the graph, whatever ended the block."""
        self.stop()
