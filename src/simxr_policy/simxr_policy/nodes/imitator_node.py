"""
Imitator policy node: answers every humanoid state with the trained imitator's PD targets.

Like the PD-only baseline node it subscribes ``humanoid_state`` and publishes ``pd_target``
for the same tick (lockstep or real time), and loads the same ``motions`` as the sim; the
imitator sees the state and the reference's next frame and outputs a residual over the
reference pose. ``checkpoint`` is a file written by ``simxr train imitator`` (empty: the
imitator shipped with the package; refused with a clear error if it was trained on another
humanoid or by other code).
"""

from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from simxr_msgs.msg import HumanoidState, PDTarget
from simxr_policy.core.imitator import Imitator
from simxr_policy.errors import PolicyError
from simxr_policy.nodes.convert import state_arrays
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.reference import build_library
from simxr_sim.errors import SimError
from simxr_sim.nodes.sim_node import STATE_QOS

SHIPPED_CHECKPOINT = 'imitator_procedural.safetensors'


def shipped_checkpoint() -> str:
    """Return the path of the imitator shipped in ``share/simxr_policy/checkpoints``."""
    from ament_index_python.packages import get_package_share_directory
    return str(Path(get_package_share_directory('simxr_policy')) / 'checkpoints' /
               SHIPPED_CHECKPOINT)


class ImitatorNode(Node):
    """Publish the imitator's PD targets for every state."""

    def __init__(self, **kwargs) -> None:
        super().__init__('imitator', **kwargs)
        path = str(self.declare_parameter('checkpoint', '').value) or shipped_checkpoint()
        motions = list(self.declare_parameter('motions', ['procedural:walk']).value)
        rate = float(self.declare_parameter('control_rate_hz', 30.0).value)
        height_scale = float(self.declare_parameter('height_scale', 1.0).value)
        self.policy = Imitator.load(path, HumanoidConfig(control_rate_hz=rate,
                                                         height_scale=height_scale))
        self.library = build_library(motions, rate, height_scale)
        self.errors = 0
        self.answered = 0
        self.publisher = self.create_publisher(
            PDTarget, 'pd_target', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.create_subscription(HumanoidState, 'humanoid_state', self._on_state, STATE_QOS)
        self.get_logger().info(f'imitator {path} (iteration {self.policy.meta.get("iteration")})'
                               f' on {len(motions)} motions')

    def _on_state(self, state: HumanoidState) -> None:
        try:
            track = self.library[state.motion_name]
            targets = self.policy.act(state_arrays(state), track, int(state.motion_frame))
        except (PolicyError, SimError) as exc:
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
    """Run the imitator until SIGINT/SIGTERM."""
    rclpy.init(args=args)
    node = None
    try:
        node = ImitatorNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
