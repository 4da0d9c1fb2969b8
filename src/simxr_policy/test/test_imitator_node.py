"""Graph test: the sim node driven in lockstep by the imitator node from a checkpoint."""

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from simxr_msgs.msg import HumanoidState, PDTarget
from simxr_policy.core.train import train
from simxr_policy.nodes.imitator_node import ImitatorNode
from simxr_sim.nodes.sim_node import SimNode, STATE_QOS

pytestmark = pytest.mark.graph


def test_imitator_drives_the_sim(spinner, wait_for, tmp_path, tiny_config):
    result = train(tiny_config, tmp_path / 'run', progress=lambda s: None)
    context = spinner.executor.context
    motions = ['procedural:walk:1']
    policy = spinner.add(ImitatorNode(context=context, parameter_overrides=[
        Parameter('checkpoint', value=str(result.checkpoint)),
        Parameter('motions', value=motions)]))
    client = spinner.add(Node('imitator_client', context=context))
    states, targets = [], []
    client.create_subscription(HumanoidState, 'humanoid_state', states.append, STATE_QOS)
    client.create_subscription(PDTarget, 'pd_target', targets.append, 10)
    spinner.add(SimNode(context=context, parameter_overrides=[
        Parameter('motions', value=motions), Parameter('publish_markers', value=False)]))
    wait_for(lambda: len(states) >= 6, timeout=20.0, message='six lockstep ticks')
    assert policy.answered >= 5 and policy.errors == 0
    assert targets[0].policy == 'imitator' and len(targets[0].targets) == 69
    assert [s.tick for s in states[:6]] == list(range(6))
