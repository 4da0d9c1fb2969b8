"""
What every policy node shares: humanoid_state in, pd_target out, counts on /diagnostics.

A policy node answers each ``simxr_msgs/HumanoidState`` with a ``simxr_msgs/PDTarget`` for
the same tick (so it drives the sim node in lockstep or in real time). States are taken as
their CDR bytes and read by ``simxr_sim.core.state_cdr`` (``StateWire``: the message's fields
as arrays), not turned into 48 nested Python messages each tick. A state it cannot act
on (unknown motion, NaN, wrong sizes) is answered with nothing, logged (throttled) and
counted; the node keeps running. ``/diagnostics`` reports the counts at 1 Hz.
"""

from typing import Sequence

import numpy as np
from rclpy.node import Node
from simxr_msgs.msg import HumanoidState, PDTarget
from simxr_policy.errors import PolicyError
from simxr_ros import diagnostics
from simxr_ros.qos import COMMAND_QOS, STATE_QOS
from simxr_ros.stamps import stamp_msg
from simxr_sim.core.state_cdr import decode_state, StateWire
from simxr_sim.errors import SimError


class PolicyNode(Node):
    """Base of the policy nodes: subclasses implement ``act`` and set ``policy_name``."""

    policy_name = 'policy'

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.answered = 0
        self.errors = 0
        self.last_error = ''
        self.publisher = self.create_publisher(PDTarget, 'pd_target', COMMAND_QOS)
        self.diagnostics = diagnostics.DiagnosticsPublisher(self)
        self.create_timer(1.0, self._publish_diagnostics)

    def start(self) -> None:
        """Subscribe once the subclass is ready to act."""
        self.create_subscription(HumanoidState, 'humanoid_state', self._on_state_bytes,
                                 STATE_QOS, raw=True)

    def act(self, state: StateWire) -> Sequence[float]:
        """Return the 69 PD targets (rad) for ``state``; raise PolicyError/SimError if unable."""
        raise NotImplementedError

    def diagnostic_values(self) -> dict:
        """Extra key-values of this policy for /diagnostics."""
        return {}

    def command_stamp(self, state: StateWire):
        """
        Stamp of the command answering ``state``: that of the newest input it was made from.

        A policy of the humanoid state alone answers with the state's stamp; one that reads a
        sensor gives that sensor's stamp, so the sim can tell how old the input of a command
        is when it applies it.
        """
        return stamp_msg(state.stamp_ns)

    def _on_state_bytes(self, data: bytes) -> None:
        try:
            state = decode_state(data)
        except SimError as exc:
            self.errors += 1
            self.last_error = str(exc)
            self.get_logger().error(str(exc), throttle_duration_sec=1.0)
            return
        self._on_state(state)

    def _on_state(self, state: StateWire) -> None:
        try:
            targets = np.asarray(self.act(state), dtype=float)
        except (PolicyError, SimError) as exc:
            self.errors += 1
            self.last_error = str(exc)
            self.get_logger().error(f'cannot answer tick {state.tick}: {exc}',
                                    throttle_duration_sec=1.0)
            return
        msg = PDTarget(tick=state.tick, policy=self.policy_name, targets=targets.tolist())
        msg.header.stamp = self.command_stamp(state)
        self.publisher.publish(msg)
        self.answered += 1

    def _publish_diagnostics(self) -> None:
        values = {'answered': self.answered, 'errors': self.errors,
                  'last_error': self.last_error, **self.diagnostic_values()}
        self.diagnostics.publish(diagnostics.status(
            f'{self.get_name()}: policy', self.policy_name,
            diagnostics.WARN if self.errors else diagnostics.OK,
            f'{self.answered} states answered, {self.errors} rejected', values))
