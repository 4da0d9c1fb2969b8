"""
Imitator policy node: answers every humanoid state with the trained imitator's PD targets.

Like the PD-only baseline node it subscribes ``humanoid_state`` and publishes ``pd_target``
for the same tick (lockstep or real time), and loads the same ``motions`` as the sim; the
imitator sees the state and the reference's next frame and outputs a residual over the
reference pose. ``checkpoint`` is a file written by ``simxr train imitator`` (empty: the
imitator shipped with the package; refused with a clear error if it was trained on another
humanoid or by other code).
"""

from simxr_policy.core.imitator import Imitator, ImitatorNodeConfig
from simxr_policy.core.shipped import shipped_checkpoint
from simxr_policy.errors import PolicyError
from simxr_policy.nodes.convert import state_arrays
from simxr_policy.nodes.policy_node import PolicyNode
from simxr_ros.params import declare_config
from simxr_ros.runtime import spin_node
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.reference import build_library
from simxr_sim.core.state_cdr import StateWire
from simxr_sim.errors import SimError
import torch


class ImitatorNode(PolicyNode):
    """Publish the imitator's PD targets for every state."""

    policy_name = Imitator.name

    def __init__(self, **kwargs) -> None:
        super().__init__('imitator', **kwargs)
        config = declare_config(self, ImitatorNodeConfig)
        torch.set_num_threads(config.threads)
        path = config.checkpoint or str(shipped_checkpoint())
        self.policy = Imitator.load(path, HumanoidConfig(control_rate_hz=config.control_rate_hz,
                                                         height_scale=config.height_scale))
        self.library = build_library(config.motions, config.control_rate_hz,
                                     config.height_scale)
        self.checkpoint = path
        self.start()
        self.get_logger().info(f'imitator {path} (iteration {self.policy.meta.get("iteration")})'
                               f' on {len(self.library.names)} motions')

    def act(self, state: StateWire):
        """Return the imitator's PD targets for the state and its reference's next frame."""
        track = self.library[state.motion_name]
        return self.policy.act(state_arrays(state), track, int(state.motion_frame))

    def diagnostic_values(self) -> dict:
        """Name the checkpoint and its training iteration."""
        return {'checkpoint': self.checkpoint, 'iteration': self.policy.meta.get('iteration')}


def main(args=None) -> None:
    """Run the imitator until SIGINT/SIGTERM."""
    spin_node(ImitatorNode, 'imitator_node', args, startup_errors=(PolicyError, SimError))


if __name__ == '__main__':
    main()
