"""
The run loop every node executable shares: init, spin, clean shutdown (ros2/demos idiom).

SIGINT and SIGTERM end the spin (rclpy's signal handlers shut the context down); the node is
destroyed and the context shut down exactly once. A configuration error that a node raises
while it starts (one of ``startup_errors``) is printed as one line, exit status 2, instead
of a traceback: the message already says what to fix.
"""

import sys
from typing import Callable, Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def spin_node(make_node: Callable[[], Node], program: str,
              args: Optional[Sequence[str]] = None,
              startup_errors: tuple[type[BaseException], ...] = ()) -> None:
    """Create the node with ``make_node`` and spin it until shutdown."""
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except startup_errors as exc:
        print(f'{program}: {exc}', file=sys.stderr)
        raise SystemExit(2)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
