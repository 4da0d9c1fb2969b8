"""
Pytest fixtures shared by every test: private ROS domains, contexts, executors, processes.

Every graph test gets its own ROS domain (``ROS_DOMAIN_ID``) with discovery limited to this
machine, its own rclpy context, and nodes that are always destroyed, so tests neither see
each other nor leave processes behind.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from typing import Callable, Iterator, Sequence

import pytest

# Domain ids 1..100: spread by process id so that concurrent pytest runs rarely collide.
_domain_counter = itertools.count()


def next_domain_id() -> int:
    """Return a domain id for one test: distinct within this run, spread across runs."""
    return 1 + (os.getpid() * 7 + next(_domain_counter)) % 100


def wait_for(predicate: Callable[[], bool], timeout: float = 10.0, period: float = 0.01,
             message: str = 'condition') -> None:
    """Poll ``predicate`` until it holds; raise ``TimeoutError`` naming ``message``."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out after {timeout:.1f} s waiting for {message}')
        time.sleep(period)


class Spinner:
    """
    One executor spinning a set of nodes in a background thread.

    Single-threaded, as ``rclpy.spin`` runs each node executable: rclpy's multi-threaded
    executor starved the timers of the teleop graph on this 2-core machine (a 50 Hz bridge ran
    10 cycles in 4 s), which is not how the nodes run in production.
    """

    def __init__(self, context) -> None:
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=context)
        self._nodes = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        # Our own loop, not executor.spin(): close() ends it before the executor is shut
        # down, because Jazzy's shutdown() destroys its guard condition without waiting for
        # a spin in progress (which then fails on the destroyed handle).
        from rclpy.executors import ExternalShutdownException
        with contextlib.suppress(ExternalShutdownException):
            while not self._stop.is_set() and self.executor.context.ok():
                self.executor.spin_once(timeout_sec=0.05)

    def add(self, node):
        """Spin ``node`` from now on; return it."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self) -> None:
        """Stop spinning, wait for the spin thread, then destroy every node added."""
        self._stop.set()
        self._thread.join(timeout=10.0)  # no callback may run on a node being destroyed
        self.executor.shutdown(timeout_sec=5.0)
        for node in self._nodes:
            node.destroy_node()


class NodeProcess:
    """
    A node (or any ROS program) run as a subprocess in the test's domain.

    Its output is read all the time by a thread: a process whose pipe nobody reads blocks in
    its next log call once the pipe's 64 KiB are full (a chatty trainer did, mid-test).
    """

    def __init__(self, argv: Sequence[str], env: dict[str, str]) -> None:
        self.argv = list(argv)
        self.process = subprocess.Popen(
            self.argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True)
        self._lines: queue.Queue[str] = queue.Queue()
        self._output: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            self._output.append(line)
            self._lines.put(line)

    def readline(self, timeout: float = 60.0) -> str:
        """Return the next line of output ('' if the process ends or none comes in time)."""
        try:
            return self._lines.get(timeout=timeout)
        except queue.Empty:
            return ''

    def output(self) -> str:
        """Return the output so far."""
        return ''.join(self._output)

    def wait_output(self, timeout: float) -> str:
        """Wait for the process to end by itself and return its output (TimeoutExpired)."""
        self.process.wait(timeout=timeout)
        self._reader.join(timeout=10.0)
        return self.output()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> str:
        """Signal the process, wait for it (kill it if it hangs) and return its output."""
        if self.process.poll() is None:
            self.process.send_signal(sig)
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()
        self._reader.join(timeout=10.0)
        return self.output()


def python_argv(*args: str) -> list[str]:
    """Argv that runs this interpreter (the venv's) with ``args``."""
    return [sys.executable, *args]


@contextlib.contextmanager
def ros_env(domain_id: int) -> Iterator[dict[str, str]]:
    """Set this process's ROS domain for the duration; yield the env for subprocesses."""
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    try:
        yield dict(os.environ)
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


@pytest.fixture
def ros_domain():
    """Give this test a private ROS domain; yield the env dict for subprocesses."""
    with ros_env(next_domain_id()) as env:
        yield env


@pytest.fixture
def ros_context(ros_domain):
    """Yield an rclpy context initialized in the test's private domain, always shut down."""
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_domain['ROS_DOMAIN_ID']))
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


@pytest.fixture
def spinner(ros_context):
    """Spin in-process nodes in the background; destroy them after the test."""
    spin = Spinner(ros_context)
    try:
        yield spin
    finally:
        spin.close()


@pytest.fixture
def processes(ros_domain):
    """Start node subprocesses with ``processes.start(argv)``; all are stopped after."""
    started: list[NodeProcess] = []

    class _Launcher:
        env = ros_domain

        @staticmethod
        def start(argv, extra_env=None) -> NodeProcess:
            env = dict(ros_domain, **(extra_env or {}))
            proc = NodeProcess(argv, env)
            started.append(proc)
            return proc

    try:
        yield _Launcher
    finally:
        for proc in started:
            proc.stop()


@pytest.fixture(name='wait_for')
def wait_for_fixture():
    """Return the ``wait_for(predicate, timeout, message=...)`` helper."""
    return wait_for
