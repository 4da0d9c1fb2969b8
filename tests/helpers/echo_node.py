"""
A node that answers each simxr_msgs/PDTarget on 'ping' with a copy on 'pong', tick + 1.

Run as its own process by tests/test_interfaces.py, to round-trip a custom message between
two processes.
"""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from simxr_msgs.msg import PDTarget


class EchoNode(Node):
    """Republish every PDTarget with its tick incremented."""

    def __init__(self) -> None:
        super().__init__('echo_node')
        self._pong = self.create_publisher(PDTarget, 'pong', 10)
        self.create_subscription(PDTarget, 'ping', self._on_ping, 10)

    def _on_ping(self, msg: PDTarget) -> None:
        msg.tick += 1
        msg.policy = f'echo({msg.policy})'
        self._pong.publish(msg)


def main() -> None:
    rclpy.init()
    node = EchoNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
