"""
The SimXR paper's metrics (section 4), batched over frames, in millimetres.

Inputs are joint positions ``(T, J, 3)`` in metres, world frame (REP-103), predicted and
ground truth, over the same frames; J is usually the paper's 11 joints
(``smpl.METRIC_BODIES``). Definitions follow PHC's ``smpl_eval``:

- success: the head stays within 0.5 m of the headset (ground-truth head) at every frame;
- G-MPJPE: mean global joint position error;
- MPJPE: the paper's device-relative error: positions relative to the head (the headset);
- PA-MPJPE: error after Procrustes alignment per frame (rotation, translation and scale by
  SVD, reflection fixed);
- velocity and acceleration errors: of first differences ``x[t+1] - x[t]`` (mm/frame) and
  second differences ``x[t-1] - 2 x[t] + x[t+1]`` (mm/frame^2), not divided by dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_eval.errors import MetricInputError

SUCCESS_DISTANCE_M = 0.5


def _check(pred: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pred, truth = np.asarray(pred, dtype=np.float64), np.asarray(truth, dtype=np.float64)
    if pred.shape != truth.shape or pred.ndim != 3 or pred.shape[-1] != 3:
        raise MetricInputError(f'predicted and true positions must both be (T, J, 3); got '
                               f'{pred.shape} and {truth.shape}')
    if not (np.isfinite(pred).all() and np.isfinite(truth).all()):
        raise MetricInputError('positions contain NaN or Inf; drop those frames first')
    return pred, truth


def g_mpjpe(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return the global error per frame and joint (T, J), mm."""
    pred, truth = _check(pred, truth)
    return 1000.0 * np.linalg.norm(pred - truth, axis=-1)


def mpjpe_relative(pred: np.ndarray, truth: np.ndarray, anchor: int) -> np.ndarray:
    """Return the error with each pose relative to joint ``anchor`` (the head), (T, J) mm."""
    pred, truth = _check(pred, truth)
    return 1000.0 * np.linalg.norm(
        (pred - pred[:, anchor:anchor + 1]) - (truth - truth[:, anchor:anchor + 1]), axis=-1)


def procrustes_align(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return ``pred`` aligned to ``truth`` per frame by similarity (s R x + t), (T, J, 3)."""
    pred, truth = _check(pred, truth)
    mu_p, mu_t = pred.mean(axis=1, keepdims=True), truth.mean(axis=1, keepdims=True)
    p, t = pred - mu_p, truth - mu_t
    cov = np.einsum('tji,tjk->tik', t, p)            # (T, 3, 3) = sum_j t_j p_j^T
    u, sigma, vt = np.linalg.svd(cov)
    # Fix a reflection: flip the axis of the smallest singular value when det < 0.
    d = np.sign(np.linalg.det(u @ vt))
    fix = np.ones_like(sigma)
    fix[:, -1] = d
    rotation = u @ (fix[:, :, None] * vt)
    variance = (p ** 2).sum(axis=(1, 2))
    scale = (sigma * fix).sum(axis=1) / np.maximum(variance, 1e-12)
    return scale[:, None, None] * np.einsum('tik,tjk->tji', rotation, p) + mu_t


def pa_mpjpe(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return the error after per-frame Procrustes alignment (T, J), mm."""
    return g_mpjpe(procrustes_align(pred, truth), truth)


def velocity_error(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return the error of first differences (T-1, J), mm/frame."""
    pred, truth = _check(pred, truth)
    return 1000.0 * np.linalg.norm(np.diff(pred, axis=0) - np.diff(truth, axis=0), axis=-1)


def acceleration_error(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Return the error of second differences (T-2, J), mm/frame^2."""
    pred, truth = _check(pred, truth)

    def accel(x: np.ndarray) -> np.ndarray:
        return x[:-2] - 2.0 * x[1:-1] + x[2:]
    return 1000.0 * np.linalg.norm(accel(pred) - accel(truth), axis=-1)


@dataclass(frozen=True)
class EpisodeMetrics:
    """The paper's numbers for one episode (means over frames and joints)."""

    frames: int
    success: bool
    failure_frame: int            # first frame with the head off by > 0.5 m; frames if none
    g_mpjpe_mm: float
    mpjpe_mm: float
    pa_mpjpe_mm: float
    vel_error_mm: float
    accel_error_mm: float
    per_joint_error_mm: tuple[float, ...]


def evaluate_episode(pred: np.ndarray, truth: np.ndarray, head: int,
                     head_pred: np.ndarray | None = None,
                     headset: np.ndarray | None = None) -> EpisodeMetrics:
    """
    Score one episode.

    ``head`` indexes the head among the J joints. Success compares the simulated head with
    the headset: ``head_pred``/``headset`` (T, 3) m default to the head joint of ``pred``
    and ``truth``.
    """
    pred, truth = _check(pred, truth)
    if pred.shape[0] < 3:
        raise MetricInputError(f'an episode needs at least 3 frames, got {pred.shape[0]}')
    head_pred = pred[:, head] if head_pred is None else np.asarray(head_pred)
    headset = truth[:, head] if headset is None else np.asarray(headset)
    off = np.linalg.norm(head_pred - headset, axis=-1) > SUCCESS_DISTANCE_M
    failure = int(np.argmax(off)) if off.any() else int(pred.shape[0])
    per_frame = g_mpjpe(pred, truth)
    return EpisodeMetrics(
        frames=int(pred.shape[0]), success=not off.any(), failure_frame=failure,
        g_mpjpe_mm=float(per_frame.mean()),
        mpjpe_mm=float(mpjpe_relative(pred, truth, head).mean()),
        pa_mpjpe_mm=float(pa_mpjpe(pred, truth).mean()),
        vel_error_mm=float(velocity_error(pred, truth).mean()),
        accel_error_mm=float(acceleration_error(pred, truth).mean()),
        per_joint_error_mm=tuple(float(v) for v in per_frame.mean(axis=0)))
