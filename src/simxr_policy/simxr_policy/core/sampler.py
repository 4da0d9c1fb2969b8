"""
Motion sampling with per-sequence weights and PHC-style hard-negative mining.

Training episodes draw their motion from ``weights / weights.sum()``. At intervals the
trainer evaluates the policy on every training motion and calls ``update`` with the names
that failed: their weight becomes ``base * (1 + boost)``, the others fall back to ``base``
(PHC upweights the sequences it cannot yet imitate, so the batch concentrates on them;
sequences that start to succeed lose the boost at the next evaluation). The history of
failure sets is kept for the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from simxr_policy.errors import PolicyConfigError


@dataclass(frozen=True)
class SamplerConfig:
    """
    Settings of hard-negative mining.

    Fields:
        enabled: whether evaluation results change the weights at all.
        boost: extra weight factor of a failed sequence (weight = base * (1 + boost)).
        eval_every: training iterations between evaluations on the training set.

    """

    enabled: bool = True
    boost: float = 3.0
    eval_every: int = 25

    def __post_init__(self) -> None:
        """Check the boost and the interval."""
        if not (np.isfinite(self.boost) and self.boost >= 0.0):
            raise PolicyConfigError(f'SamplerConfig.boost = {self.boost!r} must be >= 0')
        if self.eval_every < 1:
            raise PolicyConfigError(f'SamplerConfig.eval_every = {self.eval_every} must be >= 1')


class HardNegativeSampler:
    """Per-motion sampling weights, upweighting the motions that failed the last evaluation."""

    def __init__(self, names: Sequence[str], config: SamplerConfig = SamplerConfig(),
                 base_weights: Sequence[float] | None = None) -> None:
        """Start with ``base_weights`` (default: uniform) over ``names``."""
        self.names = tuple(names)
        self.config = config
        base = np.ones(len(self.names)) if base_weights is None else np.asarray(
            base_weights, dtype=np.float64)
        valid = np.isfinite(base).all() and (base > 0).all()
        if base.shape != (len(self.names),) or not valid:
            raise PolicyConfigError(f'need {len(self.names)} positive finite base weights, got '
                                    f'{base.tolist()}')
        self.base = base
        self.failed: tuple[str, ...] = ()
        self.history: list[dict] = []

    @property
    def weights(self) -> np.ndarray:
        """Return the unnormalized sampling weight of each motion, shape (M,)."""
        boost = np.array([self.config.boost if n in self.failed else 0.0 for n in self.names])
        return self.base * (1.0 + (boost if self.config.enabled else 0.0))

    @property
    def probabilities(self) -> np.ndarray:
        """Return the normalized sampling weights (M,)."""
        w = self.weights
        return w / w.sum()

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draw ``n`` motion indices."""
        return rng.choice(len(self.names), size=n, p=self.probabilities)

    def update(self, failed: Iterable[str], iteration: int) -> None:
        """Record the motions that failed an evaluation at ``iteration`` and reweight."""
        failed = tuple(n for n in self.names if n in set(failed))
        self.failed = failed
        self.history.append({'iteration': int(iteration), 'failed': list(failed),
                             'num_failed': len(failed), 'num_motions': len(self.names)})

    def state_dict(self) -> dict:
        """JSON-serializable state (for checkpoints)."""
        return {'names': list(self.names), 'base': self.base.tolist(),
                'failed': list(self.failed), 'history': self.history}

    def load_state_dict(self, state: dict) -> None:
        """Restore ``state_dict()``; the motion names must match."""
        if list(state['names']) != list(self.names):
            raise PolicyConfigError(f'sampler state is for motions {state["names"]}, this run '
                                    f'has {list(self.names)}')
        self.base = np.asarray(state['base'], dtype=np.float64)
        self.failed = tuple(state['failed'])
        self.history = list(state['history'])
