"""The evaluation node's episode recorder: alignment by frame and stamp, episode ends."""

import json

import numpy as np
from simxr_eval.core.episode import evaluate_episode
from simxr_eval.core.recorder import EpisodeRecorder

QUAT = np.tile([1.0, 0, 0, 0], (24, 1))


def _pose(t: float) -> np.ndarray:
    pos = np.zeros((24, 3))
    pos[:, 2] = np.linspace(0.1, 1.6, 24)
    pos[:, 0] = t
    return pos


def test_frames_align_by_frame_and_stamp_whatever_the_arrival_order():
    rec = EpisodeRecorder()
    ref = [_pose(0.01 * f) for f in range(6)]
    sim = [_pose(0.01 * f) + [0.02, 0, 0] for f in range(6)]
    for f in range(6):                      # headset poses come before the references
        rec.add_headset(1000 + f, ref[f][15] + [0.0, 0.0, 0.05])
    assert rec.headset_waiting == 6
    for f in reversed(range(6)):
        rec.add_reference(f, 1000 + f, ref[f])
    assert rec.headset_waiting == 0         # each reference claimed its pose
    for f in range(6):
        assert rec.add_state('clip', f, sim[f], QUAT) is None
    result = rec.finish()
    expect = evaluate_episode(np.stack(sim), np.stack(ref),
                              headset=np.stack([r[15] + [0, 0, 0.05] for r in ref]),
                              sim_quat=np.stack([QUAT] * 6), name='clip')
    assert json.dumps(result.as_dict()) == json.dumps(expect.as_dict())   # NaN-safe
    assert abs(result.figures.g_mpjpe_mm - 20.0) < 1e-9


def test_a_reset_ends_the_episode_and_divergence_fails_it():
    rec = EpisodeRecorder()
    for f in range(4):
        rec.add_reference(f, f, _pose(0.0))
    for f in range(4):
        rec.add_state('a', f, _pose(0.0), QUAT, diverged=(f == 2))
    done = rec.add_state('a', 0, _pose(0.0), QUAT)     # frame back to 0: a new episode
    assert done is not None and done.frames == 4 and not done.success
    assert done.failure_frame == 2
    assert rec.frames_recorded == 1


def test_without_ground_truth_the_head_rule_uses_the_headset_in_arrival_order():
    rec = EpisodeRecorder()
    for f in range(5):
        rec.add_headset(f, _pose(0.0)[15] + [0.0, 0.0, 0.6 if f == 3 else 0.0])
        rec.add_state('live', f, _pose(0.0), QUAT)
    result = rec.finish()
    assert result.success is False and result.failure_frame == 3
    assert result.success_phc is None and np.isnan(result.figures.g_mpjpe_mm)


def test_nothing_to_compare_with_scores_nothing():
    rec = EpisodeRecorder()
    rec.add_state('x', 0, _pose(0.0), QUAT)
    assert rec.finish() is None and rec.results == []
    assert len(rec.unscored) == 1 and '1 frames have no ground truth' in rec.unscored[0]
