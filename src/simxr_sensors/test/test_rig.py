"""Rig files: loading, checking, the equidistant lens against cv2.fisheye, derived cameras."""

import copy
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from simxr_sensors.core.lens import project_points, unproject_pixels
from simxr_sensors.core.rig_file import available_rigs, find_rig, load_rig, rig_from_dict
from simxr_sensors.errors import RigError
import yaml

RIGS = Path(__file__).resolve().parents[1] / 'config' / 'rigs'


def _quest_dict():
    return yaml.safe_load((RIGS / 'quest2.yaml').read_text())


def _angle(a, b):
    return math.degrees(math.acos(float(np.clip(a @ b, -1.0, 1.0))))


def test_shipped_rigs_load():
    quest, aria = load_rig(RIGS / 'quest2.yaml'), load_rig(RIGS / 'aria.yaml')
    assert quest.camera_names == ('cam_left_down', 'cam_right_down', 'cam_left_up',
                                  'cam_right_up')
    assert aria.camera_names == ('slam_left', 'slam_right')
    assert [m.width for m in quest.models('native')] == [640] * 4
    assert {(m.width, m.height) for m in quest.models('training')} == {(160, 120)}
    assert {(m.width, m.height) for m in aria.models('training')} == {(120, 160)}
    assert {'quest2', 'aria'} <= set(available_rigs([RIGS]))
    assert find_rig('aria', [RIGS]) == aria


def test_quest2_geometry_matches_the_figures():
    rig = load_rig(RIGS / 'quest2.yaml')
    axes = {c.name: c.extrinsic.rotation[:, 0] for c in rig.cameras}
    pos = {c.name: c.extrinsic.translation for c in rig.cameras}
    assert _angle(axes['cam_left_down'], axes['cam_right_down']) == pytest.approx(20, abs=1)
    assert _angle(axes['cam_left_up'], axes['cam_right_up']) == pytest.approx(100, abs=1)
    assert _angle(axes['cam_left_down'], axes['cam_left_up']) == pytest.approx(84, abs=1.5)
    assert np.linalg.norm(pos['cam_left_down'] - pos['cam_right_down']) == pytest.approx(
        0.096, abs=0.002)
    assert np.linalg.norm(pos['cam_left_up'] - pos['cam_right_up']) == pytest.approx(
        0.146, abs=0.002)


def test_camera_info_fields():
    cam = load_rig(RIGS / 'aria.yaml').cameras[0]
    info = cam.camera_info()
    assert info.distortion_model == 'equidistant' and len(info.d) == 4
    assert info.k == (cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0)
    assert info.p[:3] == (cam.fx, 0.0, cam.cx) and info.p[3] == 0.0
    assert (info.width, info.height, info.frame_id) == (640, 480, 'headset_slam_left')


@pytest.mark.parametrize('d', [(0.0, 0.0, 0.0, 0.0), (0.05, -0.02, 0.004, -0.0005),
                               (-0.03, 0.01, 0.0, 0.0)])
def test_projection_matches_cv2_fisheye(d):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (200, 3))
    pts[:, 2] = np.abs(pts[:, 2]) + 0.05  # in front of the camera (cv2's domain)
    fx, fy, cx, cy = 238.0, 240.0, 317.0, 241.0
    K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    ref, _ = cv2.fisheye.projectPoints(pts[:, None, :], np.zeros(3), np.zeros(3), K,
                                       np.array(d))
    ours = project_points(pts, fx, fy, cx, cy, d)
    assert np.abs(ours - ref[:, 0, :]).max() < 1e-6
    rays = unproject_pixels(ours, fx, fy, cx, cy, d)
    back = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    assert np.abs(rays - back).max() < 1e-9


def test_upright_and_scaled_models_agree_with_image_operations():
    rig = load_rig(RIGS / 'aria.yaml')
    cam = rig.cameras[0]
    raw, upright = cam.model(), cam.model(upright=True)
    assert (upright.width, upright.height) == (raw.height, raw.width)
    pts = np.array([[0.3, 0.2, 0.1], [0.5, -0.1, 0.2], [0.4, 0.3, -0.2]])  # headset frame
    uv_raw, _ = raw.project_headset(pts)
    uv_up, _ = upright.project_headset(pts)
    # The raw image shows the scene rotated clockwise by 90 deg; np.rot90(raw, 1) is upright:
    # new (u, v) = (v, W - 1 - u).
    np.testing.assert_allclose(uv_up[:, 0], uv_raw[:, 1], atol=1e-9)
    np.testing.assert_allclose(uv_up[:, 1], raw.width - 1 - uv_raw[:, 0], atol=1e-9)
    # Upright means the unrolled optical frame: its y axis points down in the headset frame.
    assert upright.rotation[2, 1] < -0.9
    small = cam.model((160, 120))
    uv_small, _ = small.project_headset(pts)
    np.testing.assert_allclose((uv_small + 0.5) * 4.0 - 0.5, uv_raw, atol=1e-9)


def test_rig_round_trips_through_dict():
    rig = load_rig(RIGS / 'quest2.yaml')
    again = rig_from_dict(rig.to_dict())
    assert again.cameras[2].extrinsic.rpy == pytest.approx(rig.cameras[2].extrinsic.rpy)
    assert again.training_size == rig.training_size


@pytest.mark.parametrize('edit, message', [
    (lambda d: d['cameras'][0].pop('intrinsics'), "missing field 'intrinsics'"),
    (lambda d: d['cameras'][1]['intrinsics'].pop('fy'), "missing field 'fy'"),
    (lambda d: d['cameras'][0]['intrinsics'].update(fx=-5.0), "'fx' = -5.0 is impossible"),
    (lambda d: d['cameras'][0]['intrinsics'].update(cx=900.0), "'cx' = 900.0 is impossible"),
    (lambda d: d['cameras'][0].update(resolution=[640]), 'resolution'),
    (lambda d: d['cameras'][0].update(image_rotation_deg=45), 'must be 0, 90, 180 or 270'),
    (lambda d: d['cameras'][0].update(distortion=[-1.0, 0, 0, 0]), 'impossible lens'),
    (lambda d: d['cameras'][0].update(distortion=[0, 0, 0]), 'list of 4 finite numbers'),
    (lambda d: d['cameras'][0].update(fps=0), "'fps' = 0 is impossible"),
    (lambda d: d['cameras'][1].update(name='cam_left_down'), 'must be unique'),
    (lambda d: d['cameras'][0].update(focal=1.0), "unknown field(s) 'focal'"),
    (lambda d: d.pop('head_offset'), "missing field 'head_offset'"),
    (lambda d: d['head_offset'].update(xyz=[8.5, 0, 0]), 'metres'),
    (lambda d: d.update(cameras=[]), 'non-empty list'),
])
def test_bad_rigs_are_rejected_clearly(tmp_path, edit, message):
    data = copy.deepcopy(_quest_dict())
    edit(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RigError) as info:
        load_rig(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_unreadable_files_and_unknown_names(tmp_path):
    with pytest.raises(RigError, match='cannot read rig file'):
        load_rig(tmp_path / 'missing.yaml')
    (tmp_path / 'broken.yaml').write_text('name: [unclosed\n')
    with pytest.raises(RigError, match='not valid YAML'):
        load_rig(tmp_path / 'broken.yaml')
    with pytest.raises(RigError, match='known rigs: aria, quest2'):
        find_rig('vive', [RIGS])
