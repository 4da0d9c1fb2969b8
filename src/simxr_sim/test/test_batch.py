"""BatchPhysics: worker processes give bitwise the same results as serial Physics."""

import numpy as np
import pytest
from simxr_sim.core.batch import BatchPhysics
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.physics import Physics
from simxr_sim.errors import ResetError, TargetError

NUM_ENVS = 5


def _targets(rng):
    return rng.uniform(-0.3, 0.3, (NUM_ENVS, smpl.NUM_DOF))


@pytest.mark.parametrize('workers', [1, 2])
def test_batch_equals_serial(workers):
    rng = np.random.default_rng(3)
    serial = [Physics() for _ in range(NUM_ENVS)]
    heights = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, 1.1]])
    with BatchPhysics(NUM_ENVS, num_workers=workers) as batch:
        batch.reset([1, 3], root_pos=heights)
        serial[1].reset(heights[0])
        serial[3].reset(heights[1])
        for tick in range(6):
            targets = _targets(rng)
            if tick == 2:
                targets[4, 0] = np.nan
            flags = batch.step(targets)
            expected = [env.step(t).diverged for env, t in zip(serial, targets)]
            np.testing.assert_array_equal(flags, expected)
            assert flags[4] == (tick == 2)
            if tick == 2:
                assert 'non-finite' in batch.last_reasons[4]
        state = batch.read_state()
        assert state.body_pos.shape == (NUM_ENVS, 24, 3) and state.root_pos.shape == (5, 3)
        for i, env in enumerate(serial):
            ref = env.read_state()
            for name in ('body_pos', 'body_quat', 'body_lin_vel', 'body_ang_vel', 'joint_pos',
                         'joint_vel', 'floor_contact', 'joint_torque'):
                assert np.array_equal(getattr(state, name)[i], getattr(ref, name)), name
            assert state.time[i] == ref.time
        with pytest.raises(ResetError, match='NaN'):
            batch.reset([0], joint_pos=np.full((1, smpl.NUM_DOF), np.nan))
        with pytest.raises(ResetError, match='env_ids'):
            batch.reset([NUM_ENVS])
        with pytest.raises(TargetError):
            batch.step(np.zeros((NUM_ENVS - 1, smpl.NUM_DOF)))
