"""The SMPL humanoid model: structure, masses, ranges, rest pose, scaling, accessors."""

import mujoco
import numpy as np
import pytest
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.accessors import HumanoidAccessor
from simxr_sim.core.humanoid.model import (
    build_model, fingerprint, FLOOR_NAME, FRONT_CAMERA, HumanoidConfig, TRACK_CAMERA)
from simxr_sim.errors import ConfigError


@pytest.fixture(scope='module')
def model():
    return build_model()


def _rest(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data, HumanoidAccessor(model, data)


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)]['xyz'.index(axis)]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def test_structure(model):
    assert model.nbody == smpl.NUM_BODIES + 1  # plus the world
    assert [model.body(n).name for n in smpl.BODY_NAMES] == list(smpl.BODY_NAMES)
    assert model.njnt == 1 + smpl.NUM_DOF
    assert model.jnt_type[model.joint('Pelvis').id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.nq == 7 + 69 and model.nv == 6 + 69 and model.nu == 69
    for j, name in enumerate(smpl.HINGE_NAMES):
        joint = model.joint(name)
        assert joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_array_equal(joint.axis, np.eye(3)['xyz'.index(name[-1])])
        half = smpl.JOINT_RANGES[j // 3, j % 3]
        np.testing.assert_allclose(joint.range, [-half, half])
        assert 0.01 <= joint.armature[0] <= 0.02
    np.testing.assert_allclose(model.actuator_forcerange[:, 1],
                               np.repeat(smpl.TORQUE_LIMIT, 3))
    np.testing.assert_allclose(model.actuator_gainprm[:, 0], np.repeat(smpl.KP, 3))
    np.testing.assert_allclose(model.actuator_biasprm[:, 2], -np.repeat(smpl.KD, 3))


def test_masses(model):
    masses = np.array([model.body(n).mass[0] for n in smpl.BODY_NAMES])
    np.testing.assert_allclose(masses, smpl.MASSES, rtol=0.01)
    assert 71.0 < masses.sum() < 74.0


def test_scene(model):
    floor = model.geom(FLOOR_NAME)
    assert floor.type[0] == mujoco.mjtGeom.mjGEOM_PLANE and floor.size[2] >= 1.0
    assert model.vis.quality.offsamples == 0
    assert not model.light_castshadow.any()
    assert model.camera(TRACK_CAMERA).id >= 0 and model.camera(FRONT_CAMERA).id >= 0
    assert model.nexclude == len(smpl.CONTACT_EXCLUSIONS)
    assert np.isclose(model.opt.gravity[2], -9.81)


def test_rest_pose_stands_on_floor(model):
    data, named = _rest(model)
    np.testing.assert_allclose(named.body_quat(), np.tile([1.0, 0, 0, 0], (24, 1)))
    head = named.head_pos()[2]
    crown = head + smpl.GEOMS[smpl.body_index('Head')][1][0]
    assert 1.45 < head < 1.56 and 1.6 < crown < 1.75
    contacts = named.floor_contacts()
    assert contacts.any()
    touching = {smpl.BODY_NAMES[i] for i in np.flatnonzero(contacts)}
    assert touching <= set(smpl.FOOT_BODIES)


@pytest.mark.parametrize('scale', [0.9, 1.1])
def test_height_scale(model, scale):
    _, ref = _rest(model)
    scaled = build_model(HumanoidConfig(height_scale=scale))
    _, named = _rest(scaled)
    np.testing.assert_allclose(named.body_pos(), scale * ref.body_pos(), atol=1e-12)
    np.testing.assert_allclose(scaled.body_mass[1:].sum(), scale ** 3 * model.body_mass[1:].sum())
    assert named.floor_contacts().any()


def test_rotation_convention(model):
    """A body's local rotation is Rx(qx) Ry(qy) Rz(qz) with world-aligned rest frames."""
    data, named = _rest(model)
    q = np.zeros(69)
    angles = np.array([0.3, -0.5, 0.8])
    b = smpl.body_index('L_Shoulder')
    q[3 * (b - 1):3 * b] = angles
    named.set_pose(np.array([0, 0, 1.0]), np.array([1.0, 0, 0, 0]), q)
    mujoco.mj_forward(model, data)
    expected = _rot('x', angles[0]) @ _rot('y', angles[1]) @ _rot('z', angles[2])
    np.testing.assert_allclose(named.body_mat()[b], expected, atol=1e-12)
    np.testing.assert_allclose(named.joint_pos(), q)


def test_velocities_match_mujoco(model):
    data, named = _rest(model)
    rng = np.random.default_rng(1)
    named.set_pose(np.array([0.1, 0.2, 1.0]), np.array([0.9, 0.1, -0.2, 0.3]),
                   rng.uniform(-0.5, 0.5, 69))
    named.set_velocity(np.array([0.5, -0.2, 0.1]), np.array([0.3, 0.4, -1.0]),
                       rng.normal(size=69))
    mujoco.mj_forward(model, data)
    lin, ang = named.body_velocities()
    res = np.zeros(6)
    for i, body in enumerate(named.body_ids):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, body, res, 0)
        np.testing.assert_allclose(lin[i], res[3:], atol=1e-10)
        np.testing.assert_allclose(ang[i], res[:3], atol=1e-10)
    root_lin, root_ang = named.root_velocity()
    np.testing.assert_allclose(root_lin, [0.5, -0.2, 0.1])
    np.testing.assert_allclose(root_ang, [0.3, 0.4, -1.0], atol=1e-12)


def test_config_validation_and_fingerprint():
    with pytest.raises(ConfigError, match='whole number'):
        HumanoidConfig(physics_dt=1 / 100)
    with pytest.raises(ConfigError, match='height_scale'):
        HumanoidConfig(height_scale=3.0)
    assert HumanoidConfig(physics_dt=1 / 120).substeps == 4
    assert HumanoidConfig().substeps == 8
    base = fingerprint(HumanoidConfig())
    assert base == fingerprint(HumanoidConfig()) and len(base) == 16
    assert base != fingerprint(HumanoidConfig(kp_scale=1.1))
