"""BatchPhysics: stepping in MuJoCo's batch thread pool gives bitwise the serial results."""

import numpy as np
import pytest
from simxr_sim.core.batch import BatchPhysics
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.physics import Physics
from simxr_sim.errors import DivergenceError, ResetError, TargetError

NUM_ENVS = 5
FIELDS = ('body_pos', 'body_quat', 'body_lin_vel', 'body_ang_vel', 'joint_pos', 'joint_vel',
          'floor_contact', 'joint_torque', 'body_mat')


def _targets(rng):
    return rng.uniform(-0.3, 0.3, (NUM_ENVS, smpl.NUM_DOF))


def _assert_equal(batch, serial):
    state = batch.read_state()
    for i, env in enumerate(serial):
        ref = env.read_state()
        for name in FIELDS:
            assert np.array_equal(getattr(state, name)[i], getattr(ref, name)), (i, name)
        assert state.time[i] == ref.time
    return state


def _moving_starts(rng, k):
    """Poses with tilted roots and velocities (exercises the world-to-body conversion)."""
    quat = rng.normal(size=(k, 4)) * [1.0, 0.1, 0.1, 0.3] + [3.0, 0.0, 0.0, 0.0]
    return {'root_pos': rng.uniform(-0.2, 0.2, (k, 3)) + [0.0, 0.0, 1.0],
            'root_quat': quat,  # not unit: both normalise it
            'joint_pos': rng.uniform(-0.2, 0.2, (k, smpl.NUM_DOF)),
            'root_lin_vel': rng.normal(size=(k, 3)), 'root_ang_vel': rng.normal(size=(k, 3)),
            'joint_vel': rng.normal(size=(k, smpl.NUM_DOF))}


@pytest.mark.parametrize('workers', [1, 2, 3])
def test_batch_equals_serial(workers):
    rng = np.random.default_rng(3)
    serial = [Physics() for _ in range(NUM_ENVS)]
    starts = _moving_starts(rng, 2)
    with BatchPhysics(NUM_ENVS, num_workers=workers) as batch:
        _assert_equal(batch, serial)
        batch.reset([3, 1], **starts)  # unsorted ids: rows follow the ids
        serial[3].reset(**{k: v[0] for k, v in starts.items()})
        serial[1].reset(**{k: v[1] for k, v in starts.items()})
        _assert_equal(batch, serial)
        contacts = 0
        for tick in range(30):
            targets = _targets(rng)
            if tick == 2:
                targets[4, 0] = np.nan
            flags = batch.step(targets)
            expected = [env.step(t).diverged for env, t in zip(serial, targets)]
            np.testing.assert_array_equal(flags, expected)
            if tick == 2:  # (random targets also make MuJoCo diverge now and then)
                assert flags[4] and 'non-finite' in batch.last_reasons[4]
            contacts += int(_assert_equal(batch, serial).floor_contact.sum())
        assert contacts > 0  # the floor-contact sensors were exercised
        np.testing.assert_array_equal(batch.divergence_count,
                                      [env.divergence_count for env in serial])
        state = batch.read_state()
        assert state.body_pos.shape == (NUM_ENVS, 24, 3) and state.root_pos.shape == (5, 3)


def test_stepping_some_environments_leaves_the_others_and_equals_the_serial_ticks():
    rng = np.random.default_rng(4)
    serial = [Physics() for _ in range(NUM_ENVS)]
    with BatchPhysics(NUM_ENVS, num_workers=2) as batch:
        for tick in range(12):
            targets = _targets(rng)
            ids = np.array([0, 2, 3]) if tick % 2 else np.array([1, 4])
            before = batch.read_state()
            batch.step(targets, env_ids=ids)
            for i in ids:
                serial[i].step(targets[i])
            state = _assert_equal(batch, serial)
            idle = np.setdiff1d(np.arange(NUM_ENVS), ids)
            assert np.array_equal(state.joint_pos[idle], before.joint_pos[idle])
            assert np.array_equal(state.time[idle], before.time[idle])


def test_bad_input_is_refused_and_leaves_the_batch_as_it_was():
    with BatchPhysics(NUM_ENVS, num_workers=1) as batch:
        before = batch.read_state()
        with pytest.raises(ResetError, match='NaN'):
            batch.reset([0], joint_pos=np.full((1, smpl.NUM_DOF), np.nan))
        with pytest.raises(ResetError, match='env_ids'):
            batch.reset([NUM_ENVS])
        with pytest.raises(ResetError, match='env_ids'):
            batch.reset([1, 1])
        with pytest.raises(ResetError, match='shape'):
            batch.reset([0, 1], root_pos=np.zeros((1, 3)))
        with pytest.raises(ResetError, match='zero norm'):
            batch.reset([0], root_quat=np.zeros((1, 4)))
        with pytest.raises(TargetError):
            batch.step(np.zeros((NUM_ENVS - 1, smpl.NUM_DOF)))
        assert np.array_equal(batch.read_state().body_pos, before.body_pos)


def test_divergence_restores_and_can_raise():
    targets = np.zeros((2, smpl.NUM_DOF))
    targets[1, 0] = np.inf
    with BatchPhysics(2, num_workers=1) as batch:
        before = batch.read_state()
        assert batch.step(targets).tolist() == [False, True]
        after = batch.read_state()
        assert np.array_equal(after.body_pos[1], before.body_pos[1])
        assert not after.joint_vel[1].any() and batch.divergence_count.tolist() == [0, 1]
    with BatchPhysics(2, HumanoidConfig(raise_on_divergence=True), num_workers=1) as batch:
        with pytest.raises(DivergenceError, match='simulation 1 diverged'):
            batch.step(targets)
