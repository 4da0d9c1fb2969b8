"""Unit tests of the robot descriptions, the MJCF builder, retargeting and the sim robot."""

import numpy as np
import pytest
from simxr_sim.core.motion import motion as motion_lib
from simxr_sim.core.motion.rotations import mat_to_quat
from simxr_sim.core.reference import build_library
from simxr_teleop.core.retarget import RetargetConfig, Retargeter, RobotKinematics
from simxr_teleop.core.robot import available_robots, description_path, load_description
from simxr_teleop.core.robot_model import build_model, ModelOptions
from simxr_teleop.core.sim_robot import SimRobot
from simxr_teleop.errors import RetargetError, RobotDescriptionError
import yaml


@pytest.fixture(scope='module')
def reach():
    """Return a reaching motion of the avatar (arms, trunk and legs move) at 30 Hz."""
    spec = 'procedural:reach:3'
    return build_library([spec], 30.0)[spec]


def test_shipped_robots_build():
    assert {'g1_23dof', 'h1'} <= set(available_robots())
    g1 = load_description('g1_23dof')
    assert len(g1.joints) == 23
    model = build_model(g1)
    assert model.nq == 7 + 23 and model.nv == 6 + 23
    assert 30 < float(np.sum(model.body_mass)) < 40   # G1: about 35 kg
    for j in g1.joints:
        assert j.lower < j.upper and j.velocity > 0 and j.effort > 0
    knee = next(j for j in g1.joints if j.name == 'left_knee_joint')
    assert (knee.effort, knee.velocity) == (139.0, 20.0)
    h1 = load_description('h1')
    assert len(h1.joints) == 19
    sim = build_model(h1, ModelOptions(base='mocap', actuators=True))
    assert sim.nu == 19 and sim.nmocap == 1


def test_bad_descriptions_say_what_is_wrong(tmp_path):
    with pytest.raises(RobotDescriptionError, match='shipped robots'):
        load_description('no_such_robot')
    path = tmp_path / 'bad.yaml'
    data = yaml.safe_load(description_path('g1_23dof').read_text())
    data['bodies'][1]['joint']['range'] = [1.0, -1.0]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RobotDescriptionError, match='lower < upper'):
        load_description(str(path))
    data = yaml.safe_load(description_path('g1_23dof').read_text())
    data['key_points'][0]['site'] = 'nowhere'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RobotDescriptionError, match="unknown site 'nowhere'"):
        load_description(str(path))


@pytest.mark.parametrize('robot', ['g1_23dof', 'h1'])
def test_retarget_accuracy_limits_and_smoothness(robot, reach):
    desc = load_description(robot)
    retargeter = Retargeter(desc)
    lower, upper = retargeter.driven.lower, retargeter.driven.upper
    errors, previous, steps = [], None, []
    for f in range(reach.num_frames):
        result = retargeter.retarget(reach.body_pos[f], reach.body_quat[f])
        q = result.joint_positions
        assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
        if previous is not None:
            steps.append(np.max(np.abs(q - previous)))
        previous = q
        errors.append(result.position_errors)
    # Hands and feet within 2 cm on average (head: the robots lack waist pitch; looser).
    for name in ('left_hand', 'right_hand', 'left_foot', 'right_foot'):
        assert np.mean([e[name] for e in errors[1:]]) < 0.02, name
    assert np.mean([e['pelvis'] for e in errors[1:]]) < 0.005
    # Smooth: no joint moves more than 0.3 rad between 30 Hz frames.
    assert max(steps) < 0.3


def test_retarget_rejects_bad_input(reach):
    retargeter = Retargeter(load_description('g1_23dof'))
    pos = reach.body_pos[0].copy()
    pos[5, 1] = np.nan
    with pytest.raises(RetargetError, match='NaN'):
        retargeter.retarget(pos, reach.body_quat[0])
    with pytest.raises(RetargetError, match='24 body poses'):
        retargeter.retarget(pos[:10], reach.body_quat[0][:10])


def test_kinematic_mapping_reads_elbow_and_waist():
    desc = load_description('g1_23dof')
    retargeter = Retargeter(desc, RetargetConfig())
    rest = motion_lib.rest_motion(num_frames=1, fps=30.0)
    pos, rot = motion_lib.fk(rest)
    ref = retargeter.posture_reference(pos[0], mat_to_quat(rot)[0])
    names = desc.joint_names
    # T-pose: nearly straight elbows (G1 joint angle pi/2; SMPL's rest elbows bend a
    # little), no waist twist, straight knees.
    assert ref[names.index('left_elbow_joint')] == pytest.approx(1.5708, abs=0.2)
    assert ref[names.index('waist_yaw_joint')] == pytest.approx(0.0, abs=1e-6)
    assert ref[names.index('left_knee_joint')] == pytest.approx(0.0, abs=0.2)


def test_sim_robot_tracks_a_trajectory():
    desc = load_description('g1_23dof')
    robot = SimRobot(desc)
    goal = desc.pose_vector(desc.nominal_pose, desc.joint_names)
    robot.command(desc.joint_names, [0.5], [goal])
    robot.step(1.0)
    np.testing.assert_allclose(robot.positions, goal, atol=2e-3)
    kin = RobotKinematics(desc)
    sites = kin.sites(robot.positions)
    assert sites['head'][2] > sites['pelvis'][2] > sites['left_foot'][2]
