"""
Headset rig descriptions: cameras, their extrinsics and fisheye lenses, as frozen data.

A rig is one YAML file (``config/rigs/<name>.yaml``, see ``quest2.yaml`` for the format and
the conventions); a new headset is a new file. ``core/rig_file.py`` finds, reads and checks
it into the classes here; ``core/lens.py`` is the lens model (ROS ``equidistant``).

Frames (REP-103): the headset frame has x out of the wearer's face, y to the left, z up. A
camera's ``extrinsic`` is the pose of its *body* frame (x along the optical axis, y left,
z up) in the headset frame. Its *optical* frame (z forward, x right, y down, as OpenCV and
``sensor_msgs/CameraInfo`` use) is the body frame turned by ``BODY_TO_OPTICAL`` and then
rolled about the optical axis by the in-image rotation: the raw image shows the scene rotated
clockwise by ``image_rotation_deg``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Any, Optional

import numpy as np
from simxr_sensors.core.lens import EQUIDISTANT, project_points, undistort_theta
from simxr_sensors.errors import RigError
# One matrix -> quaternion conversion for the package (the rig's public name for it).
from simxr_sim.core.motion.rotations import euler_to_mat, mat_to_quat, rot_z

#: Rotation of the optical frame (columns: its x, y, z axes) in the camera body frame.
BODY_TO_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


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
