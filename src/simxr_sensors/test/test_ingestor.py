"""HeadsetIngestor: the ingestion's state machine, fed by hand with wall time as an argument."""

from dataclasses import replace

import numpy as np
import pytest
from simxr_sensors.core.calibration import CalibrationResult
from simxr_sensors.core.image_cdr import ImageWire
from simxr_sensors.core.ingest import IngestConfig
from simxr_sensors.core.ingestor import HeadsetIngestor
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.core.sync import SyncConfig

NS = 1_000_000_000
FRAME_NS = NS // 30
Q = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture()
def ingestor():
    rig = find_rig('quest2')
    config = IngestConfig(sync=replace(SyncConfig(), deadline_s=0.0))
    return HeadsetIngestor(config, rig, now=0.0, clock=lambda: 0.0)


def _image(cam, stamp, width=None):
    width = width or cam.width
    return ImageWire(stamp_ns=stamp, frame_id=cam.frame_id, height=cam.height, width=width,
                     encoding='mono8', is_bigendian=False, step=width,
                     data=np.zeros(cam.height * width, np.uint8))


def _frame(ingestor, stamp, now, position=(0.0, 0.0, 1.6)):
    """One pose and one image per camera at ``stamp``; return the observations they made."""
    events = [ingestor.add_pose(stamp, np.array(position), Q, now)]
    events += [ingestor.add_image(i, _image(cam, stamp), now)
               for i, cam in enumerate(ingestor.rig.cameras)]
    return [obs for e in events for obs in e.observations], events


def test_a_set_of_frames_and_its_pose_makes_one_observation_in_sequence(ingestor):
    first, _ = _frame(ingestor, 10 * NS, now=1.0)
    second, _ = _frame(ingestor, 10 * NS + FRAME_NS, now=1.04, position=(0.03, 0.0, 1.6))
    assert [o.sequence for o in first + second] == [0, 1]
    assert second[0].stamp_ns == 10 * NS + FRAME_NS and all(second[0].obs.valid)
    assert second[0].linear == pytest.approx([0.9, 0.0, 0.0])   # 3 cm in a frame: 0.9 m/s
    assert ingestor.stats.images[ingestor.names[0]] == 2 and ingestor.stats.poses == 2


def test_a_stamp_going_back_resets_once_and_the_replays_loop_after_it_does_not(ingestor):
    _frame(ingestor, 10 * NS, now=1.0)
    obs, events = _frame(ingestor, 0, now=1.1)      # the bag looped
    assert ingestor.stats.resets == 1 and len(events[0].resets) == 1
    assert [o.sequence for o in obs] == [0]           # the sequence restarted
    assert not ingestor.replay_jump(0, 'loop', now=1.2).resets          # the same jump
    assert ingestor.replay_jump(0, 'loop', now=1.3).resets == ['time jump (loop) to 0.000 s']
    assert ingestor.stats.resets == 2


def test_bad_inputs_are_rejected_counted_and_a_bad_view_leaves_its_set_short(ingestor):
    rejected = ingestor.add_image_bytes(0, b'\x00\x01', now=1.0).rejected
    assert rejected[0][0] == ingestor.names[0] and rejected[0][1].reason == 'data'
    assert ingestor.add_pose(NS, np.array([np.nan, 0.0, 0.0]), Q, now=1.0).rejected
    ingestor.add_pose(2 * NS, np.zeros(3), Q, now=1.0)
    cams = ingestor.rig.cameras
    events = [ingestor.add_image(i, _image(cam, 2 * NS, width=cam.width // 2), now=1.0)
              for i, cam in enumerate(cams)]   # native size is required by default
    assert all(e.rejected for e in events)
    assert sum(ingestor.stats.rejected.values()) == 2 + len(cams)


def test_the_calibration_s_floor_offset_lifts_the_published_pose(ingestor):
    ingestor.apply_calibration(CalibrationResult(
        user='u', session='s', created='', floor='avatar', floor_offset_m=0.05,
        height_scale=1.02, wearer_head_height_m=1.6, wearer_headset_height_m=-1.0,
        avatar_headset_height_m=1.6, measured_headset_z_m=1.55, still_start_ns=0,
        still_end_ns=NS, samples=30, position_dev_m=0.0, rotation_dev_deg=0.0, rig='quest2'))
    obs, _ = _frame(ingestor, 10 * NS, now=1.0)
    assert obs[0].position[2] == pytest.approx(1.65) and ingestor.height_scale == 1.02
    ingestor.clear_calibration()
    assert ingestor.floor_offset == 0.0
    ok, message, values = ingestor.diagnostic_values(now=2.0, callback_errors=0)
    assert ok and values['observations'] == 0 and values['sequence'] == 1
