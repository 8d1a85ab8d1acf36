"""How a Box action in ``[-1, 1]`` becomes via points, a timing and a trajectory (and back).

Four frames, all scaled to the joint limits ``[lo, hi]`` through the unit
``u = via_range * (hi - lo) / 2`` per joint:

* ``"line"`` (default): via k of K sits at its point on the straight
  joint-space line from the segment's start to the goal,
  ``start + k / (K + 1) (goal - start)``, plus the action times ``u``. The
  zero action is the straight move, so an untrained policy starts from the
  obvious plan and learns detours.
* ``"absolute"``: the action maps linearly onto ``[lo, hi]`` per joint.
* ``"residual"``: via k is the episode's *anchor* via k plus the action
  times ``u``. The anchor is the heuristic's plan for the episode (the
  geometric rule of :meth:`._task.Task.heuristic_vias`, searched over the
  full range of the limits whatever ``via_range`` is), so the zero action
  *is* the heuristic's plan and a policy learns corrections to it; a small
  ``via_range`` keeps them local. The anchor depends on the episode only:
  an env binds it at reset (:meth:`ViaActions.bind`).
* ``"two_mode"`` (2-joint arms): the choice of side is discrete, the size
  continuous. Entry 0 picks the side of the straight line (``< 0``: right,
  ``>= 0``: left, looking along ``goal - start`` in the scaled joint plane),
  entry 1 the size ``s = (a + 1) / 2`` of a common shift of every via point
  along that side's normal (0 to 1 unit), and the remaining K x 2 entries
  add a per-via correction as in ``"line"``. At size 0 both sides are the
  straight move, so the map is continuous; a unimodal Gaussian policy
  can put its mass on one side without averaging two detours into a
  collision.

Via points are clipped into the joint limits in every frame.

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
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from ..planning import Trajectory
from ..validation import choice, finite, positive
from ._common import minimum_durations, plan_through, plan_timed, try_plan

__all__ = [
    "ANCHORED_FRAMES",
    "DURATION_STRETCH",
    "VIA_FRAMES",
    "MissingAnchorError",
    "PlannedAction",
    "ViaActions",
    "ViaFrame",
    "duration_entry",
    "duration_stretch",
]

VIA_FRAMES = ("line", "absolute", "residual", "two_mode")
#: Frames whose zero action depends on the episode beyond its start and goal (an anchor bound at reset).
ANCHORED_FRAMES = ("residual",)
#: The two_mode frame's leading entries: side, size.
_MODE_ENTRIES = 2

#: Paths whose minimum time a ViaActions remembers (ViaActions.minimum_durations).
_FASTEST_REMEMBERED = 512

#: The duration entry a in [-1, 1] asks for T_min * (1 + (a + 1) / 2 * 2): the
#: path's minimum time at a = -1 up to three times it at a = 1.
DURATION_STRETCH = (1.0, 3.0)


class MissingAnchorError(ValueError):
    """An anchored frame (``"residual"``) was asked for via points before an episode bound its anchor."""


@dataclass(frozen=True)
class ViaFrame:
    """Maps the via entries of an action to ``(K, n)`` via points for given limits (and back)."""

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
        if self.frame == "two_mode" and self.lower.size != 2:
            raise ValueError(
                f"via_frame='two_mode' needs a 2-joint arm (a line in its joint plane has two sides); "
                f"this arm has {self.lower.size} joints: use 'line' or 'residual'"
            )

    @property
    def half_range(self) -> np.ndarray:
        return 0.5 * (self.upper - self.lower)

    @property
    def unit(self) -> np.ndarray:
        """Joint-space length (rad per joint) of one action unit: ``via_range * (hi - lo) / 2``."""
        return self.via_range * self.half_range

    @property
    def anchored(self) -> bool:
        """Whether the zero action depends on an anchor bound per episode (:data:`ANCHORED_FRAMES`)."""
        return self.frame in ANCHORED_FRAMES

    def entries(self, k: int) -> int:
        """Action entries that ``k`` via points take in this frame."""
        return k * self.lower.size + (_MODE_ENTRIES if self.frame == "two_mode" else 0)

    def _base(self, start: np.ndarray, goal: np.ndarray, k: int) -> np.ndarray:
        fractions = np.arange(1, k + 1)[:, None] / (k + 1)
        return start + fractions * (goal - start)

    def _zero(self, start, goal, k: int, anchor: np.ndarray | None) -> np.ndarray:
        """The via points of the zero block: the straight line's, or the bound anchor's."""
        if not self.anchored:
            return self._base(start, goal, k)
        if anchor is None:
            raise MissingAnchorError(
                f"via_frame={self.frame!r} offsets the episode's heuristic plan, and no episode is bound: reset first"
            )
        return np.asarray(anchor, dtype=float)

    def side_normal(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """two_mode: the left unit normal of the straight line, in action units (scaled joint coordinates)."""
        along = (np.asarray(goal, dtype=float) - start) / self.unit
        length = float(np.hypot(along[0], along[1]))
        if length < 1e-12:  # start on the goal: any normal will do
            return np.array([0.0, 1.0])
        return np.array([-along[1], along[0]]) / length

    def vias(
        self, entries: np.ndarray, start: np.ndarray, goal: np.ndarray, k: int, anchor: np.ndarray | None = None
    ) -> np.ndarray:
        """Via points ``(k, n)`` for the via entries of an action (:meth:`entries` of them)."""
        n = self.lower.size
        if self.frame == "absolute":
            points = self.lower + (np.reshape(entries, (k, n)) + 1.0) * self.half_range
        elif self.frame == "two_mode":
            side = 1.0 if entries[0] >= 0.0 else -1.0
            shift = side * (entries[1] + 1.0) / 2.0 * self.side_normal(start, goal)
            block = np.reshape(entries[_MODE_ENTRIES:], (k, n)) + shift
            points = self._base(start, goal, k) + block * self.unit
        else:
            points = self._zero(start, goal, k, anchor) + np.reshape(entries, (k, n)) * self.unit
        return np.clip(points, self.lower, self.upper)

    def actions(
        self, vias: np.ndarray, start: np.ndarray, goal: np.ndarray, anchor: np.ndarray | None = None
    ) -> np.ndarray:
        """The via entries (flat, clipped to [-1, 1]) that come closest to ``vias`` ``(K, n)``.

        two_mode splits the offset from the straight line into its mean along
        the side normal (the side and size) and the rest (the corrections).
        """
        vias = np.asarray(vias, dtype=float)
        k = len(vias)
        if self.frame == "absolute":
            block = (vias - self.lower) / self.half_range - 1.0
        elif self.frame == "two_mode":
            offset = (vias - self._base(start, goal, k)) / self.unit
            normal = self.side_normal(start, goal)
            along = _shift_along(offset, normal)
            side = 1.0 if along >= 0.0 else -1.0
            rest = np.clip(offset - along * normal, -1.0, 1.0)
            return np.concatenate([[side, 2.0 * abs(along) - 1.0], rest.reshape(-1)])
        else:
            block = (vias - self._zero(start, goal, k, anchor)) / self.unit
        return np.clip(block, -1.0, 1.0).reshape(-1)


def _shift_along(offset: np.ndarray, normal: np.ndarray) -> float:
    """two_mode: the common shift ``p`` in [-1, 1] along ``normal`` that leaves corrections ``offset - p normal`` in the Box.

    Each correction entry bounds ``p`` to an interval; of their intersection
    the point nearest the offsets' mean projection is taken (that mean when
    nothing binds). With no common point (vias out of reach) the mean,
    clamped to [-1, 1], and the corrections get clipped.
    """
    mean = float(np.clip(np.mean(offset @ normal), -1.0, 1.0))
    low, high = -1.0, 1.0
    for j, n_j in enumerate(normal):
        if abs(n_j) < 1e-12:
            continue
        ends = np.sort(np.stack([(offset[:, j] - 1.0) / n_j, (offset[:, j] + 1.0) / n_j]), axis=0)
        low, high = max(low, float(ends[0].max())), min(high, float(ends[1].min()))
    if low > high + 1e-9:  # no common point
        return mean
    return float(
        np.clip(mean, min(low, high), max(low, high))
    )  # a one-point interval may come out reversed by rounding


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
    #: ``"residual"`` frame: the episode's zero-action via points ``(K, n)`` (:meth:`bind`); None otherwise.
    anchor: np.ndarray | None = None
    _fastest: dict = field(default_factory=dict, repr=False, compare=False)  # path -> minimum_durations

    @property
    def n_joints(self) -> int:
        return int(self.frame.lower.size)

    @property
    def via_entries(self) -> int:
        """Entries of an action that place the via points (all but the duration entry)."""
        return self.frame.entries(self.n_vias)

    @property
    def size(self) -> int:
        """Entries of an action."""
        return self.via_entries + int(self.duration_action)

    def bind(self, anchor: np.ndarray | None) -> ViaActions:
        """These settings with an episode's anchor (the zero action's vias of the ``"residual"`` frame)."""
        if anchor is not None:
            anchor = np.asarray(anchor, dtype=float).reshape(self.n_vias, self.n_joints)
        return replace(self, anchor=anchor)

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
        anchors_equal = not self.frame.anchored or (
            self.anchor is not None and other.anchor is not None and np.array_equal(self.anchor, other.anchor)
        )
        return mine == theirs and anchors_equal and all(np.array_equal(a, b) for a, b in pairs)

    # ----------------------------------------------------------- actions
    def decode(self, action: np.ndarray, start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        """Via points ``(K, n)`` and the asked stretch (NaN without a duration entry) of a checked action."""
        entries = np.asarray(action[: self.via_entries], dtype=float)
        stretch = duration_stretch(action[-1]) if self.duration_action else math.nan
        return self.frame.vias(entries, start, goal, self.n_vias, self.anchor), stretch

    def encode(self, vias: np.ndarray, start: np.ndarray, goal: np.ndarray, stretch: float | None = None) -> np.ndarray:
        """The action (float32) that asks for ``vias`` as far as the Box allows.

        With a duration entry it asks for ``stretch`` times the minimum time,
        or (``stretch=None``) for the nominal duration of those via points,
        the one the env plans without the entry (as far as 1 to 3 times the
        minimum time reaches).
        """
        action = self.frame.actions(vias, start, goal, self.anchor)
        if self.duration_action:
            if stretch is None:
                points = np.vstack([start, self.frame.vias(action, start, goal, self.n_vias, self.anchor), goal])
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
        """Segment durations of the fastest plan through ``points`` (:func:`._common.minimum_durations`).

        Remembered for the last few paths: a search that judges one path at
        several duration entries (the bandit's candidates) plans its minimum
        time once. The settings are frozen, so the answer for a path never changes.
        """
        points = np.asarray(points, dtype=float)
        key = (points.shape, points.tobytes())
        found = self._fastest.get(key)
        if found is None:
            if len(self._fastest) >= _FASTEST_REMEMBERED:
                self._fastest.clear()
            found = self._fastest[key] = minimum_durations(points, self.planner, v_limit=self.v_limit, acc=self.acc)
        return found.copy()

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
