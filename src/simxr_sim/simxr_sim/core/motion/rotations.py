"""
Batched rotation helpers in numpy: quaternions are ``wxyz`` unit quaternions.

The project's one rotations module. Every function accepts arrays with arbitrary leading
(batch) dimensions. ``quat_to_mat``, ``mat_to_quat``, ``quat_slerp`` and the axis-angle
conversions also take a single rotation by a scalar path with the same results: the per-message
code of the nodes (a headset pose, one observation) calls them one rotation at a time, where
the batch code's array set-up would cost some ten times the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-12


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Return unit quaternions; zero quaternions become the identity."""
    q = np.asarray(q, dtype=np.float64)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = np.where(n > _EPS, q / np.maximum(n, _EPS), 0.0)
    out[..., 0] = np.where(n[..., 0] > _EPS, out[..., 0], 1.0)
    return out


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def _single(a: np.ndarray, shape: tuple[int, ...]) -> bool:
    return a.shape == shape and a.dtype == np.float64


def _quat_to_mat_1(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n <= _EPS:
        return np.eye(3)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    if _single(q, (4,)):
        return _quat_to_mat_1(q)
    w, x, y, z = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=-1).reshape(w.shape + (3, 3))


def _mat_to_quat_1(m: np.ndarray) -> np.ndarray:
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = m.tolist()
    tr = m00 + m11 + m22
    best = max(range(4), key=(tr, m00, m11, m22).__getitem__)  # the batch code's argmax
    if best == 0:
        q = (1 + tr, m21 - m12, m02 - m20, m10 - m01)
    elif best == 1:
        q = (m21 - m12, 1 + 2 * m00 - tr, m01 + m10, m02 + m20)
    elif best == 2:
        q = (m02 - m20, m01 + m10, 1 + 2 * m11 - tr, m12 + m21)
    else:
        q = (m10 - m01, m02 + m20, m12 + m21, 1 + 2 * m22 - tr)
    n = math.sqrt(sum(v * v for v in q))
    sign = -1.0 if q[0] < 0 else 1.0
    return np.array([sign * v / n for v in q])


def mat_to_quat(m: np.ndarray) -> np.ndarray:
    """Convert rotation matrices (..., 3, 3) to unit quaternions (w >= 0), Shepperd's method."""
    m = np.asarray(m, dtype=np.float64)
    if _single(m, (3, 3)):
        return _mat_to_quat_1(m)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = np.stack([
        np.stack([1 + tr, m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0],
                  m[:, 1, 0] - m[:, 0, 1]], -1),
        np.stack([m[:, 2, 1] - m[:, 1, 2], 1 + 2 * m[:, 0, 0] - tr, m[:, 0, 1] + m[:, 1, 0],
                  m[:, 0, 2] + m[:, 2, 0]], -1),
        np.stack([m[:, 0, 2] - m[:, 2, 0], m[:, 0, 1] + m[:, 1, 0], 1 + 2 * m[:, 1, 1] - tr,
                  m[:, 1, 2] + m[:, 2, 1]], -1),
        np.stack([m[:, 1, 0] - m[:, 0, 1], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1],
                  1 + 2 * m[:, 2, 2] - tr], -1),
    ], axis=1)
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], -1)
    best = np.argmax(diag, axis=-1)
    q = cand[np.arange(len(m)), best]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(shape + (4,))


def axis_angle_to_mat(v: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vectors (..., 3) (axis * angle) to matrices (..., 3, 3)."""
    return quat_to_mat(axis_angle_to_quat(v))


def axis_angle_to_quat(v: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) to unit quaternions (..., 4)."""
    v = np.asarray(v, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle with its limit 1/2 at zero.
    k = np.where(angle > 1e-8, np.sin(half) / np.maximum(angle, 1e-8), 0.5 - angle ** 2 / 48.0)
    return np.concatenate([np.cos(half), v * k], axis=-1)


def _quat_to_axis_angle_1(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n <= _EPS:
        return np.zeros(3)
    sign = -1.0 if w < 0 else 1.0
    w, x, y, z = (sign * v / n for v in (w, x, y, z))
    s = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(s, w) / s if s > 1e-8 else 2.0
    return np.array([x * k, y * k, z * k])


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """Convert unit quaternions (..., 4) to rotation vectors (..., 3), angle in [0, pi]."""
    q = np.asarray(q, dtype=np.float64)
    if _single(q, (4,)):
        return _quat_to_axis_angle_1(q)
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    k = np.where(s > 1e-8, angle / np.maximum(s, 1e-8), 2.0)
    return q[..., 1:] * k


def mat_to_axis_angle(m: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) to rotation vectors (..., 3)."""
    return quat_to_axis_angle(mat_to_quat(m))


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotations about x by angles ``a`` (...,) -> (..., 3, 3)."""
    return _rot_axis(a, 0)


def rot_y(a: np.ndarray) -> np.ndarray:
    """Rotations about y by angles ``a`` (...,) -> (..., 3, 3)."""
    return _rot_axis(a, 1)


def rot_z(a: np.ndarray) -> np.ndarray:
    """Rotations about z by angles ``a`` (...,) -> (..., 3, 3)."""
    return _rot_axis(a, 2)


def _rot_axis(a: np.ndarray, axis: int) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros(a.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def euler_to_mat(angles: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic euler angles (..., 3), applied in ``order`` (e.g. 'ZXY': Rz @ Rx @ Ry)."""
    angles = np.asarray(angles, dtype=np.float64)
    if len(order) != 3 or set(order.upper()) - set('XYZ'):
        raise ValueError(f'euler order must be three letters of XYZ, got {order!r}')
    fns = {'X': rot_x, 'Y': rot_y, 'Z': rot_z}
    m = fns[order[0].upper()](angles[..., 0])
    for k in (1, 2):
        m = m @ fns[order[k].upper()](angles[..., k])
    return m


def mat_to_euler_xyz(m: np.ndarray, ranges: np.ndarray | None = None) -> np.ndarray:
    """
    Intrinsic XYZ angles (..., 3) with ``m = Rx(a) @ Ry(b) @ Rz(c)``.

    Of the two solutions, the one with the smaller norm is returned, measured in units of
    ``ranges`` (..., 3) (half-ranges per axis) when given: so a knee bent past 90 degrees about
    y stays a pure y rotation instead of the (pi, pi - b, pi) twin.
    """
    m = np.asarray(m, dtype=np.float64)
    sb = np.clip(m[..., 0, 2], -1.0, 1.0)
    b = np.arcsin(sb)
    cb = np.cos(b)
    lock = cb < 1e-6
    a = np.where(lock, np.arctan2(m[..., 2, 1], m[..., 1, 1]),
                 np.arctan2(-m[..., 1, 2], m[..., 2, 2]))
    c = np.where(lock, 0.0, np.arctan2(-m[..., 0, 1], m[..., 0, 0]))
    sol1 = np.stack([a, b, c], axis=-1)
    sol2 = np.stack([a + np.pi, np.pi - b, c + np.pi], axis=-1)
    sol2 = np.where(lock[..., None], sol1, (sol2 + np.pi) % (2 * np.pi) - np.pi)
    scale = 1.0 if ranges is None else 1.0 / np.maximum(np.asarray(ranges), 1e-3)
    n1 = np.sum((sol1 * scale) ** 2, axis=-1)
    n2 = np.sum((sol2 * scale) ** 2, axis=-1)
    return np.where((n2 < n1)[..., None], sol2, sol1)


def _quat_slerp_1(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    a = [float(v) for v in q0]
    b = [float(v) for v in q1]
    na, nb = math.sqrt(sum(v * v for v in a)), math.sqrt(sum(v * v for v in b))
    a = [v / na for v in a] if na > _EPS else [1.0, 0.0, 0.0, 0.0]
    b = [v / nb for v in b] if nb > _EPS else [1.0, 0.0, 0.0, 0.0]
    dot = sum(u * v for u, v in zip(a, b))
    if dot < 0:
        b, dot = [-v for v in b], -dot
    theta = math.acos(min(max(dot, -1.0), 1.0))
    sin = math.sin(theta)
    if sin < 1e-6:
        w0, w1 = 1.0 - t, t
    else:
        w0, w1 = math.sin((1.0 - t) * theta) / sin, math.sin(t * theta) / sin
    out = [w0 * u + w1 * v for u, v in zip(a, b)]
    n = math.sqrt(sum(v * v for v in out))
    return np.array([v / n for v in out]) if n > _EPS else np.array([1.0, 0.0, 0.0, 0.0])


def quat_slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation along the shorter arc; ``t`` broadcasts as (..., 1)."""
    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    if _single(q0, (4,)) and _single(q1, (4,)) and np.ndim(t) == 0:
        return _quat_slerp_1(q0, q1, float(t))
    q0 = quat_normalize(q0)
    q1 = quat_normalize(q1)
    t = np.asarray(t, dtype=np.float64)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-6
    w0 = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, sin))
    w1 = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, sin))
    return quat_normalize(w0 * q0 + w1 * q1)


def rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Minimal rotations (..., 3, 3) taking directions ``u`` onto ``v`` (need not be unit)."""
    u = _unit(u)
    v = _unit(v)
    axis = np.cross(u, v)
    s = np.linalg.norm(axis, axis=-1, keepdims=True)
    c = np.sum(u * v, axis=-1, keepdims=True)
    # Antiparallel: rotate pi about any axis orthogonal to u.
    ortho = np.cross(u, np.array([1.0, 0.0, 0.0]))
    ortho = np.where(np.linalg.norm(ortho, axis=-1, keepdims=True) < 1e-6,
                     np.cross(u, np.array([0.0, 1.0, 0.0])), ortho)
    anti = (s < 1e-9) & (c < 0)
    axis = np.where(anti, _unit(ortho), np.where(s > 1e-12, axis / np.maximum(s, 1e-12), 0.0))
    angle = np.arctan2(s, c)
    angle = np.where(anti, np.pi, angle)
    return axis_angle_to_mat(axis * angle)


def frame_from_vectors(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), columns (p, s', p x s'), ``s'`` = ``s`` made orthogonal."""
    p = _unit(primary)
    s = secondary - np.sum(secondary * p, axis=-1, keepdims=True) * p
    s = _unit(s)
    return np.stack([p, s, np.cross(p, s)], axis=-1)


def project_to_so3(m: np.ndarray) -> np.ndarray:
    """Nearest rotation matrices (..., 3, 3) of arbitrary matrices (chordal mean projection)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u = u.copy()
    u[..., :, 2] *= d[..., None]
    return u @ vt


def heading_yaw(rot: np.ndarray) -> np.ndarray:
    """
    Return the yaw (rad, shape ``(...)``) of rotations' x axes projected on the floor (Z up).

    ``rot`` is (..., 3, 3), a NumPy array or a torch tensor (tensor methods only).
    """
    x, y = rot[..., 0, 0], rot[..., 1, 0]
    return np.arctan2(y, x) if isinstance(rot, np.ndarray) else y.atan2(x)


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, _EPS)


def axis_angle_to_mat_torch(v: 'torch.Tensor') -> 'torch.Tensor':  # noqa: F821
    """
    Rodrigues for torch tensors: rotation vectors (..., 3) to matrices (..., 3, 3).

    Differentiable everywhere, zero included (the Taylor series below 1e-4 rad): the world
    model of ``simxr_policy`` integrates angular velocities with it inside a rollout that is
    back-propagated. Tensor methods only, so this module needs no torch import.
    """
    theta2 = (v * v).sum(-1, keepdim=True)[..., None]  # (..., 1, 1)
    small = theta2 < 1e-8
    safe2 = theta2.clamp_min(1e-8)
    theta = safe2.sqrt()
    a = (theta.sin() / theta).where(~small, 1.0 - theta2 / 6.0)
    b = ((1.0 - theta.cos()) / safe2).where(~small, 0.5 - theta2 / 24.0)
    k = v.new_zeros(v.shape + (3,))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -z, y, -x
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = z, -y, x
    eye = v.new_zeros(v.shape + (3,))
    eye[..., 0, 0] = eye[..., 1, 1] = eye[..., 2, 2] = 1.0
    return eye + a * k + b * (k @ k)
