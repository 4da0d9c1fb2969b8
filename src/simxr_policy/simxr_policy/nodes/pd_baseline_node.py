"""
PD-only baseline policy node: answers every humanoid state with the next reference pose.

Subscribes ``humanoid_state`` and publishes ``pd_target`` for the same tick, so that it
drives the sim node in lockstep (or in real time). Loads the same ``motions`` as the sim.
"""

from dataclasses import dataclass

from simxr_policy.core.reference_pd import ReferencePDConfig, ReferencePDPolicy
from simxr_policy.errors import PolicyError
from simxr_policy.nodes.policy_node import PolicyNode
from simxr_ros.params import declare_config
from simxr_ros.runtime import spin_node
from simxr_sim.core.reference import build_library
from simxr_sim.core.state_cdr import StateWire
from simxr_sim.errors import SimError


@dataclass(frozen=True)
class PDBaselineNodeConfig:
    """
    The motion library of the baseline node; it must match the sim node's.

    Fields:
        motions: motion specs (the README's motion specs), as the sim node's ``motions``.
        control_rate_hz: the sim's control rate (Hz): the reference is resampled to it.
        height_scale: the humanoid's height scale, as the sim's ``humanoid.height_scale``.

    """

    motions: tuple[str, ...] = ('procedural:walk',)
    control_rate_hz: float = 30.0
    height_scale: float = 1.0


class PDBaselineNode(PolicyNode):
    """Publish the reference's next pose as the PD target of every state."""

    policy_name = ReferencePDPolicy.name

    def __init__(self, **kwargs) -> None:
        super().__init__('pd_baseline', **kwargs)
        library = declare_config(self, PDBaselineNodeConfig)
        config = declare_config(self, ReferencePDConfig)
        self.policy = ReferencePDPolicy(build_library(
            list(library.motions), library.control_rate_hz, library.height_scale), config)
        self.start()
        self.get_logger().info(f'PD-only baseline answering humanoid_state for motions: '
                               f'{", ".join(self.policy.library.names)}')

    def act(self, state: StateWire):
        """Return the reference pose ``lookahead_frames`` after the state's frame."""
        return self.policy.act(state.motion_name, int(state.motion_frame))


def main(args=None) -> None:
    """Run the baseline until SIGINT/SIGTERM."""
    spin_node(PDBaselineNode, 'pd_baseline_node', args, startup_errors=(PolicyError, SimError))


if __name__ == '__main__':
    main()
