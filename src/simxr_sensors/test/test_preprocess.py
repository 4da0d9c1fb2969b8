"""Preprocessing: in-image rotation, crop, resize, fisheye mask, against the rig models."""

from dataclasses import replace

import numpy as np
import pytest
from simxr_sensors.core.preprocess import (PreprocessConfig, Preprocessor, rig_preprocessors)
from simxr_sensors.core.rig_file import find_rig
from simxr_sensors.errors import SensorsError


@pytest.fixture(scope='module')
def quest2():
    return find_rig('quest2')


@pytest.fixture(scope='module')
def aria():
    return find_rig('aria')


def block_mean(img, f):
    h, w = img.shape
    return np.floor(img.reshape(h // f, f, w // f, f).astype(np.float64).mean(axis=(1, 3))
                    + 0.5).astype(np.uint8)


def test_quest2_resizes_without_rotation(quest2):
    rng = np.random.default_rng(0)
    pres = rig_preprocessors(quest2, PreprocessConfig(fisheye_mask=False))
    assert [p.quarter_turns for p in pres] == [0, 0, 0, 0]  # training.upright: false
    img = rng.integers(0, 256, (480, 640), dtype=np.uint8)
    out = pres[0](img)
    assert out.shape == (120, 160) and out.dtype == np.uint8 and out.flags['C_CONTIGUOUS']
    assert np.abs(out.astype(int) - block_mean(img, 4).astype(int)).max() <= 1


def test_aria_is_turned_upright(aria):
    pres = rig_preprocessors(aria, PreprocessConfig(fisheye_mask=False))
    assert pres[0].quarter_turns == 1 and pres[0].size == (120, 160)
    img = np.zeros((480, 640), np.uint8)
    img[:4, :4] = 255  # top-left corner of the raw image
    out = pres[0](img)
    assert out.shape == (160, 120)
    # np.rot90 (counter-clockwise) moves the raw top-left to the bottom-left.
    assert out[-1, 0] == 255 and out[0, 0] == 0
    assert np.array_equal(pres[0](img), block_mean(np.rot90(img), 4))


def test_output_model_matches_the_rig_training_model(quest2, aria):
    for rig in (quest2, aria):
        for pre, model in zip(rig_preprocessors(rig), rig.models('training')):
            out = pre.output_model
            for key in ('width', 'height', 'fx', 'fy', 'cx', 'cy', 'valid_radius_px'):
                assert getattr(out, key) == pytest.approx(getattr(model, key)), key
            assert np.allclose(out.rotation, model.rotation)


def test_fisheye_mask_zeroes_outside_the_image_circle(quest2):
    pre = rig_preprocessors(quest2)[0]
    out = pre(np.full((480, 640), 200, np.uint8))
    m = pre.output_model
    assert pre.mask is not None and out[0, 0] == 0 and out[int(m.cy), int(m.cx)] == 200
    assert out[0, 80] == 200  # the top edge centre is inside the 330 px circle
    assert (out == 0).sum() == pre.mask.sum()


def test_crop_to_a_different_aspect(quest2):
    cam = quest2.cameras[0]
    pre = Preprocessor(cam, (100, 100), upright=False, fisheye_mask=False)
    assert pre.crop == (80, 0, 480, 480)
    img = np.zeros((480, 640), np.uint8)
    img[:, 80:560] = 100
    assert np.all(pre(img) == 100)
    assert pre.output_model.cx == pytest.approx((cam.cx - 80 + 0.5) * 100 / 480 - 0.5)


def test_rotation_of_180_and_config_errors(quest2):
    rig = replace(quest2, training_upright=True)
    pres = rig_preprocessors(rig, PreprocessConfig(fisheye_mask=False, interpolation='nearest'))
    assert [p.quarter_turns for p in pres] == [0, 2, 1, 1]
    assert pres[2].size == (160, 120) and pres[2].crop == (0, 140, 480, 360)
    with pytest.raises(SensorsError, match='upright'):
        PreprocessConfig(upright='yes')
    with pytest.raises(SensorsError, match='interpolation'):
        PreprocessConfig(interpolation='cubic')


def test_a_training_size_view_is_only_masked(aria):
    # simxr_data's aria bags hold upright 120x160 views: turning them again (and squashing
    # them into the view's aspect) was a defect; they must come out as they are, masked.
    native = rig_preprocessors(aria)[0]
    img = np.random.default_rng(1).integers(1, 256, (480, 640), dtype=np.uint8)
    view = native(img)
    again = native.for_raw_size(120, 160)(view)
    assert np.array_equal(again, view)
    assert native.for_raw_size(640, 480) is native


def test_a_smaller_recording_goes_through_as_it_is(quest2, aria):
    rng = np.random.default_rng(2)
    for rig in (quest2, aria):
        for native in rig_preprocessors(rig):
            img = rng.integers(0, 256, (480, 640), dtype=np.uint8)
            half = block_mean(img, 2)                     # a 320x240 recording of it
            small = native.for_raw_size(320, 240)
            assert small.quarter_turns == native.quarter_turns
            assert small.output_model == native.output_model
            diff = small(half).astype(int) - native(img).astype(int)
            assert np.abs(diff).max() <= 1                # block means of block means
