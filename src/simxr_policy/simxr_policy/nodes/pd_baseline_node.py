"""
PD-only baseline policy node: answers every humanoid state with the next reference pose.

Subscribes ``humanoid_state`` and publishes ``pd_target`` for the same tick, so that it
drives the sim node in lockstep (or in real time). Loads the same ``motions`` as the sim.
"""

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from simxr_msgs.msg import HumanoidState, PDTarget
from simxr_policy.core.reference_pd import ReferencePDConfig, ReferencePDPolicy
from simxr_policy.errors import PolicyError
from simxr_sim.core.reference import build_library
from simxr_sim.errors import SimError
from simxr_sim.nodes.params import declare_config
from simxr_sim.nodes.runtime import spin_node
from simxr_sim.nodes.sim_node import STATE_QOS


class PDBaselineNode(Node):
    """Publish the reference's next pose as the PD target of every state."""

    def __init__(self, **kwargs) -> None:
        super().__init__('pd_baseline', **kwargs)
        motions = list(self.declare_parameter('motions', ['procedural:walk']).value)
        rate = float(self.declare_parameter('control_rate_hz', 30.0).value)
        height_scale = float(self.declare_parameter('height_scale', 1.0).value)
        config = declare_config(self, ReferencePDConfig)
        self.policy = ReferencePDPolicy(build_library(motions, rate, height_scale), config)
        self.errors = 0
        self.answered = 0
        self.publisher = self.create_publisher(
            PDTarget, 'pd_target', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(HumanoidState, 'humanoid_state', self._on_state, STATE_QOS)
        self.get_logger().info(f'PD-only baseline answering humanoid_state for motions: '
                               f'{", ".join(self.policy.library.names)}')

    def _on_state(self, state: HumanoidState) -> None:
        try:
            targets = self.policy.act(state.motion_name, int(state.motion_frame))
        except PolicyError as exc:
            self.errors += 1
            self.get_logger().error(f'cannot answer tick {state.tick}: {exc}',
                                    throttle_duration_sec=1.0)
            return
        msg = PDTarget(tick=state.tick, policy=self.policy.name,
                       targets=np.asarray(targets, dtype=float).tolist())
        msg.header.stamp = state.header.stamp
        self.publisher.publish(msg)
        self.answered += 1


def main(args=None) -> None:
    """Run the baseline until SIGINT/SIGTERM."""
    spin_node(PDBaselineNode, 'pd_baseline_node', args, startup_errors=(PolicyError, SimError))


if __name__ == '__main__':
    main()
