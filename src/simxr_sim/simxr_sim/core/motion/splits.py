"""
Train / validation / test splits of a motion set by a stable hash of each sequence's name.

The split of a sequence depends on its name only (SHA-256, the same on every machine and
Python version), so adding or removing sequences never moves another one across splits, and a
dataset, a training run and an evaluation that name the same clip agree on its split.
"""

from __future__ import annotations

import hashlib
from typing import Sequence

SPLITS = ('train', 'val', 'test')
DEFAULT_FRACTIONS = (0.8, 0.1, 0.1)


def stable_fraction(name: str) -> float:
    """Return a number in [0, 1) from the SHA-256 of ``name`` (same on every machine)."""
    return int(hashlib.sha256(name.encode('utf-8')).hexdigest()[:16], 16) / 2.0 ** 64


def split_of(name: str, fractions: Sequence[float] = DEFAULT_FRACTIONS) -> str:
    """Return 'train', 'val' or 'test' for a sequence name by its stable hash."""
    x = stable_fraction(name)
    if x < fractions[0]:
        return 'train'
    return 'val' if x < fractions[0] + fractions[1] else 'test'
