"""
Rig files: find a rig by name, read its YAML and check every field into a ``Rig``.

Every error names the file, the camera and the field, and says what is valid. The format and
its conventions are documented in ``config/rigs/quest2.yaml``; ``core/rig.py`` holds the
data classes it builds.
"""

from __future__ import annotations

from dataclasses import replace
import math
import os
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from simxr_sensors.core.lens import distort_theta
from simxr_sensors.core.rig import Pose, Rig, RigCamera
from simxr_sensors.errors import RigError
import yaml

#: Where the rig files of this package live in the source tree and in an install space.
PACKAGE = 'simxr_sensors'
RIG_SUBDIR = Path('config') / 'rigs'


class _Reader:
    """Typed access to one mapping of the YAML file, with errors naming the place."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, Mapping):
            raise RigError(f'{where}: expected a mapping of fields, got {type(data).__name__}')
        self.data, self.where, self.used = data, where, set()

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str) -> Any:
        if key not in self.data:
            raise RigError(f'{self.where}: missing field {key!r}')
        self.used.add(key)
        return self.data[key]

    def number(self, key: str, low: float = -math.inf, high: float = math.inf,
               default: Optional[float] = None, strict_low: bool = False) -> float:
        if default is not None and key not in self.data:
            return float(default)
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value):
            raise RigError(f'{self.where}: field {key!r} must be a finite number, got {value!r}')
        if value < low or value > high or (strict_low and value <= low):
            bound = f'> {low}' if strict_low else f'>= {low}'
            raise RigError(f'{self.where}: field {key!r} = {value!r} is impossible; it must be '
                           f'{bound} and <= {high}')
        return float(value)

    def text(self, key: str, default: Optional[str] = None) -> str:
        if default is not None and key not in self.data:
            return default
        value = self.raw(key)
        if not isinstance(value, str) or not value.strip():
            raise RigError(f'{self.where}: field {key!r} must be a non-empty string')
        return value

    def vector(self, key: str, n: int) -> tuple[float, ...]:
        value = self.raw(key)
        if not isinstance(value, (list, tuple)) or len(value) != n or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in value):
            raise RigError(f'{self.where}: field {key!r} must be a list of {n} finite numbers, '
                           f'got {value!r}')
        return tuple(float(v) for v in value)

    def sub(self, key: str) -> '_Reader':
        return _Reader(self.raw(key), f'{self.where}.{key}')

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise RigError(f'{self.where}: unknown field(s) {", ".join(map(repr, unknown))}; '
                           'check the spelling against config/rigs/quest2.yaml')


def _pose(reader: _Reader) -> Pose:
    xyz = reader.vector('xyz', 3)
    rpy = reader.vector('rpy_deg', 3)
    reader.finish()
    if max(abs(v) for v in xyz) > 1.0:
        raise RigError(f'{reader.where}: xyz {xyz} is more than 1 m from the parent frame; '
                       'positions are in metres')
    return Pose(xyz, tuple(math.radians(v) for v in rpy))


def _camera(reader: _Reader) -> RigCamera:
    name = reader.text('name')
    frame_id = reader.text('frame_id', default=f'headset_{name}')
    extrinsic = _pose(reader.sub('extrinsic'))
    res = reader.vector('resolution', 2)
    if any(v != int(v) or v < 8 or v > 8192 for v in res):
        raise RigError(f'{reader.where}: resolution {list(res)} must be two whole numbers of '
                       'pixels (width, height) between 8 and 8192')
    width, height = int(res[0]), int(res[1])
    intr = reader.sub('intrinsics')
    fx = intr.number('fx', 0.0, 100.0 * width, strict_low=True)
    fy = intr.number('fy', 0.0, 100.0 * height, strict_low=True)
    cx = intr.number('cx', -0.5, width - 0.5)
    cy = intr.number('cy', -0.5, height - 0.5)
    intr.finish()
    dist = reader.vector('distortion', 4)
    fps = reader.number('fps', 0.0, 1000.0, strict_low=True)
    rotation = reader.number('image_rotation_deg', default=0)
    if rotation not in (0, 90, 180, 270):
        raise RigError(f'{reader.where}: image_rotation_deg = {rotation:g} must be 0, 90, 180 '
                       'or 270')
    radius = None
    if reader.has('valid_radius_px'):
        radius = reader.number('valid_radius_px', 0.0, strict_low=True)
    reader.finish()
    cam = RigCamera(name=name, frame_id=frame_id, extrinsic=extrinsic, width=width,
                    height=height, fx=fx, fy=fy, cx=cx, cy=cy,
                    distortion=dist, fps=fps,  # type: ignore[arg-type]
                    image_rotation_deg=int(rotation), valid_radius_px=radius)
    _check_lens(cam, reader.where)
    return cam


def _check_lens(cam: RigCamera, where: str) -> None:
    """Check that the lens maps angles to radii monotonically over the whole image."""
    model = cam.native_model()
    corners = np.array([[-0.5, -0.5], [cam.width - 0.5, -0.5], [-0.5, cam.height - 0.5],
                        [cam.width - 0.5, cam.height - 0.5]])
    theta_d_max = float(np.max(np.hypot((corners[:, 0] - cam.cx) / cam.fx,
                                        (corners[:, 1] - cam.cy) / cam.fy)))
    if cam.valid_radius_px is not None:
        theta_d_max = min(theta_d_max, cam.valid_radius_px / min(cam.fx, cam.fy))
    theta = np.linspace(0.0, math.pi, 2001)
    theta_d = distort_theta(theta, cam.distortion)
    increasing = np.concatenate([[True], np.diff(theta_d) > 0.0])
    bad = np.nonzero(~increasing)[0]
    reach = float(theta_d[bad[0] - 1]) if bad.size else float(theta_d[-1])
    if reach < theta_d_max:
        raise RigError(
            f'{where}: impossible lens: distortion {list(cam.distortion)} with fx {cam.fx:g} '
            f'cannot reach the image edge (needs theta_d {theta_d_max:.3f}, the model turns '
            f'back or stops at {reach:.3f} rad); check fx/fy and the coefficients, or set '
            "valid_radius_px to the lens' image circle")
    if model.max_theta() > math.radians(175.0):
        raise RigError(f'{where}: the lens would see {math.degrees(model.max_theta()):.0f} deg '
                       'off axis; a camera of this project sees at most 175 deg (set '
                       'valid_radius_px or check fx/fy)')


def rig_from_dict(data: Any, where: str = 'rig') -> Rig:
    """Build and check a rig from the plain data of a rig file."""
    reader = _Reader(data, where)
    name = reader.text('name')
    description = reader.text('description', default=name)
    headset_frame = reader.text('headset_frame_id', default='headset')
    head_body = reader.text('head_body', default='Head')
    head_offset = _pose(reader.sub('head_offset'))
    training = reader.sub('training')
    tw = training.number('width', 8, 4096)
    th = training.number('height', 8, 4096)
    upright = training.raw('upright') if training.has('upright') else False
    if not isinstance(upright, bool):
        raise RigError(f"{training.where}: field 'upright' must be true or false")
    training.finish()
    raw_cams = reader.raw('cameras')
    if not isinstance(raw_cams, list) or not raw_cams:
        raise RigError(f"{where}: field 'cameras' must be a non-empty list of cameras")
    cams = []
    for i, item in enumerate(raw_cams):
        label = item.get('name', i) if isinstance(item, Mapping) else i
        cams.append(_camera(_Reader(item, f'{where}: camera {label!r}')))
    names = [c.name for c in cams]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise RigError(f'{where}: camera names must be unique; repeated: {", ".join(dupes)}')
    frames = [c.frame_id for c in cams] + [headset_frame]
    if len(set(frames)) != len(frames):
        raise RigError(f'{where}: frame ids must be unique (cameras and headset): {frames}')
    reader.finish()
    if tw != int(tw) or th != int(th):
        raise RigError(f'{training.where}: width and height must be whole numbers of pixels')
    return Rig(name=name, description=description, headset_frame_id=headset_frame,
               head_body=head_body, head_offset=head_offset, cameras=tuple(cams),
               training_size=(int(tw), int(th)), training_upright=upright)


def load_rig(path: os.PathLike | str) -> Rig:
    """Read and check a rig file; raise RigError saying what is wrong where."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise RigError(f'cannot read rig file {path}: {exc.strerror or exc}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RigError(f'rig file {path} is not valid YAML: {exc}') from None
    rig = rig_from_dict(data, where=str(path))
    return replace(rig, source=str(path))


def rig_dirs(env: Optional[Mapping[str, str]] = None) -> list[Path]:
    """Return the folders searched for rig files: install spaces first, then the sources."""
    value = (os.environ if env is None else env).get('AMENT_PREFIX_PATH', '')
    dirs = [Path(p) / 'share' / PACKAGE / RIG_SUBDIR for p in value.split(os.pathsep) if p]
    dirs.append(Path(__file__).resolve().parents[2] / RIG_SUBDIR)
    return [d for d in dirs if d.is_dir()]


def available_rigs(dirs: Optional[Sequence[Path]] = None) -> list[str]:
    """Return the names of the rig files found in ``dirs`` (default: ``rig_dirs()``)."""
    found = {p.stem for d in (rig_dirs() if dirs is None else dirs) for p in d.glob('*.yaml')}
    return sorted(found)


def find_rig(name_or_path: str, dirs: Optional[Sequence[Path]] = None) -> Rig:
    """Load a rig by name ('quest2') from the rig folders, or from a file path."""
    path = Path(name_or_path)
    if path.suffix in ('.yaml', '.yml') or os.sep in name_or_path:
        return load_rig(path)
    search = rig_dirs() if dirs is None else list(dirs)
    for folder in search:
        candidate = folder / f'{name_or_path}.yaml'
        if candidate.is_file():
            return load_rig(candidate)
    raise RigError(f'no rig called {name_or_path!r}; known rigs: '
                   f'{", ".join(available_rigs(search)) or "none"} (searched '
                   f'{", ".join(str(d) for d in search) or "nothing"}); or give a .yaml path')
