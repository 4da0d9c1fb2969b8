"""
True equidistant fisheye images from pinhole renders: cube-map faces, cropped, then remapped.

MuJoCo renders pinhole views only. For each fisheye camera every valid pixel's ray (the
inverse of the rig's equidistant model, ``simxr_sensors.core.lens.unproject_pixels``) is
assigned to one of five cube faces about the optical axis (front, right, left, down, up);
each face is rendered as an off-axis pinhole view cropped to the rays that fall on it, at the
sampling density the fisheye needs there (times ``supersample``). All faces of all cameras
are packed into one GL buffer (an *atlas*), read back once per frame, and each camera's image
is one ``cv2.remap`` of the atlas. The maps are exact up to the bilinear interpolation and
OpenCV's 1/32-pixel map precision.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from simxr_data.errors import RenderConfigError
from simxr_sensors.core.lens import unproject_pixels
from simxr_sensors.core.rig import CameraModel

#: Face axes (columns: face x right, y down, z forward) in the optical frame.
FACE_ROTATIONS = (
    np.eye(3),                                                    # front (+z)
    np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),  # right (+x)
    np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),  # left (-x)
    np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # down (+y)
    np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # up (-y)
)
MARGIN_PX = 2.0


@dataclass(frozen=True)
class Face:
    """One pinhole view of a camera: axes in the optical frame, tangent extents, size."""

    camera: int
    rotation: np.ndarray  # 3x3, columns = face x (right), y (down), z (forward) in optical
    a_min: float
    a_max: float
    b_min: float
    b_max: float
    width: int
    height: int
    left: int = 0       # placement in the atlas (GL coordinates, origin bottom-left)
    bottom: int = 0


@dataclass(frozen=True)
class FisheyePlan:
    """Faces of every camera placed in one atlas, and each camera's remap tables."""

    cameras: tuple[CameraModel, ...]
    faces: tuple[Face, ...]
    atlas_size: tuple[int, int]  # width, height
    maps: tuple[tuple[np.ndarray, np.ndarray], ...]  # per camera (map_x, map_y) float32
    valid: tuple[np.ndarray, ...]  # per camera bool (H, W): inside the lens' image circle


def pixel_rays(cam: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """Return unit rays (H, W, 3) in the optical frame of every pixel and the valid mask."""
    v, u = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    rays = unproject_pixels(uv, cam.fx, cam.fy, cam.cx, cam.cy, cam.d)
    valid = cam.in_image(uv)
    return rays.reshape(cam.height, cam.width, 3), valid.reshape(cam.height, cam.width)


def _face_of(rays: np.ndarray) -> np.ndarray:
    """Index of the cube face (FACE_ROTATIONS order) each ray falls on."""
    scores = np.stack([rays[..., 2], rays[..., 0], -rays[..., 0], rays[..., 1], -rays[..., 1]],
                      axis=-1)
    return np.argmax(scores, axis=-1)


def _plan_camera(index: int, cam: CameraModel, supersample: float, max_face: int
                 ) -> tuple[list[Face], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rays, valid = pixel_rays(cam)
    if cam.max_theta() > math.radians(134.0):
        raise RenderConfigError(f'camera {cam.name}: the renderer covers rays up to 134 deg '
                                'off axis (five cube faces); limit valid_radius_px')
    face_id = _face_of(rays)
    faces: list[Face] = []
    face_of_pixel = np.full(face_id.shape, -1, dtype=np.int32)
    coord_a = np.zeros(face_id.shape)
    coord_b = np.zeros(face_id.shape)
    for f, rot in enumerate(FACE_ROTATIONS):
        mask = valid & (face_id == f)
        if not mask.any():
            continue
        local = rays @ rot  # coordinates in the face frame
        z = np.maximum(local[..., 2], 1e-6)
        a, b = local[..., 0] / z, local[..., 1] / z
        # Density: tangent-plane step between neighbouring fisheye pixels on this face.
        da = np.hypot(np.diff(a, axis=1, append=a[:, -1:]),
                      np.diff(b, axis=1, append=b[:, -1:]))
        db = np.hypot(np.diff(a, axis=0, append=a[-1:]), np.diff(b, axis=0, append=b[-1:]))
        step = np.minimum(np.where(da > 0, da, np.inf), np.where(db > 0, db, np.inf))[mask]
        pitch = float(np.percentile(step[np.isfinite(step)], 5)) / supersample
        a_min, a_max = float(a[mask].min()), float(a[mask].max())
        b_min, b_max = float(b[mask].min()), float(b[mask].max())
        pad = MARGIN_PX * pitch
        a_min, a_max, b_min, b_max = a_min - pad, a_max + pad, b_min - pad, b_max + pad
        width = int(math.ceil((a_max - a_min) / pitch))
        height = int(math.ceil((b_max - b_min) / pitch))
        scale = min(1.0, max_face / max(width, height))
        width, height = max(2, int(width * scale)), max(2, int(height * scale))
        # Keep square pixels: grow the extents to the rounded size.
        a_max = a_min + width * pitch / scale
        b_max = b_min + height * pitch / scale
        faces.append(Face(index, rot, a_min, a_max, b_min, b_max, width, height))
        face_of_pixel[mask] = len(faces) - 1
        coord_a[mask], coord_b[mask] = a[mask], b[mask]
    return faces, face_of_pixel, coord_a, coord_b, valid


def _pack(faces: list[Face], max_width: int) -> tuple[list[tuple[int, int]], tuple[int, int]]:
    """Shelf-pack faces (tallest first) into rows of at most ``max_width`` pixels."""
    order = sorted(range(len(faces)), key=lambda i: -faces[i].height)
    places: list[tuple[int, int]] = [(0, 0)] * len(faces)
    x = y = shelf = 0
    width = 0
    for i in order:
        f = faces[i]
        if x + f.width > max_width and x > 0:
            y, x, shelf = y + shelf, 0, 0
        places[i] = (x, y)
        x += f.width
        shelf = max(shelf, f.height)
        width = max(width, x)
    return places, (width, y + shelf)


def plan(cameras: tuple[CameraModel, ...], supersample: float = 1.0, max_face: int = 2048,
         atlas_width: int = 2048) -> FisheyePlan:
    """Plan the faces, the atlas and the remap tables of these cameras."""
    if not 0.5 <= supersample <= 4.0:
        raise RenderConfigError(f'supersample = {supersample} must be in [0.5, 4]')
    per_cam = [_plan_camera(i, c, supersample, max_face) for i, c in enumerate(cameras)]
    faces = [f for p in per_cam for f in p[0]]
    places, size = _pack(faces, max(atlas_width, max(f.width for f in faces)))
    # GL rows count from the bottom: put the first shelf at the top of the buffer.
    placed = [Face(f.camera, f.rotation, f.a_min, f.a_max, f.b_min, f.b_max, f.width,
                   f.height, left=x, bottom=size[1] - y - f.height)
              for f, (x, y) in zip(faces, places)]
    maps, valids = [], []
    first = 0
    for cam_faces, face_of_pixel, a, b, valid in per_cam:
        map_x = np.full(face_of_pixel.shape, -10.0, dtype=np.float32)
        map_y = np.full(face_of_pixel.shape, -10.0, dtype=np.float32)
        for k in range(len(cam_faces)):
            f = placed[first + k]
            m = face_of_pixel == k
            col = (a[m] - f.a_min) / (f.a_max - f.a_min) * f.width - 0.5
            row_top = (b[m] - f.b_min) / (f.b_max - f.b_min) * f.height - 0.5
            map_x[m] = f.left + col
            # Pixel rows as read back from GL (bottom row first), unflipped.
            map_y[m] = f.bottom + (f.height - 1 - row_top)
        first += len(cam_faces)
        maps.append((map_x, map_y))
        valids.append(valid)
    return FisheyePlan(tuple(cameras), tuple(placed), size, tuple(maps), tuple(valids))


def spheres_in_face(face: Face, origin: np.ndarray, axes: np.ndarray, centres: np.ndarray,
                    radii: np.ndarray, near: float, margin: float = 1e-3) -> np.ndarray:
    """
    Return which spheres may show in a face's pinhole view (a conservative frustum test).

    ``axes`` are the face's x (right), y (down), z (forward) axes in the world (columns) and
    ``origin`` its centre of projection; a sphere is dropped only when it lies wholly behind
    the near plane or outside one of the four side planes (by more than ``margin``), so
    drawing only the kept ones gives the same pixels.
    """
    local = (np.asarray(centres, dtype=np.float64) - origin) @ axes
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    r = np.asarray(radii, dtype=np.float64) + margin
    keep = z + r > near
    for t, sign, c in ((face.a_min, -1.0, x), (face.a_max, 1.0, x),
                       (face.b_min, -1.0, y), (face.b_max, 1.0, y)):
        # Side plane c = t z through the origin; outward distance sign (c - t z) / |n|.
        keep &= sign * (c - t * z) < r * math.sqrt(1.0 + t * t)
    return keep
