"""
Turn a raw mono camera image into the view the policy sees.

Steps, in order, each decided once per camera from the rig:

1. rotate: when the rig trains on upright images (``training.upright``), turn the raw image
   counter-clockwise by its ``image_rotation_deg`` (``np.rot90``), so the scene is upright;
2. crop: centre-crop to the aspect ratio of the policy's input (nothing when it already
   matches, as for the built-in rigs);
3. resize to the policy's input size (``cv2.INTER_AREA``: for whole-number factors this is
   the mean of each block of pixels, rounded);
4. mask (optional): zero the pixels outside the lens' image circle (``valid_radius_px``),
   so a policy never learns from the black corners' noise.

Images of another size go through ``Preprocessor.for_raw_size``: a training-size view (what
``simxr_data`` bags hold) is only masked, a smaller or larger recording is cropped and
resized as it is.

``output_model`` is the camera as the output views see it (intrinsics after all steps), the
same model ``simxr_sensors.core.rig`` gives for training images.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional

import cv2
import numpy as np

from simxr_sensors.core.rig import CameraModel, Rig, RigCamera
from simxr_sensors.errors import SensorsError

_INTERPOLATION = {'area': cv2.INTER_AREA, 'linear': cv2.INTER_LINEAR,
                  'nearest': cv2.INTER_NEAREST}


@dataclass(frozen=True)
class PreprocessConfig:
    """
    How raw images become policy views.

    Fields:
        width: output width (px); 0: the rig's training width.
        height: output height (px); 0: the rig's training height.
        upright: 'rig' (the rig's training.upright), 'on' or 'off'.
        fisheye_mask: zero the pixels outside the lens' image circle.
        interpolation: 'area', 'linear' or 'nearest'.

    """

    width: int = 0
    height: int = 0
    upright: str = 'rig'
    fisheye_mask: bool = True
    interpolation: str = 'area'

    def __post_init__(self) -> None:
        """Check the choices; every message names the field and what is valid."""
        if self.upright not in ('rig', 'on', 'off'):
            raise SensorsError(f'preprocess.upright = {self.upright!r}: use rig, on or off')
        if self.interpolation not in _INTERPOLATION:
            raise SensorsError(f'preprocess.interpolation = {self.interpolation!r}: use '
                               f'{", ".join(_INTERPOLATION)}')
        if self.width < 0 or self.height < 0:
            raise SensorsError("preprocess.width and height must be >= 0 (0: the rig's)")

    def output_size(self, rig: Rig) -> tuple[int, int]:
        """Return (width, height) of the views for ``rig``."""
        return (self.width or rig.training_size[0], self.height or rig.training_size[1])

    def is_upright(self, rig: Rig) -> bool:
        """Return whether raw images are turned upright first."""
        return rig.training_upright if self.upright == 'rig' else self.upright == 'on'


class Preprocessor:
    """The fixed pipeline of one camera (see the module docstring)."""

    def __init__(self, camera: RigCamera, size: tuple[int, int], upright: bool,
                 fisheye_mask: bool = True, interpolation: str = 'area') -> None:
        """Plan the steps for ``camera`` and precompute the mask."""
        self.camera = camera
        self._options = (upright, fisheye_mask, interpolation)
        self._sized: dict[tuple[int, int], 'Preprocessor'] = {}
        self.size = (int(size[0]), int(size[1]))
        self.quarter_turns = camera.image_rotation_deg // 90 if upright else 0
        self.interpolation = _INTERPOLATION[interpolation]
        model = camera.native_model().rotated_ccw(self.quarter_turns)
        w, h = model.width, model.height
        out_w, out_h = self.size
        if w * out_h > h * out_w:  # too wide: crop the width
            cw, ch = int(round(h * out_w / out_h)), h
        else:
            cw, ch = w, int(round(w * out_h / out_w))
        self.crop = ((w - cw) // 2, (h - ch) // 2, cw, ch)
        x0, y0 = self.crop[:2]
        cropped = replace(model, width=cw, height=ch, cx=model.cx - x0, cy=model.cy - y0)
        self.output_model: CameraModel = cropped.scaled(out_w, out_h) if (cw, ch) != self.size \
            else cropped
        self.mask: Optional[np.ndarray] = None
        if fisheye_mask and self.output_model.valid_radius_px is not None:
            m = self.output_model
            u, v = np.meshgrid(np.arange(out_w), np.arange(out_h))
            outside = np.hypot(u - m.cx, v - m.cy) > m.valid_radius_px
            if outside.any():
                self.mask = outside

    @property
    def raw_size(self) -> tuple[int, int]:
        """Return the (width, height) the raw images must have."""
        return (self.camera.width, self.camera.height)

    def for_raw_size(self, width: int, height: int) -> 'Preprocessor':
        """
        Return this pipeline for images of another size than the native one.

        An image of the output size is a view already, as ``simxr_data`` renders them at
        training resolution (turned upright where the rig trains upright): only the mask is
        applied. Any other size is a smaller or larger recording of the raw image; the steps
        run on it as it is, not resized to the native size first (for a quarter-size image
        that enlargement and its block-mean reduction give the same pixels, for 7.6 ms a
        frame). The output camera and its mask stay this pipeline's, so every size gives
        views of one camera. Each size's pipeline is made once and kept.
        """
        size = (int(width), int(height))
        if size == self.raw_size:
            return self
        if size not in self._sized:
            other = Preprocessor(self.camera.resampled(*size), self.size, *self._options)
            if size == self.size:
                other.quarter_turns, other.crop = 0, (0, 0, *size)
            other.output_model, other.mask = self.output_model, self.mask
            self._sized[size] = other
        return self._sized[size]

    def __call__(self, image: np.ndarray) -> np.ndarray:
        """Return the policy view (uint8, C-contiguous) of a raw (height, width) image."""
        img = np.rot90(image, self.quarter_turns) if self.quarter_turns else image
        x0, y0, cw, ch = self.crop
        if (x0, y0) != (0, 0) or (cw, ch) != img.shape[1::-1]:
            img = img[y0:y0 + ch, x0:x0 + cw]
        if (cw, ch) != self.size:
            img = cv2.resize(np.ascontiguousarray(img), self.size,
                             interpolation=self.interpolation)
        out = np.array(img, dtype=np.uint8, order='C', copy=True)
        if self.mask is not None:
            out[self.mask] = 0
        return out


def rig_preprocessors(rig: Rig, config: PreprocessConfig = PreprocessConfig()
                      ) -> tuple[Preprocessor, ...]:
    """Return one preprocessor per rig camera, in rig order."""
    size = config.output_size(rig)
    upright = config.is_upright(rig)
    return tuple(Preprocessor(cam, size, upright, config.fisheye_mask, config.interpolation)
                 for cam in rig.cameras)
