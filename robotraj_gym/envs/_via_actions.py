"""How a Box action in ``[-1, 1]`` becomes via points (and back).

Two frames, both scaled to the joint limits ``[lo, hi]``:

* ``"line"`` (default): via k of K sits at its point on the straight
  joint-space line from the segment's start to the goal,
  ``start + k / (K + 1) (goal - start)``, plus the action times
  ``via_range * (hi - lo) / 2``. The zero action is the straight move, so an
  untrained policy starts from the obvious plan and learns detours.
* ``"absolute"``: the action maps linearly onto ``[lo, hi]`` per joint.

Via points are clipped into the joint limits either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validation import choice, finite, positive

__all__ = ["DURATION_RANGE", "VIA_FRAMES", "ViaFrame"]

VIA_FRAMES = ("line", "absolute")

#: A duration entry a in [-1, 1] scales the nominal timing by 2**a: from half to twice.
DURATION_RANGE = (0.5, 2.0)


@dataclass(frozen=True)
class ViaFrame:
    """Maps ``(K, n)`` blocks of an action to via points for given limits."""

    frame: str
    lower: np.ndarray
    upper: np.ndarray
    via_range: float

    def __post_init__(self):
        choice("via_frame", self.frame, VIA_FRAMES)
        finite(
            "joint_limits", np.column_stack([self.lower, self.upper]), hint="via points are scaled to the joint limits"
        )
        positive("via_range", self.via_range)

    @property
    def half_range(self) -> np.ndarray:
        return 0.5 * (self.upper - self.lower)

    def _base(self, start: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
        fractions = np.arange(1, k + 1)[:, None] / (k + 1)
        return start + fractions * (goal - start)

    def vias(self, block: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Via points ``(K, n)`` for an action block ``(K, n)``."""
        if self.frame == "line":
            points = self._base(start, goal, len(block)) + block * (self.via_range * self.half_range)
        else:
            points = self.lower + (block + 1.0) * self.half_range
        return np.clip(points, self.lower, self.upper)

    def actions(self, vias: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The action block ``(K, n)`` (clipped to [-1, 1]) that comes closest to ``vias``."""
        vias = np.asarray(vias, dtype=float)
        if self.frame == "line":
            block = (vias - self._base(start, goal, len(vias))) / (self.via_range * self.half_range)
        else:
            block = (vias - self.lower) / self.half_range - 1.0
        return np.clip(block, -1.0, 1.0)


def duration_scale(entry: float) -> float:
    """The timing factor ``2**entry`` for a duration entry in [-1, 1]."""
    return float(2.0 ** float(entry))
