"""
Headset rig descriptions: cameras, their extrinsics and fisheye lenses, as data.

A rig is one YAML file (``config/rigs/<name>.yaml``, see ``quest2.yaml`` for the format and
the conventions); a new headset is a new file. ``load_rig`` reads and checks it into frozen
dataclasses; every error names the file, the camera and the field, and says what is valid.

Frames (REP-103): the headset frame has x out of the wearer's face, y to the left, z up. A
camera's ``extrinsic`` is the pose of its *body* frame (x along the optical axis, y left,
z up) in the headset frame. Its *optical* frame (z forward, x right, y down, as OpenCV and
``sensor_msgs/CameraInfo`` use) is the body frame turned by ``BODY_TO_OPTICAL`` and then
rolled about the optical axis by the in-image rotation: the raw image shows the scene rotated
clockwise by ``image_rotation_deg``.

Lens model: ROS ``equidistant`` (OpenCV ``cv2.fisheye``): a ray at angle ``theta`` from the
optical axis lands at radius ``r = theta_d`` in normalized coordinates, with
``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``; then
``u = fx x + cx``, ``v = fy y + cy`` (no skew). Pixel centres are at integer coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
import os
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
# One matrix -> quaternion conversion for the package (the rig's public name for it).
from simxr_sensors.errors import RigError
from simxr_sim.core.motion.rotations import euler_to_mat, mat_to_quat, rot_z
import yaml

#: Distortion model name of ``sensor_msgs/CameraInfo`` for OpenCV fisheye lenses.
EQUIDISTANT = 'equidistant'
#: Rotation of the optical frame (columns: its x, y, z axes) in the camera body frame.
BODY_TO_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
#: Where the rig files of this package live in the source tree and in an install space.
PACKAGE = 'simxr_sensors'
RIG_SUBDIR = Path('config') / 'rigs'


@dataclass(frozen=True)
class Pose:
    """
    A rigid pose of a child frame in a parent frame.

    Fields:
        xyz: position of the child origin in the parent frame (m).
        rpy: roll, pitch, yaw (rad; fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll)).

    """

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def rotation(self) -> np.ndarray:
        """Return the 3x3 rotation of the child axes in the parent frame."""
        roll, pitch, yaw = self.rpy  # fixed axes x, y, z: Rz(yaw) Ry(pitch) Rx(roll)
        return euler_to_mat(np.array([yaw, pitch, roll]), 'ZYX')

    @property
    def translation(self) -> np.ndarray:
        """Return the position as a numpy array (m)."""
        return np.array(self.xyz, dtype=np.float64)

    @property
    def quat_wxyz(self) -> np.ndarray:
        """Return the rotation as a unit quaternion, w first."""
        return mat_to_quat(self.rotation)

    def matrix(self) -> np.ndarray:
        """Return the 4x4 homogeneous transform child -> parent."""
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = self.rotation, self.translation
        return out


# ---------------------------------------------------------------------------------------------
# The equidistant lens


def distort_theta(theta: np.ndarray, d: Sequence[float]) -> np.ndarray:
    """Return ``theta_d`` of the equidistant model for angles ``theta`` (rad)."""
    t2 = np.asarray(theta, dtype=np.float64) ** 2
    k1, k2, k3, k4 = d
    return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))


def undistort_theta(theta_d: np.ndarray, d: Sequence[float], iterations: int = 20
                    ) -> np.ndarray:
    """Invert ``distort_theta`` by Newton's method (valid where it is increasing)."""
    theta_d = np.asarray(theta_d, dtype=np.float64)
    if not any(d):
        return theta_d.copy()
    k1, k2, k3, k4 = d
    theta = theta_d.copy()
    for _ in range(iterations):
        t2 = theta * theta
        f = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - theta_d
        df = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
        theta = theta - f / np.where(np.abs(df) < 1e-9, 1e-9, df)
    return theta


def project_points(points: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                   d: Sequence[float]) -> np.ndarray:
    """
    Project points in the optical frame (N, 3) to pixels (N, 2) with the equidistant model.

    Works for rays beyond 90 degrees from the axis (z <= 0) as long as theta_d stays
    increasing; the origin maps to the principal point.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    rxy = np.hypot(p[:, 0], p[:, 1])
    theta = np.arctan2(rxy, p[:, 2])
    theta_d = distort_theta(theta, d)
    scale = np.where(rxy > 1e-12, theta_d / np.maximum(rxy, 1e-12), 1.0)
    return np.stack([fx * p[:, 0] * scale + cx, fy * p[:, 1] * scale + cy], axis=1)


def unproject_pixels(uv: np.ndarray, fx: float, fy: float, cx: float, cy: float,
                     d: Sequence[float]) -> np.ndarray:
    """Return unit ray directions (N, 3) in the optical frame of pixels (N, 2)."""
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    x, y = (uv[:, 0] - cx) / fx, (uv[:, 1] - cy) / fy
    theta_d = np.hypot(x, y)
    theta = undistort_theta(theta_d, d)
    s = np.where(theta_d > 1e-12, np.sin(theta) / np.maximum(theta_d, 1e-12), 1.0)
    return np.stack([x * s, y * s, np.cos(theta)], axis=1)


# ---------------------------------------------------------------------------------------------
# Cameras


@dataclass(frozen=True)
class CameraInfoData:
    """The field values of one ``sensor_msgs/CameraInfo`` (plain data; no ROS types)."""

    frame_id: str
    width: int
    height: int
    distortion_model: str
    d: tuple[float, ...]
    k: tuple[float, ...]
    r: tuple[float, ...]
    p: tuple[float, ...]
    binning_x: int = 0
    binning_y: int = 0


def _resampled(camera, width: int, height: int):
    """
    Return ``camera`` (a CameraModel or RigCamera) resampled to ``width`` x ``height``.

    Pixel centres stay on pixel centres: c' = (c + 0.5) * s - 0.5.
    """
    sx, sy = width / camera.width, height / camera.height
    radius = None if camera.valid_radius_px is None else camera.valid_radius_px * min(sx, sy)
    return replace(camera, width=int(width), height=int(height), fx=camera.fx * sx,
                   fy=camera.fy * sy, cx=(camera.cx + 0.5) * sx - 0.5,
                   cy=(camera.cy + 0.5) * sy - 0.5, valid_radius_px=radius)


@dataclass(frozen=True)
class CameraModel:
    """
    One camera as images are produced: size, intrinsics, lens and optical-frame pose.

    ``R`` and ``t`` are the rotation (columns: optical x, y, z axes) and position of the
    optical frame in the headset frame. Derived from a ``RigCamera`` by ``RigCamera.model``.
    """

    name: str
    frame_id: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    d: tuple[float, float, float, float]
    R: tuple[tuple[float, float, float], ...]
    t: tuple[float, float, float]
    valid_radius_px: Optional[float] = None

    @property
    def rotation(self) -> np.ndarray:
        """Return the optical frame's rotation in the headset frame (3x3)."""
        return np.array(self.R, dtype=np.float64)

    @property
    def translation(self) -> np.ndarray:
        """Return the optical frame's origin in the headset frame (m)."""
        return np.array(self.t, dtype=np.float64)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the conventional name of the camera matrix
        """Return the 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def camera_info(self) -> CameraInfoData:
        """Return the CameraInfo of this camera (P = K with a zero fourth column)."""
        return CameraInfoData(
            frame_id=self.frame_id, width=self.width, height=self.height,
            distortion_model=EQUIDISTANT, d=tuple(float(v) for v in self.d),
            k=(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0),
            r=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            p=(self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0))

    def project_headset(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Project points given in the headset frame (N, 3).

        Returns pixels (N, 2) and a mask of the points that land inside the image and its
        valid circle.
        """
        p = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.translation) @ \
            self.rotation
        uv = project_points(p, self.fx, self.fy, self.cx, self.cy, self.d)
        return uv, self.in_image(uv) & (np.linalg.norm(p, axis=1) > 1e-9)

    def in_image(self, uv: np.ndarray) -> np.ndarray:
        """Return whether pixels (N, 2) lie inside the image and its valid circle."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        inside = ((uv[:, 0] >= -0.5) & (uv[:, 0] <= self.width - 0.5)
                  & (uv[:, 1] >= -0.5) & (uv[:, 1] <= self.height - 0.5))
        if self.valid_radius_px is not None:
            r = np.hypot(uv[:, 0] - self.cx, uv[:, 1] - self.cy)
            inside &= r <= self.valid_radius_px
        return inside

    def max_theta(self) -> float:
        """Return the largest angle (rad) from the axis that any valid pixel sees."""
        corners = np.array([[-0.5, -0.5], [self.width - 0.5, -0.5], [-0.5, self.height - 0.5],
                            [self.width - 0.5, self.height - 0.5]])
        x, y = (corners[:, 0] - self.cx) / self.fx, (corners[:, 1] - self.cy) / self.fy
        theta_d = float(np.max(np.hypot(x, y)))
        if self.valid_radius_px is not None:
            theta_d = min(theta_d, self.valid_radius_px / min(self.fx, self.fy))
        return float(undistort_theta(np.array([theta_d]), self.d)[0])

    def scaled(self, width: int, height: int) -> 'CameraModel':
        """Return this camera resampled to ``width`` x ``height`` (intrinsics scaled)."""
        return _resampled(self, width, height)

    def rotated_ccw(self, quarter_turns: int) -> 'CameraModel':
        """
        Return the camera whose image is this one's turned counter-clockwise (``np.rot90``).

        The optical frame is rolled with the image, so the same 3-D point projects to the
        pixel that ``np.rot90(image, quarter_turns)`` moves it to.
        """
        cam = self
        for _ in range(quarter_turns % 4):
            # np.rot90 (k=1): new (u', v') = (v, W - 1 - u); new optical axes x' = y, y' = -x.
            rot = cam.rotation
            cam = replace(cam, width=cam.height, height=cam.width, fx=cam.fy, fy=cam.fx,
                          cx=cam.cy, cy=cam.width - 1 - cam.cx,
                          R=_as_tuple3(np.stack([rot[:, 1], -rot[:, 0], rot[:, 2]], axis=1)))
        return cam


def _as_tuple3(rot: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    return tuple(tuple(float(v) for v in row) for row in rot)


@dataclass(frozen=True)
class RigCamera:
    """
    One camera of a rig as its file describes it (native resolution, raw orientation).

    Fields:
        name: camera name, unique in the rig (topics use it).
        frame_id: the TF frame of its optical frame.
        extrinsic: pose of the camera body frame (x along the optical axis) in the headset
            frame.
        width, height: native resolution (px).
        fx, fy, cx, cy: intrinsics (px) of the raw image.
        distortion: equidistant coefficients k1..k4.
        fps: frame rate (Hz).
        image_rotation_deg: 0, 90, 180 or 270: the raw image shows the scene rotated
            clockwise by this angle.
        valid_radius_px: radius of the lens' image circle about (cx, cy); pixels outside are
            black. None: the whole sensor is exposed.

    """

    name: str
    frame_id: str
    extrinsic: Pose
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, float, float, float]
    fps: float
    image_rotation_deg: int = 0
    valid_radius_px: Optional[float] = None

    def optical_rotation(self) -> np.ndarray:
        """Return the raw optical frame's rotation in the headset frame."""
        roll = rot_z(-math.radians(self.image_rotation_deg))
        return self.extrinsic.rotation @ BODY_TO_OPTICAL @ roll

    def native_model(self) -> CameraModel:
        """Return the camera at its native resolution and raw orientation."""
        return CameraModel(
            name=self.name, frame_id=self.frame_id, width=self.width, height=self.height,
            fx=self.fx, fy=self.fy, cx=self.cx, cy=self.cy, d=self.distortion,
            R=_as_tuple3(self.optical_rotation()), t=tuple(float(v) for v in self.extrinsic.xyz),
            valid_radius_px=self.valid_radius_px)

    def resampled(self, width: int, height: int) -> 'RigCamera':
        """Return this camera as a recording at ``width`` x ``height`` has it (scaled)."""
        return _resampled(self, width, height)

    def model(self, size: Optional[tuple[int, int]] = None, upright: bool = False
              ) -> CameraModel:
        """
        Return the camera as images of ``size`` = (width, height) see it.

        ``upright`` first turns the raw image counter-clockwise by ``image_rotation_deg``
        (so the scene is upright), then the image is resampled to ``size`` (None: native).
        """
        cam = self.native_model()
        if upright:
            cam = cam.rotated_ccw(self.image_rotation_deg // 90)
        if size is not None and tuple(size) != (cam.width, cam.height):
            cam = cam.scaled(*size)
        return cam

    def camera_info(self) -> CameraInfoData:
        """Return the CameraInfo of the raw, native-resolution images."""
        return self.native_model().camera_info()


@dataclass(frozen=True)
class Rig:
    """
    A headset: its cameras, where it sits on the head, and the policy's image size.

    Fields:
        name: rig name (e.g. 'quest2').
        description: one line for humans.
        headset_frame_id: TF frame of the headset.
        head_body: the humanoid body the headset is worn on.
        head_offset: pose of the headset frame in that body's frame.
        cameras: the cameras, in rig order (the order of views everywhere).
        training_size: (width, height) of the images the policy is trained on.
        training_upright: whether training images are turned upright first.
        source: the file it was read from ('' when built in code).

    """

    name: str
    description: str
    headset_frame_id: str
    head_body: str
    head_offset: Pose
    cameras: tuple[RigCamera, ...]
    training_size: tuple[int, int] = (160, 120)
    training_upright: bool = False
    source: str = field(default='', compare=False)

    @property
    def camera_names(self) -> tuple[str, ...]:
        """Return the camera names, in rig order."""
        return tuple(c.name for c in self.cameras)

    def camera(self, name: str) -> RigCamera:
        """Return the camera called ``name``."""
        for cam in self.cameras:
            if cam.name == name:
                return cam
        raise RigError(f'rig {self.name!r} has no camera {name!r}; it has '
                       f'{", ".join(self.camera_names)}')

    def models(self, resolution: str = 'training') -> tuple[CameraModel, ...]:
        """Return every camera's model at 'native' (raw) or 'training' resolution."""
        if resolution == 'native':
            return tuple(c.model() for c in self.cameras)
        if resolution == 'training':
            return tuple(c.model(self.training_size, self.training_upright)
                         for c in self.cameras)
        raise RigError(f'unknown resolution {resolution!r}; use native or training')

    def to_dict(self) -> dict[str, Any]:
        """Return the rig as the plain data of its YAML file (angles in degrees)."""
        def pose(p: Pose) -> dict[str, list[float]]:
            return {'xyz': list(p.xyz), 'rpy_deg': [math.degrees(v) for v in p.rpy]}
        cams = []
        for c in self.cameras:
            entry: dict[str, Any] = {
                'name': c.name, 'frame_id': c.frame_id, 'extrinsic': pose(c.extrinsic),
                'resolution': [c.width, c.height],
                'intrinsics': {'fx': c.fx, 'fy': c.fy, 'cx': c.cx, 'cy': c.cy},
                'distortion': list(c.distortion), 'fps': c.fps,
                'image_rotation_deg': c.image_rotation_deg}
            if c.valid_radius_px is not None:
                entry['valid_radius_px'] = c.valid_radius_px
            cams.append(entry)
        return {'name': self.name, 'description': self.description,
                'headset_frame_id': self.headset_frame_id, 'head_body': self.head_body,
                'head_offset': pose(self.head_offset),
                'training': {'width': self.training_size[0], 'height': self.training_size[1],
                             'upright': self.training_upright},
                'cameras': cams}


# ---------------------------------------------------------------------------------------------
# Loading and checking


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
