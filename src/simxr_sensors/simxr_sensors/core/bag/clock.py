"""The playback clock: maps wall time to bag time under a rate factor, pauses and jumps."""

import time
from typing import Callable, Optional


class PlaybackClock:
    """
    Bag time = anchor bag time + rate * (wall now - anchor wall time), frozen while paused.

    Not thread-safe on its own: the engine calls it under its lock.
    """

    def __init__(self, bag_ns: int = 0, rate: float = 1.0, paused: bool = False,
                 wall_ns: Callable[[], int] = time.monotonic_ns) -> None:
        """Start at bag time `bag_ns`; `wall_ns` is the wall clock (injectable for tests)."""
        self._wall_ns = wall_ns
        self._anchor_bag = bag_ns
        self._anchor_wall = wall_ns()
        self._rate = rate
        self._paused = paused

    @property
    def rate(self) -> float:
        """Rate factor (1.0 = recorded speed)."""
        return self._rate

    @property
    def paused(self) -> bool:
        """Whether bag time is frozen."""
        return self._paused

    def now(self) -> int:
        """Bag time now, in ns."""
        if self._paused:
            return self._anchor_bag
        return self._anchor_bag + int((self._wall_ns() - self._anchor_wall) * self._rate)

    def _reanchor(self, bag_ns: int) -> None:
        self._anchor_bag = bag_ns
        self._anchor_wall = self._wall_ns()

    def jump(self, bag_ns: int) -> None:
        """Set bag time to `bag_ns` (seek, loop, or play_next), keeping paused/rate."""
        self._reanchor(bag_ns)

    def set_rate(self, rate: float) -> None:
        """Change the rate factor from now on (bag time is continuous)."""
        self._reanchor(self.now())
        self._rate = rate

    def pause(self) -> None:
        """Freeze bag time."""
        if not self._paused:
            self._reanchor(self.now())
            self._paused = True

    def resume(self) -> None:
        """Let bag time run again from where it was frozen."""
        if self._paused:
            self._reanchor(self._anchor_bag)
            self._paused = False

    def wall_until(self, bag_ns: int) -> Optional[float]:
        """Wall seconds until bag time reaches `bag_ns` (<= 0: due); None while paused."""
        if self._paused:
            return None
        return (bag_ns - self.now()) / self._rate / 1e9
