"""Centred window filters over a motion's frames (1-D arrays, edges held)."""

from __future__ import annotations

import numpy as np


def _padded(x: np.ndarray, width: int) -> np.ndarray:
    return np.pad(x, (width // 2, width - 1 - width // 2), mode='edge')


def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Mean of ``x`` (T,) over a window of ``width`` frames around each (``width`` <= 1: x)."""
    if width <= 1:
        return x
    return np.convolve(_padded(x, width), np.ones(width) / width, mode='valid')


def rolling_min(x: np.ndarray, width: int) -> np.ndarray:
    """Minimum of ``x`` (T,) over a window of ``width`` frames around each."""
    return np.lib.stride_tricks.sliding_window_view(_padded(x, max(width, 1)),
                                                    max(width, 1)).min(axis=1)
