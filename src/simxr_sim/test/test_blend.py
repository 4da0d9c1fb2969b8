"""Clips blended into one another, and the chain:<seconds>:<seed>:<source> spec."""

import numpy as np
import pytest
from simxr_sim.core.motion.blend import blend, BlendConfig, chain, place, root_heading
from simxr_sim.core.motion.motion import fk
from simxr_sim.core.reference import load_motion
from simxr_sim.errors import MotionError, MotionSpecError


@pytest.fixture(scope='module')
def clips():
    return [load_motion(s) for s in ('procedural:walk:2:0', 'procedural:wave:2:1',
                                     'procedural:turn:2:2')]


def _max_step(motion):
    """Largest frame-to-frame move of any body (m)."""
    pos, _ = fk(motion)
    return float(np.linalg.norm(np.diff(pos, axis=0), axis=-1).max())


def test_place_moves_the_clip_on_the_floor_and_keeps_its_shape(clips):
    walk = clips[0]
    placed = place(walk, np.array([3.0, -2.0]), 1.0)
    assert placed.root_trans[0, :2] == pytest.approx([3.0, -2.0])
    assert float(root_heading(placed.local_quats[0, 0])) == pytest.approx(1.0)
    assert placed.root_trans[:, 2] == pytest.approx(walk.root_trans[:, 2])  # heights kept
    a, _ = fk(walk)
    b, _ = fk(placed)
    # A rigid move: every pairwise body distance of every frame is unchanged.
    da = np.linalg.norm(a[:, :, None] - a[:, None], axis=-1)
    db = np.linalg.norm(b[:, :, None] - b[:, None], axis=-1)
    assert np.abs(da - db).max() < 1e-9


def test_blend_keeps_both_clips_and_crosses_without_a_jump(clips):
    a, b = clips[0], clips[1]
    config = BlendConfig(blend_s=0.5)
    k = int(round(0.5 * a.fps))
    out = blend(a, b, config)
    assert out.num_frames == a.num_frames + b.num_frames - k
    seam = a.num_frames - k
    assert np.allclose(out.local_quats[:seam], a.local_quats[:seam])
    tail = place(b, a.root_trans[seam], float(root_heading(a.local_quats[seam, 0])))
    assert np.allclose(out.root_trans[a.num_frames:], tail.root_trans[k:])
    # No jump at the seams: no body moves more in a frame than the faster clip does.
    assert _max_step(out) <= 1.05 * max(_max_step(a), _max_step(b))


def test_a_hard_cut_would_jump(clips):
    """The jump test above can fail: a join without the cross-fade moves bodies by metres."""
    a, b = clips[0], clips[1]
    cut = a.frames(0, a.num_frames)
    joined = np.concatenate([fk(cut)[0], fk(b)[0]])
    assert float(np.linalg.norm(np.diff(joined, axis=0), axis=-1).max()) > \
        1.5 * max(_max_step(a), _max_step(b))


def test_chain_spec_draws_clips_by_seed_and_has_the_length(tmp_path, clips):
    (tmp_path / 'clips.txt').write_text('procedural:walk:2:0\nprocedural:wave:2:1\n'
                                        'procedural:turn:2:2\n')
    spec = f'chain:7:0:@{tmp_path / "clips.txt"}'
    motion = load_motion(spec)
    assert motion.name == spec and motion.duration == pytest.approx(7.0, abs=1e-9)
    again = load_motion(spec)
    assert np.array_equal(motion.root_trans, again.root_trans)
    other = load_motion(f'chain:7:5:@{tmp_path / "clips.txt"}')
    assert motion.source['chain'] != other.source['chain']  # another order of the clips
    assert _max_step(motion) <= 1.05 * max(_max_step(c) for c in clips)


@pytest.mark.parametrize('spec', ['chain:', 'chain:10', 'chain:x:0:procedural:walk:2',
                                  'chain:-1:0:procedural:walk:2', 'chain:5:0:'])
def test_bad_chain_specs_say_how_to_write_one(spec):
    with pytest.raises(MotionSpecError, match='chain:<seconds>:<seed>:<source>'):
        load_motion(spec)


def test_chain_refuses_nothing_to_chain():
    with pytest.raises(MotionError):
        chain([], 5.0)
    with pytest.raises(MotionError):
        BlendConfig(blend_s=0.0)
