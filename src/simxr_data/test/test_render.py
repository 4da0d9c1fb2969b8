"""The egocentric renderer: fisheye geometry vs cv2.fisheye, hidden headset, randomization."""

from dataclasses import replace
import math

import cv2
import numpy as np
import pytest

from simxr_data.core import fisheye, scene
from simxr_data.core.egocentric import EgocentricRenderer, RenderConfig
from simxr_data.core.randomization import RandomizationConfig, sample
from simxr_data.errors import RenderConfigError
from simxr_sensors.core.rig_file import find_rig, rig_from_dict
from simxr_sim.core.humanoid import smpl
from simxr_sim.core.motion.rotations import mat_to_quat as matrix_to_quat_wxyz
from simxr_sim.core.motion.rotations import quat_to_mat as quat_to_matrix
from simxr_sim.core.reference import load_motion, ReferenceTrack

DISTORTION = [0.04, -0.015, 0.003, -0.0004]


@pytest.fixture(scope='module')
def track():
    return ReferenceTrack(load_motion('procedural:wave:1:1'), 30.0)


@pytest.fixture(scope='module')
def quest():
    with EgocentricRenderer(find_rig('quest2'), RenderConfig(supersample=1.0)) as renderer:
        yield renderer


def _test_rig():
    """One wide camera with a strongly distorted lens, looking forward and down."""
    rig = find_rig('quest2').to_dict()
    cam = dict(rig['cameras'][0], name='test', frame_id='test_cam', distortion=DISTORTION,
               image_rotation_deg=90, resolution=[320, 240],
               intrinsics={'fx': 120.0, 'fy': 121.0, 'cx': 158.3, 'cy': 121.7},
               valid_radius_px=165.0)
    return rig_from_dict(dict(rig, cameras=[cam], training={'width': 160, 'height': 120,
                                                            'upright': False}))


def test_maps_agree_with_cv2_fisheye():
    cam = _test_rig().models('native')[0]
    plan = fisheye.plan((cam,), supersample=1.0)
    map_x, map_y = plan.maps[0]
    rng = np.random.default_rng(0)
    v, u = np.nonzero(plan.valid[0])
    pick = rng.choice(len(u), 400, replace=False)
    errors = []
    for uu, vv in zip(u[pick], v[pick]):
        x, y = float(map_x[vv, uu]), float(map_y[vv, uu])
        face = next(f for f in plan.faces if f.left - 1 <= x <= f.left + f.width
                    and f.bottom - 1 <= y <= f.bottom + f.height)
        a = face.a_min + (x - face.left + 0.5) / face.width * (face.a_max - face.a_min)
        row_top = face.bottom + face.height - 1 - y
        b = face.b_min + (row_top + 0.5) / face.height * (face.b_max - face.b_min)
        ray = face.rotation @ np.array([a, b, 1.0])
        if ray[2] <= 0.05:
            continue  # beyond cv2.fisheye's domain (z > 0)
        ref, _ = cv2.fisheye.projectPoints(ray[None, None], np.zeros(3), np.zeros(3), cam.K,
                                           np.array(cam.d))
        errors.append(np.hypot(*(ref[0, 0] - (uu, vv))))
    assert len(errors) > 300 and max(errors) < 1e-3
    assert math.degrees(cam.max_theta()) > 75  # side faces are exercised


def test_rendered_markers_land_where_cv2_fisheye_projects_them():
    """Tiny spheres at known points; their centroids vs cv2.fisheye.projectPoints."""
    rig = _test_rig()
    with EgocentricRenderer(rig, RenderConfig(resolution='native', supersample=1.5)) as r:
        cam = r.cameras[0]
        m = r.model
        head = smpl.body_index('Head')
        pos, quat = np.zeros((24, 3)), np.tile([1.0, 0, 0, 0], (24, 1))
        pos[:] = (0.0, 0.0, -50.0)  # every body far below the floor
        pos[head] = (0.0, 0.0, 1.6)
        headset_pos, headset_quat = r.headset_pose(pos, quat)
        world_cam = quat_to_matrix(headset_quat) @ cam.rotation
        world_cam_pos = headset_pos + quat_to_matrix(headset_quat) @ cam.translation
        rng = np.random.default_rng(3)
        markers, targets = [], []
        bodies = [i for i in range(24) if i != head][:16]
        for k, body in enumerate(bodies):
            geoms = [g for g in r.index.skin_geoms if m.geom_bodyid[g] == r.index.body_ids[body]]
            for g in geoms:
                m.geom_group[g] = 5
            g = geoms[0]
            m.geom_group[g] = scene.BODY_GROUP
            m.geom_type[g] = 2  # sphere
            m.geom_size[g] = (0.005, 0, 0)
            m.geom_pos[g] = 0.0
            m.geom_sameframe[g] = 0  # use geom_pos, not the body's inertial frame
            m.geom_rgba[g] = (1, 1, 1, 1)
            theta = math.radians(rng.uniform(5, 72))
            phi = rng.uniform(0, 2 * math.pi)
            ray = np.array([math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                            math.cos(theta)])
            point = ray * rng.uniform(0.35, 0.6)
            pos[body] = world_cam_pos + world_cam @ point
            markers.append(g)
            targets.append(point)
        m.mat_rgba[r.index.sky_mat, :3] = 0.0
        frame = r.render(pos, quat, segmentation=True)
        seg = frame.segmentation['test']
        ref, _ = cv2.fisheye.projectPoints(np.array(targets)[:, None], np.zeros(3), np.zeros(3),
                                           cam.K, np.array(cam.d))
        errors = []
        for g, uv in zip(markers, ref[:, 0]):
            vs, us = np.nonzero(seg == g)
            if len(us) == 0:
                continue
            errors.append(np.hypot(us.mean() - uv[0], vs.mean() - uv[1]))
    assert len(errors) >= 12, 'markers should be visible'
    assert np.mean(errors) < 0.35 and max(errors) < 0.8, errors


def test_headset_and_head_are_hidden(quest, track):
    for i in (0, track.num_frames // 2):
        frame = quest.render(track.body_pos[i], track.body_quat[i], segmentation=True)
        for name, seg in frame.segmentation.items():
            assert not np.isin(seg, quest.index.head_geoms).any(), name
            h, w = seg.shape
            assert seg[h // 2, w // 2] not in quest.index.head_geoms


def test_wrists_and_ankles_land_on_the_body(quest, track):
    hits = total = 0
    for i in range(0, track.num_frames, 6):
        frame = quest.render(track.body_pos[i], track.body_quat[i], segmentation=True)
        rot = quat_to_matrix(frame.headset_quat)
        for body in ('L_Wrist', 'R_Wrist', 'L_Ankle', 'R_Ankle'):
            local = (track.body_pos[i, smpl.body_index(body)] - frame.headset_pos) @ rot
            for cam in quest.cameras:
                uv, ok = cam.project_headset(local[None])
                if not ok[0]:
                    continue
                u, v = np.clip(np.round(uv[0]).astype(int), 0, (cam.width - 1, cam.height - 1))
                window = frame.segmentation[cam.name][max(v - 1, 0):v + 2, max(u - 1, 0):u + 2]
                total += 1
                hits += bool(np.isin(window, list(quest.skin_geom_ids())).any())
    assert total >= 5
    assert hits / total > 0.9


def test_headset_pose_follows_the_head(quest, track):
    i = 7
    pos, quat = quest.headset_pose(track.body_pos[i], track.body_quat[i])
    head = smpl.body_index('Head')
    rot = quat_to_matrix(track.body_quat[i, head])
    np.testing.assert_allclose(pos, track.body_pos[i, head] + rot @ quest.rig.head_offset.xyz)
    np.testing.assert_allclose(quat_to_matrix(quat), rot @ quest.rig.head_offset.rotation,
                               atol=1e-9)
    assert matrix_to_quat_wxyz(quat_to_matrix(quat)) == pytest.approx(quat * np.sign(quat[0]))


def test_images_are_mono_at_training_and_native_size(track):
    rig = find_rig('aria')
    for resolution, size in (('training', (160, 120)), ('native', (480, 640))):
        with EgocentricRenderer(rig, RenderConfig(resolution=resolution)) as r:
            frame = r.render(track.body_pos[0], track.body_quat[0])
        for img in frame.images.values():
            assert img.dtype == np.uint8 and img.shape == size
            assert img.max() > 50  # something is lit
            assert img[0, 0] == 0  # outside the lens' image circle


def test_randomization_is_deterministic_per_seed(quest, track):
    config = RandomizationConfig()
    a, b = sample(config, (5, 1, 2), 4), sample(config, (5, 1, 2), 4)
    assert a == b and a != sample(config, (5, 1, 3), 4)
    body_pos, body_quat = track.body_pos[3], track.body_quat[3]
    img1 = quest.render(body_pos, body_quat, a).images
    img2 = quest.render(body_pos, body_quat, sample(config, (5, 1, 3), 4)).images
    img3 = quest.render(body_pos, body_quat, b).images
    for name in img1:
        np.testing.assert_array_equal(img1[name], img3[name])
    assert any((img1[n] != img2[n]).any() for n in img1)


def test_every_factor_switches_off_and_on(quest, track):
    off = RandomizationConfig.off()
    body_pos, body_quat = track.body_pos[0], track.body_quat[0]
    base = quest.render(body_pos, body_quat, sample(off, 1, 4)).images
    same = quest.render(body_pos, body_quat, sample(off, 2, 4)).images
    for name in base:
        np.testing.assert_array_equal(base[name], same[name])  # nothing depends on the seed
    for factor in RandomizationConfig.factor_names():
        config = replace(off, **{factor: True})
        s1, s2 = sample(config, 1, 4), sample(config, 2, 4)
        assert s1 != s2, factor
        img = quest.render(body_pos, body_quat, s1).images
        changed = any((img[n] != base[n]).any() for n in img)
        assert changed, f'{factor} on did not change the images'


def test_bad_settings_are_rejected(quest):
    with pytest.raises(RenderConfigError, match='resolution'):
        RenderConfig(resolution='4k')
    with pytest.raises(RenderConfigError, match='gain_range'):
        RandomizationConfig(gain_range=(2.0, 1.0))
    with pytest.raises(RenderConfigError, match='NaN'):
        pos = np.full((24, 3), np.nan)
        quest.render(pos, np.tile([1.0, 0, 0, 0], (24, 1)))


def test_texture_bank_draws_from_a_fixed_set_and_leaves_other_factors_alone():
    banked, fresh = RandomizationConfig(texture_bank=8), RandomizationConfig(texture_bank=0)
    frames = [(sample(banked, (3, 1, i), 4), sample(fresh, (3, 1, i), 4)) for i in range(40)]
    assert {a.sky_seed for a, _ in frames} <= set(range(8))
    assert {a.floor_seed for a, _ in frames} <= set(range(8))
    assert len({b.sky_seed for _, b in frames}) == 40  # a new texture every frame
    for a, b in frames:
        assert (a.sky_seed, a.floor_seed) == (b.sky_seed % 8, b.floor_seed % 8)
        assert replace(a, sky_seed=0, floor_seed=0) == replace(b, sky_seed=0, floor_seed=0)
    with pytest.raises(RenderConfigError, match='texture_bank'):
        RandomizationConfig(texture_bank=-1)


def test_texture_slots_are_least_recently_used():
    from simxr_data.core.textures import TextureSlots
    slots = TextureSlots(3, -1)
    assert slots.lookup(-1) == (0, False)  # the scene's own texture
    assert [slots.lookup(s) for s in (5, 6)] == [(1, True), (2, True)]
    assert slots.lookup(5) == (1, False)
    assert slots.lookup(7) == (0, True)    # evicts -1, the least recently used
    assert slots.lookup(6) == (2, False) and slots.lookup(-1) == (1, True)
    assert slots.misses == 4


def test_resident_textures_and_culling_leave_the_images_unchanged(track):
    """Texture slots and per-face culling only save work: every pixel stays the same."""
    rig = find_rig('quest2')
    config = RandomizationConfig(texture_bank=4)
    rands = [sample(config, (1, 2, i), 4) for i in range(6)]
    images = []
    for render_config in (RenderConfig(texture_slots=1, cull=False),
                          RenderConfig(texture_slots=4, cull=True)):
        with EgocentricRenderer(rig, render_config) as r:
            images.append([r.render(track.body_pos[i], track.body_quat[i], rand).images
                           for i, rand in enumerate(rands)])
            if render_config.cull:
                assert r._sky_slots.misses <= 4  # each bank texture synthesised once
    for a, b in zip(*images):
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])


def test_frustum_test_keeps_every_sphere_that_can_show():
    cam = find_rig('quest2').models('native')[0]
    plan = fisheye.plan((cam,), supersample=1.0)
    rng = np.random.default_rng(4)
    centres = rng.uniform(-2, 2, (3000, 3))
    radii = rng.uniform(0.0, 0.3, 3000)
    for face in plan.faces:
        keep = fisheye.spheres_in_face(face, np.zeros(3), face.rotation, centres, radii, 0.01)
        local = centres @ face.rotation
        # Sample points of every sphere: any that falls inside the frustum must be kept.
        for _ in range(20):
            d = rng.normal(size=(3000, 3))
            p = local + d / np.linalg.norm(d, axis=1, keepdims=True) * radii[:, None] * 0.999
            z = np.maximum(p[:, 2], 1e-9)
            inside = ((p[:, 2] > 0.01) & (p[:, 0] / z > face.a_min) & (p[:, 0] / z < face.a_max)
                      & (p[:, 1] / z > face.b_min) & (p[:, 1] / z < face.b_max))
            assert not (inside & ~keep).any()
        assert 0 < keep.sum() < len(keep)  # it does drop spheres


def test_a_resized_renderer_draws_what_a_new_one_of_that_size_draws(track):
    rig = find_rig('aria')
    rand = sample(RandomizationConfig(), (2, 3, 4), 2)
    with EgocentricRenderer(rig, RenderConfig(height_scale=0.9)) as fresh:
        want = fresh.render(track.body_pos[5], track.body_quat[5], rand).images
    with EgocentricRenderer(rig, RenderConfig()) as reused:
        before = reused.render(track.body_pos[5], track.body_quat[5], rand).images
        reused.set_height_scale(0.9)
        got = reused.render(track.body_pos[5], track.body_quat[5], rand).images
        assert reused.config.height_scale == 0.9
        with pytest.raises(RenderConfigError, match='height_scale'):
            reused.set_height_scale(2.0)
    for name in want:
        np.testing.assert_array_equal(got[name], want[name])
    assert any((before[n] != want[n]).any() for n in want)  # the size does show


def test_camera_effects_equal_the_per_pixel_formula():
    """The tone curve and the in-place noise give the values of the plain float32 formula."""
    from simxr_data.core.randomization import CameraRandomization, postprocess
    rng = np.random.default_rng(9)
    image = rng.integers(0, 256, (120, 160), dtype=np.uint8)
    valid = rng.uniform(size=image.shape) > 0.2
    for k, (gain, gamma, read, shot, blur) in enumerate(rng.uniform(
            (0.6, 0.8, 0.0, 0.0, 0.3), (1.6, 1.25, 6.0, 0.6, 1.2), (20, 5))):
        cam = CameraRandomization(gain=float(gain), gamma=float(gamma), read_noise=float(read),
                                  shot_noise=float(shot), blur_sigma=float(blur) * (k % 2),
                                  noise_seed=k)
        x = np.power(np.clip(image.astype(np.float32) * (cam.gain / 255.0), 0.0, 1.0),
                     cam.gamma) * 255.0
        if cam.blur_sigma > 0:
            x = cv2.GaussianBlur(x, (0, 0), cam.blur_sigma)
        sigma = np.sqrt(cam.read_noise ** 2 + cam.shot_noise ** 2 * x)
        x = x + np.random.default_rng(k).standard_normal(x.shape, dtype=np.float32) * sigma
        want = np.clip(x + 0.5, 0, 255).astype(np.uint8)
        want[~valid] = 0
        np.testing.assert_array_equal(postprocess(image, cam, valid), want)
