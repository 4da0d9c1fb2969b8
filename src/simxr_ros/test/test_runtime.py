"""The shared run loop: clean shutdown on SIGINT/SIGTERM, one-line startup errors."""

from pathlib import Path
import signal
import sys

import pytest

BUSY_NODE = Path(__file__).parent / 'busy_node.py'

pytestmark = pytest.mark.graph


def _start_ready(processes, count):
    """Start ``count`` busy nodes together; return them once each spins."""
    procs = [processes.start([sys.executable, str(BUSY_NODE)]) for _ in range(count)]
    for proc in procs:
        first = proc.readline()
        assert first.strip() == 'ready', first + proc.stop()
    return procs


@pytest.mark.parametrize('signals', [[signal.SIGINT], [signal.SIGTERM],
                                     [signal.SIGINT, signal.SIGINT, signal.SIGTERM]])
def test_signals_under_load_end_the_node_cleanly(processes, signals):
    procs = _start_ready(processes, 3)
    for sig in signals:  # a second Ctrl-C or a supervisor's SIGTERM changes nothing
        for proc in procs:
            proc.process.send_signal(sig)
    for proc in procs:
        output = proc.stop()
        assert proc.process.returncode == 0, output
        assert 'Traceback' not in output and 'Error' not in output, output
        assert 'received' in output  # finish ran after the spin, before destroy_node


def test_a_burst_of_signals_does_not_hang_the_node(processes):
    """
    Signals that land inside the handler of the one before must not hang the node.

    A handler that took a lock (``threading.Event.set``) deadlocked here about one run in
    five.
    """
    for _ in range(3):
        (proc,) = _start_ready(processes, 1)
        for i in range(300):
            if proc.process.poll() is not None:
                break
            proc.process.send_signal(signal.SIGTERM if i % 2 else signal.SIGINT)
        output = proc.wait_output(timeout=30)
        assert proc.process.returncode == 0, output


def test_until_ends_the_spin(processes):
    proc = processes.start([sys.executable, str(BUSY_NODE), '--count', '20'])
    output = proc.wait_output(timeout=60)
    assert proc.process.returncode == 0, output
    assert 'received 2' in output


@pytest.mark.parametrize('extra, message', [
    (['--fail'], 'busy_node: busy_node cannot start: --fail was given'),
    (['--ros-args', '-p', 'x:='], 'busy_node: bad command line or parameter file'),
    (['--ros-args', '--params-file', '/nonexistent/params.yaml'],
     'busy_node: bad command line or parameter file'),
])
def test_startup_errors_are_one_line_and_exit_2(processes, extra, message):
    proc = processes.start([sys.executable, str(BUSY_NODE), *extra])
    output = proc.wait_output(timeout=60)
    assert proc.process.returncode == 2, output
    assert message in output and 'Traceback' not in output, output
