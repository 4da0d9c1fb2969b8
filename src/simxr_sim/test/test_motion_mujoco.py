"""The motion library's kinematics against MuJoCo's, on the humanoid from core.humanoid.model."""

import numpy as np
import pytest
from simxr_sim.core import motion as mo
from simxr_sim.core.humanoid import smpl

mujoco = pytest.importorskip('mujoco')
model_mod = pytest.importorskip('simxr_sim.core.humanoid.model')


@pytest.mark.parametrize('height_scale', [1.0, 1.1])
def test_fk_matches_mujoco(height_scale):
    model = model_mod.build_model(model_mod.HumanoidConfig(height_scale=height_scale))
    data = mujoco.MjData(model)
    m = mo.generate(mo.ProceduralConfig(kind='squat', duration=1.0, seed=2,
                                        height_scale=height_scale))
    rng = np.random.default_rng(0)
    hinges = mo.quats_to_hinges(m.local_quats) + rng.uniform(-0.3, 0.3, (m.num_frames, 69))
    m = mo.Motion(m.root_trans, mo.hinges_to_quats(hinges, m.local_quats[:, 0]), m.fps,
                  height_scale=height_scale)
    qpos = mo.qpos(m)
    pos, rot = mo.fk(m)
    free = model.joint(smpl.BODY_NAMES[0]).qposadr[0]
    adr = [model.joint(n).qposadr[0] for n in smpl.HINGE_NAMES]
    bodies = [model.body(n).id for n in smpl.BODY_NAMES]
    for t in range(0, m.num_frames, 7):
        data.qpos[free:free + 7] = qpos[t, :7]
        data.qpos[adr] = qpos[t, 7:]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.xpos[bodies], pos[t], atol=1e-9)
        np.testing.assert_allclose(data.xmat[bodies].reshape(-1, 3, 3), rot[t], atol=1e-9)
    # The foot-box approximation matches MuJoCo's boxes: lowest corner heights.
    feet = [model.geom(n).id for n in smpl.FOOT_BODIES]
    low = []
    for g in feet:
        corners = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * model.geom_size[g]
        low.append((data.geom_xpos[g] + corners @ data.geom_xmat[g].reshape(3, 3).T)[:, 2].min())
    t = (m.num_frames - 1) // 7 * 7
    np.testing.assert_allclose(
        low, mo.motion.foot_sole_heights(pos[t:t + 1], rot[t:t + 1], height_scale)[0],
        atol=1e-9)
