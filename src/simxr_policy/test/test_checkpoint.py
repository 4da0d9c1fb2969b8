"""Checkpoint round trip, integrity, mismatch errors, atomic writes, the inference wrapper."""

import json

import numpy as np
import pytest
from safetensors.torch import load as st_load, save as st_save
from simxr_policy.core import checkpoint as ckpt
from simxr_policy.core.imitator import export_inference, Imitator
from simxr_policy.core.networks import ActorCritic, NetworkConfig
from simxr_policy.errors import CheckpointError
from simxr_sim.core.humanoid.model import HumanoidConfig
from simxr_sim.core.physics import Physics
from simxr_sim.core.reference import build_library
import torch


def _model():
    torch.manual_seed(0)
    return ActorCritic(10, 3, NetworkConfig(actor_hidden=(8,), critic_hidden=(8,)))


def test_round_trip_with_optimizer_and_rng(tmp_path):
    model = _model()
    opt = torch.optim.Adam(model.parameters())
    model.actor(torch.randn(4, 10)).sum().backward()
    opt.step()
    rng_state = torch.get_rng_state()
    path = ckpt.save(tmp_path / 'a.safetensors', model, {'x': 1}, opt, rng_state)
    state = ckpt.load(path)
    assert state.meta['x'] == 1
    assert json.loads((tmp_path / 'a.json').read_text())['x'] == 1
    other = _model()
    other.load_state_dict(state.model_state())
    for a, b in zip(model.state_dict().values(), other.state_dict().values()):
        assert torch.equal(a, b)
    opt2 = torch.optim.Adam(other.parameters())
    ckpt.load_optimizer_tensors(opt2, state.tensors)
    assert torch.equal(opt2.state_dict()['state'][1]['exp_avg'],
                       opt.state_dict()['state'][1]['exp_avg'])
    assert torch.equal(state.tensors['rng/torch'], rng_state)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith('.')] == []


def test_update_meta_keeps_the_tensors_and_the_original(tmp_path):
    src = ckpt.save(tmp_path / 'a.safetensors', _model(), {'teacher': 'old.safetensors', 'x': 1})
    dst = ckpt.update_meta(src, {'teacher': 'new.safetensors'}, tmp_path / 'b.safetensors')
    before, after = ckpt.load(src), ckpt.load(dst)
    assert before.meta['teacher'] == 'old.safetensors'      # the original is untouched
    assert after.meta['teacher'] == 'new.safetensors' and after.meta['x'] == 1
    assert json.loads((tmp_path / 'b.json').read_text())['teacher'] == 'new.safetensors'
    assert after.meta['tensor_sha256'] == before.meta['tensor_sha256']
    assert all(torch.equal(before.tensors[k], after.tensors[k]) for k in before.tensors)
    ckpt.update_meta(src, {'x': 2})                          # in place
    assert ckpt.load(src).meta['x'] == 2


def test_corrupt_files_are_refused(tmp_path):
    path = ckpt.save(tmp_path / 'a.safetensors', _model(), {})
    data = bytearray(path.read_bytes())
    data[-5] ^= 0xFF  # a flipped bit in the last tensor
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match='corrupt'):
        ckpt.load(path)
    path.write_bytes(bytes(data[:100]))
    with pytest.raises(CheckpointError, match='corrupt'):
        ckpt.load(path)
    with pytest.raises(CheckpointError, match='does not exist'):
        ckpt.load(tmp_path / 'missing.safetensors')


def test_code_version_and_format_mismatch(tmp_path):
    path = ckpt.save(tmp_path / 'a.safetensors', _model(), {})
    tensors = st_load(path.read_bytes())
    raw = path.read_bytes()
    header = json.loads(raw[8:8 + int.from_bytes(raw[:8], 'little')])['__metadata__']
    path.write_bytes(st_save(tensors, metadata=dict(header, code_version='0')))
    with pytest.raises(CheckpointError, match='code version'):
        ckpt.load(path)
    path.write_bytes(st_save(tensors, metadata=dict(header, format='other')))
    with pytest.raises(CheckpointError, match='not a SimXR'):
        ckpt.load(path)


def test_imitator_from_training_checkpoint(tmp_path, tiny_config):
    from simxr_policy.core.train import train
    result = train(tiny_config, tmp_path / 'run', progress=lambda s: None)
    imitator = Imitator.load(result.checkpoint)
    track = build_library(['procedural:walk:1'], 30.0)['procedural:walk:1']
    physics = Physics()
    state = physics.reset(**track.reset_state(0).as_kwargs())
    targets = imitator.act(state, track, 0)
    assert targets.shape == (69,) and np.isfinite(targets).all()
    assert np.abs(targets - track.hinge_pos[1]).max() < 1.0
    with pytest.raises(CheckpointError, match='trained on humanoid'):
        Imitator.load(result.checkpoint, HumanoidConfig(kp_scale=2.0))
    small = export_inference(result.checkpoint, tmp_path / 'ship.safetensors')
    assert small.stat().st_size < result.checkpoint.stat().st_size / 2
    np.testing.assert_array_equal(Imitator.load(small).act(state, track, 0), targets)
