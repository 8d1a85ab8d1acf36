"""How a Box action in ``[-1, 1]`` becomes via points, a timing and a trajectory (and back).

Two frames, both scaled to the joint limits ``[lo, hi]``:

* ``"line"`` (default): via k of K sits at its point on the straight
  joint-space line from the segment's start to the goal,
  ``start + k / (K + 1) (goal - start)``, plus the action times
  ``via_range * (hi - lo) / 2``. The zero action is the straight move, so an
  untrained policy starts from the obvious plan and learns detours.
* ``"absolute"``: the action maps linearly onto ``[lo, hi]`` per joint.

Via points are clipped into the joint limits either way.

The optional duration entry ``a`` (``duration_action=True``) stretches the
*minimum-time* plan of the path start -> vias -> goal: the planner's own
timing at the arm's speed limits and the env's ``max_acceleration``
(``lspb_via(v_max=...)``, or :func:`._common.polynomial_durations` for cubic
and quintic segments, whose peaks then meet those limits). ``a`` maps
linearly onto a stretch of :data:`DURATION_STRETCH`, 1 to 3, so the duration
runs from that minimum time ``T_min`` (``a = -1``) to ``3 T_min`` (``a = 1``).
Stretching a plan never makes it infeasible: the segments' speeds and
accelerations only shrink (LSPB keeps its blend acceleration, and its blends
get shorter). Without the entry the plan keeps the nominal timing, at
``speed_fraction`` of the speed limits.

:class:`ViaActions` bundles a frame, the number of via points, the planner and
the timing: one env's action settings, or the fixed reference settings the
scenario generators classify episodes with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..planning import Trajectory
from ..validation import choice, finite, positive
from ._common import minimum_durations, plan_through, plan_timed, try_plan

__all__ = [
    "DURATION_STRETCH",
    "VIA_FRAMES",
    "PlannedAction",
    "ViaActions",
    "ViaFrame",
    "duration_entry",
    "duration_stretch",
]

VIA_FRAMES = ("line", "absolute")

#: The duration entry a in [-1, 1] asks for T_min * (1 + (a + 1) / 2 * 2): the
#: path's minimum time at a = -1 up to three times it at a = 1.
DURATION_STRETCH = (1.0, 3.0)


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


def duration_stretch(entry: float) -> float:
    """The multiple of the minimum time a duration entry in [-1, 1] asks for (1 to 3, linear)."""
    lo, hi = DURATION_STRETCH
    return lo + (float(entry) + 1.0) / 2.0 * (hi - lo)


def duration_entry(stretch: float) -> float:
    """The duration entry (clipped to [-1, 1]) that asks for ``stretch`` times the minimum time."""
    lo, hi = DURATION_STRETCH
    return float(np.clip(2.0 * (float(stretch) - lo) / (hi - lo) - 1.0, -1.0, 1.0))


class PlannedAction(NamedTuple):
    """What :meth:`ViaActions.plan` made of an action."""

    trajectory: Trajectory | None  # None: the planner refused (``message`` says why)
    message: str | None
    vias: np.ndarray  # (K, n), rad
    stretch: float  # duration / minimum time asked by the duration entry (NaN without one)
    minimum_duration: float  # the path's minimum time T_min (s; NaN without a duration entry)


@dataclass(frozen=True, eq=False)
class ViaActions:
    """One set of action settings: frame, via points, planner and timing, for an arm's limits.

    ``v_max`` is the nominal speed per joint (``speed_fraction`` of the
    limits), ``v_limit`` the arm's speed limits the duration entry's minimum
    time is planned at, ``acc`` the acceleration per joint.
    """

    frame: ViaFrame
    n_vias: int
    planner: str
    v_max: np.ndarray
    v_limit: np.ndarray
    acc: np.ndarray
    duration_action: bool = False

    @property
    def n_joints(self) -> int:
        return int(self.frame.lower.size)

    @property
    def size(self) -> int:
        """Entries of an action."""
        return self.n_vias * self.n_joints + int(self.duration_action)

    def same_as(self, other: ViaActions) -> bool:
        """Whether ``other`` turns every action into the same trajectory."""
        mine = (self.frame.frame, self.frame.via_range, self.n_vias, self.planner, self.duration_action)
        theirs = (other.frame.frame, other.frame.via_range, other.n_vias, other.planner, other.duration_action)
        pairs = (
            (self.frame.lower, other.frame.lower),
            (self.frame.upper, other.frame.upper),
            (self.v_max, other.v_max),
            (self.v_limit, other.v_limit),
            (self.acc, other.acc),
        )
        return mine == theirs and all(np.array_equal(a, b) for a, b in pairs)

    # ----------------------------------------------------------- actions
    def decode(self, action: np.ndarray, start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        """Via points ``(K, n)`` and the asked stretch (NaN without a duration entry) of a checked action."""
        block = np.asarray(action[: self.n_vias * self.n_joints], dtype=float).reshape(self.n_vias, self.n_joints)
        stretch = duration_stretch(action[-1]) if self.duration_action else math.nan
        return self.frame.vias(block, start, goal), stretch

    def encode(self, vias: np.ndarray, start: np.ndarray, goal: np.ndarray, stretch: float | None = None) -> np.ndarray:
        """The action (float32) that asks for ``vias`` as far as the Box allows.

        With a duration entry it asks for ``stretch`` times the minimum time,
        or (``stretch=None``) for the nominal duration of those via points,
        the one the env plans without the entry (as far as 1 to 3 times the
        minimum time reaches).
        """
        block = self.frame.actions(vias, start, goal)
        action = block.reshape(-1)
        if self.duration_action:
            if stretch is None:
                points = np.vstack([start, self.frame.vias(block, start, goal), goal])
                stretch = self.nominal_stretch(points)
            action = np.append(action, duration_entry(stretch))
        return action.astype(np.float32)

    def straight_vias(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Via points evenly on the straight joint-space line start -> goal."""
        fractions = np.arange(1, self.n_vias + 1)[:, None] / (self.n_vias + 1)
        return start + fractions * (goal - start)

    def straight(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The action whose vias lie evenly on the straight line (at the nominal duration)."""
        return self.encode(self.straight_vias(start, goal), start, goal)

    # ---------------------------------------------------------- planning
    def minimum_durations(self, points: np.ndarray) -> np.ndarray:
        """Segment durations of the fastest plan through ``points`` (:func:`._common.minimum_durations`)."""
        return minimum_durations(points, self.planner, v_limit=self.v_limit, acc=self.acc)

    def minimum_duration(self, points: np.ndarray) -> float:
        """The minimum time T_min (s) of start -> vias -> goal at ``v_limit`` and ``acc``."""
        return float(np.sum(self.minimum_durations(points)))

    def nominal_stretch(self, points: np.ndarray) -> float:
        """The nominal duration of ``points`` over their minimum time (1 if either cannot be planned)."""
        nominal, _ = try_plan(lambda: plan_through(points, self.planner, v_max=self.v_max, acc=self.acc))
        fastest = self.minimum_duration(points)
        if nominal is None or not fastest > 0.0:
            return 1.0
        return float(nominal.duration) / fastest

    def plan(self, action: np.ndarray, start: np.ndarray, goal: np.ndarray) -> PlannedAction:
        """Plan a checked action: start -> its vias -> goal, at rest at both ends."""
        vias, stretch = self.decode(action, start, goal)
        points = np.vstack([start, vias, goal])
        if not self.duration_action:
            trajectory, message = try_plan(lambda: plan_through(points, self.planner, v_max=self.v_max, acc=self.acc))
            return PlannedAction(trajectory, message, vias, math.nan, math.nan)
        fastest = self.minimum_durations(points)
        trajectory, message = try_plan(
            lambda: plan_timed(points, self.planner, fastest * stretch, acc=self.acc, v_max=self.v_limit)
        )
        return PlannedAction(trajectory, message, vias, stretch, float(fastest.sum()))
