"""The student's core: inputs, networks, bag data, the gate, distillation and its resume."""

from dataclasses import replace
import json

import numpy as np
import pytest
from simxr_data.core.dataset import DatasetConfig, generate
from simxr_policy.core import observations as obs_lib
from simxr_policy.core.student import inputs
from simxr_policy.core.student.config import DistillConfig
from simxr_policy.core.student.data import dataset_rig, FrameStore, read_dataset
from simxr_policy.core.student.distill import distill, is_better
from simxr_policy.core.student.gate import GateConfig, ObservationGate
from simxr_policy.core.student.networks import STATE_SIZE, StudentNet, StudentNetConfig
from simxr_policy.core.student.policy import HeadsetMount, load_student
from simxr_policy.core.student.pretrain import PretrainConfig
from simxr_policy.errors import CheckpointError, PolicyConfigError
from simxr_sim.core.motion.rotations import quat_to_mat
from simxr_sim.core.reference import build_library
import torch

MOTIONS = ('procedural:walk:1:0', 'procedural:wave:1:1')


@pytest.fixture(scope='module')
def dataset(tmp_path_factory):
    """Two short aria sequences, all in the train split."""
    out = tmp_path_factory.mktemp('student_data')
    generate(MOTIONS, out, DatasetConfig(rig='aria', max_frames=12, seed=3,
                                         splits=(1.0, 0.0, 0.0)))
    return out


def _frame(track, f):
    return obs_lib.BodyFrame(pos=track.body_pos[f][None],
                             rot=quat_to_mat(track.body_quat[f])[None],
                             lin_vel=track.body_lin_vel[f][None],
                             ang_vel=track.body_ang_vel[f][None])


def test_headset_feature_vanishes_when_the_headset_is_on_the_head():
    track = next(iter(build_library(['procedural:walk:1:0'], 30.0).items().values()))
    sim = _frame(track, 5)
    mount = HeadsetMount(pos=np.array([0.085, 0.0, 0.01]), rot=np.eye(3))
    headset = inputs.simulated_headset(sim, mount.pos, mount.rot)
    feat = inputs.headset_feature(sim, headset, mount.pos, mount.rot)
    assert feat.shape == (1, inputs.HEADSET_FEATURE_SIZE)
    # position, rotation (6-D of identity), velocity and angular velocity differences
    np.testing.assert_allclose(feat[0, :3], 0.0, atol=1e-12)
    np.testing.assert_allclose(feat[0, 3:9], [1, 0, 0, 0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(feat[0, 9:15], 0.0, atol=1e-12)


def test_headset_feature_is_heading_invariant():
    track = next(iter(build_library(['procedural:walk:1:0'], 30.0).items().values()))
    sim, nxt = _frame(track, 5), _frame(track, 6)
    mount = HeadsetMount(pos=np.array([0.085, 0.0, 0.01]), rot=np.eye(3))
    observed = inputs.simulated_headset(nxt, mount.pos, mount.rot)
    yaw = 1.1
    r = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])

    def turn(b):
        return obs_lib.BodyFrame(pos=b.pos @ r.T + [3.0, -2.0, 0.0], rot=r @ b.rot,
                                 lin_vel=b.lin_vel @ r.T, ang_vel=b.ang_vel @ r.T)
    a = inputs.state_vector(sim, observed, mount.pos, mount.rot)
    b = inputs.state_vector(turn(sim), turn(observed), mount.pos, mount.rot)
    np.testing.assert_allclose(a, b, atol=1e-9)
    assert a.shape == (1, STATE_SIZE)
    assert np.abs(a[0, -24:-21]).max() > 1e-3   # the next frame is elsewhere: non-zero


def test_finite_difference_twist_of_a_constant_turn():
    t = np.arange(10) / 30.0
    w = 0.7
    rot = np.stack([[[np.cos(w * x), -np.sin(w * x), 0], [np.sin(w * x), np.cos(w * x), 0],
                     [0, 0, 1]] for x in t])
    pos = np.stack([t * 2.0, np.zeros_like(t), np.ones_like(t)], axis=1)
    stamps = np.round(t * 1e9).astype(np.int64)
    lin, ang = inputs.finite_difference_twist(pos, rot, stamps)
    np.testing.assert_allclose(lin[1:], [[2.0, 0, 0]] * 9, atol=1e-6)
    np.testing.assert_allclose(ang[1:], [[0, 0, w]] * 9, atol=1e-6)
    np.testing.assert_allclose(lin[0], 0.0)


def test_drop_views_keeps_one_valid_view():
    rng = np.random.default_rng(0)
    valid = np.array([[True, True], [True, False], [False, False]] * 50)
    kept = inputs.drop_views(valid, 0.9, rng)
    assert not (kept & ~valid).any()
    assert kept[valid.any(axis=1)].any(axis=1).all()
    assert not kept[~valid.any(axis=1)].any()
    assert kept.sum() < valid.sum()


@pytest.mark.parametrize('name', ['light', 'resnet18', 'headset_only'])
def test_networks_answer_and_ignore_invalid_views(name):
    torch.manual_seed(0)
    net = StudentNet(StudentNetConfig(name=name, num_views=2, view_height=32,
                                      view_width=40, hidden=(64,))).eval()
    state = torch.randn(3, STATE_SIZE)
    views = torch.rand(3, 2, 32, 40)
    valid = torch.tensor([[True, False]] * 3)
    out = net(state, views, valid)
    assert out.shape == (3, 69)
    if net.config.uses_views:
        other = views.clone()
        other[:, 1] = torch.rand(3, 32, 40)    # a different picture in the invalid view
        torch.testing.assert_close(net(state, other, valid), out)


def test_read_dataset_gives_views_poses_and_ground_truth(dataset):
    rig = dataset_rig(dataset)
    seqs = read_dataset(dataset, (30, 40))
    assert [s.num_frames for s in seqs] == [12, 12]
    s = seqs[0]
    assert s.views.shape == (12, len(rig.cameras), 30, 40) and s.valid.all()
    assert s.ref_pos.shape == (12, 24, 3) and (s.ref_frames == np.arange(12)).all()
    # The bag's headset is the reference head carried on the rig's mount.
    mount = HeadsetMount.of(rig)
    track = next(iter(build_library([s.motion], 30.0).items().values()))
    expect = inputs.simulated_headset(_frame(track, 4), mount.pos, mount.rot)
    np.testing.assert_allclose(s.headset.pos[4], expect.pos[0, 0], atol=1e-5)
    assert s.views.std() > 1.0   # real renderings, not blanks
    store = FrameStore(seqs)
    assert len(store) == 24 and store.index(np.array([1]), np.array([99]))[0] == 23


def test_the_views_of_a_training_size_bag_are_its_images_as_recorded(dataset):
    # The aria bags hold upright 120x160 views already; reading them turned them a quarter
    # more and squashed them (a defect the live, native-size path did not share).
    from simxr_sensors.core.bag import BagSource
    from simxr_sensors.core.preprocess import rig_preprocessors
    rig = dataset_rig(dataset)
    seq = read_dataset(dataset, (160, 120))[0]
    masks = [p.mask for p in rig_preprocessors(rig)]
    bag = next(p for p in (dataset / 'bags').iterdir() if p.name == seq.name)
    with BagSource(str(bag)) as source:
        types = {t: m.msgtype for t, m in source.topics.items()}
        topic = f'/headset/{rig.cameras[0].name}/image_raw'
        _, _, data = next(iter(source.messages([topic])))
        msg = source.typestore.deserialize_cdr(data, types[topic])
    image = np.asarray(msg.data, np.uint8).reshape(msg.height, msg.width).copy()
    assert image.shape == (160, 120)
    if masks[0] is not None:
        image[masks[0]] = 0
    np.testing.assert_array_equal(seq.views[0, 0], image)


def test_lockstep_gate_pairs_tick_k_with_frame_k_plus_1():
    gate = ObservationGate(GateConfig(mode='lockstep'))
    assert gate.take(0.0)[0] is None
    for frame in range(4):
        gate.observe(frame, float(frame))
    assert [gate.take(10.0)[0] for _ in range(3)] == [1, 2, 3]
    assert gate.take(10.0)[0] is None
    gate.reset()
    gate.observe('start', 0.0)
    gate.observe('next', 0.1)
    assert gate.take(0.2)[0] == 'next'


def test_realtime_gate_stops_on_stale_inputs_and_resumes():
    gate = ObservationGate(GateConfig(mode='realtime', stale_after_s=0.1))
    gate.observe('a', 0.0)
    assert gate.take(0.05) == ('a', pytest.approx(0.05))
    assert gate.take(0.5)[0] is None and gate.stale and gate.stale_count == 1
    assert gate.take(0.6)[0] is None and gate.stale_count == 1
    gate.observe('b', 0.7)
    assert gate.take(0.75)[0] == 'b' and not gate.stale


def _config(dataset, **kw) -> DistillConfig:
    base = DistillConfig(datasets=(str(dataset),), network=StudentNetConfig(
        name='light', num_views=2, view_height=30, view_width=40, hidden=(64,)),
        pretrain=PretrainConfig(steps=4, batch_size=8), num_envs=2, num_workers=1,
        rollout_steps=4, updates_per_iteration=2, batch_size=16, buffer_capacity=64,
        total_iterations=3, checkpoint_every=1, eval_every=2, beta_iterations=2,
        torch_threads=1)
    return replace(base, **kw)


def test_distill_trains_checkpoints_and_resumes_exactly(dataset, tmp_path):
    config = _config(dataset)
    whole = distill(config, tmp_path / 'whole', progress=lambda s: None)
    assert whole.iteration == 3 and whole.samples == 3 * 4 * 2
    distill(config, tmp_path / 'cut', progress=lambda s: None, stop_at=2)
    resumed = distill(config, tmp_path / 'cut', resume=True, progress=lambda s: None)
    assert resumed.samples == whole.samples
    a, b = load_student(whole.checkpoint), load_student(resumed.checkpoint)
    for (k, x), (_, y) in zip(a.net.state_dict().items(), b.net.state_dict().items()):
        torch.testing.assert_close(x, y, rtol=0, atol=0, msg=k)
    rows = [json.loads(x) for x in (tmp_path / 'whole' / 'scalars.jsonl').read_text().splitlines()]
    assert [r['iteration'] for r in rows] == [0, 1, 2]
    assert rows[0]['dagger/beta'] == 1.0 and rows[2]['dagger/beta'] == 0.0
    assert a.rig.name == 'aria' and a.config.num_views == 2
    # eval_every 2: one evaluation (iteration 2), the first best; a resume keeps it.
    assert whole.best['iteration'] == 2 and resumed.best == whole.best
    assert load_student(tmp_path / 'whole' / 'best.safetensors').meta['iteration'] == 2


def test_distill_checkpoints_the_iteration_a_requested_stop_ends(dataset, tmp_path):
    config = _config(dataset, checkpoint_every=5)
    asked = iter([False, True])
    run = distill(config, tmp_path / 'run', progress=lambda s: None,
                  stop_requested=lambda: next(asked))
    assert run.iteration == 2 and load_student(run.checkpoint).meta['iteration'] == 2


def test_distill_warm_starts_from_a_student_and_refuses_another_network(dataset, tmp_path):
    first = distill(_config(dataset, total_iterations=1), tmp_path / 'a', progress=lambda s: None)
    lines = []
    warm = _config(dataset, total_iterations=1, init_from=str(first.checkpoint),
                   finetune_encoder=True, updates_per_iteration=0)
    second = distill(warm, tmp_path / 'b', progress=lines.append)
    assert any('warm start' in x for x in lines) and not (tmp_path / 'b' / 'pretrain_losses.txt'
                                                          ).exists()
    # no update: the weights are the source's (the state statistics take in new samples)
    a, b = load_student(first.checkpoint), load_student(second.checkpoint)
    for (k, x), (_, y) in zip(a.net.state_dict().items(), b.net.state_dict().items()):
        if not k.startswith('state_norm.'):
            torch.testing.assert_close(x, y, rtol=0, atol=0, msg=k)
    other = _config(dataset, init_from=str(first.checkpoint), network=StudentNetConfig(
        name='light', num_views=2, view_height=30, view_width=40, hidden=(32,)))
    with pytest.raises(PolicyConfigError, match='another network'):
        distill(other, tmp_path / 'c', progress=lambda s: None)


def test_the_best_evaluation_is_more_success_then_less_error():
    best = {'success_rate': 0.5, 'g_mpjpe_mm': 80.0}
    assert is_better({'success_rate': 0.6, 'g_mpjpe_mm': 120.0}, best)
    assert is_better({'success_rate': 0.5, 'g_mpjpe_mm': 70.0}, best)
    assert not is_better({'success_rate': 0.5, 'g_mpjpe_mm': 80.0}, best)
    assert not is_better({'success_rate': 0.4, 'g_mpjpe_mm': 10.0}, best)
    assert is_better({'success_rate': 0.0, 'g_mpjpe_mm': 500.0}, None)


def test_distill_refuses_a_foreign_resume_and_a_rig_mismatch(dataset, tmp_path):
    distill(_config(dataset, total_iterations=1), tmp_path / 'run', progress=lambda s: None)
    with pytest.raises(PolicyConfigError, match='another config'):
        distill(_config(dataset, lr=1e-3), tmp_path / 'run', resume=True,
                progress=lambda s: None)
    with pytest.raises(PolicyConfigError, match='num_views'):
        distill(_config(dataset, network=StudentNetConfig(num_views=4, view_height=30,
                                                          view_width=40)),
                tmp_path / 'other', progress=lambda s: None)
    with pytest.raises(CheckpointError, match='not a student'):
        from simxr_policy.core.shipped import shipped_checkpoint
        load_student(shipped_checkpoint())
