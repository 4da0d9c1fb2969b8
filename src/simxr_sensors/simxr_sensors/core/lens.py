"""
The equidistant fisheye lens (ROS ``equidistant``, OpenCV ``cv2.fisheye``), as pure functions.

A ray at angle ``theta`` from the optical axis lands at radius ``r = theta_d`` in normalized
coordinates, with ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``;
then ``u = fx x + cx``, ``v = fy y + cy`` (no skew). Pixel centres are at integer coordinates.
Points and rays are in the camera's optical frame (z forward, x right, y down).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: Distortion model name of ``sensor_msgs/CameraInfo`` for OpenCV fisheye lenses.
EQUIDISTANT = 'equidistant'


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
