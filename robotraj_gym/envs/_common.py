"""What the environments share: action checks, planning, outcomes of a run, rewards.

An environment step is always the same pipeline: check the action
(:func:`check_action`), turn it into points or planner parameters, plan
(:func:`plan_through`), execute on the arm (physics or kinematic), and read
the :class:`~robotraj_gym.sim.ExecutionLog` into an :class:`Outcome` that
the reward and ``info`` are computed from.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..planning import InfeasibleTrajectoryError, cubic_via, lspb_via, quintic_via, scurve_minimum_time, scurve_via
from ..validation import choice, number

__all__ = [
    "CLEARANCE_CAP",
    "CLEARANCE_MARGIN",
    "DURATION_REFERENCES",
    "OUTCOME_TERMS",
    "PLANNERS",
    "CheckedAction",
    "Outcome",
    "RewardWeights",
    "blank_info",
    "check_action",
    "clearance_shortfall",
    "duration_measure",
    "merge_weights",
    "minimum_durations",
    "outcome_from_log",
    "plan_through",
    "plan_timed",
]

PLANNERS = ("lspb_via", "cubic_via", "quintic_via", "scurve")

#: The S-curve planner's jerk limit is the acceleration limit reached in this time (s): the envs
#: give every planner a speed and an acceleration, and this fixes the third limit from them.
SCURVE_JERK_TIME = 0.1

#: Clearances are reported (and observed) capped at this distance (m):
#: an obstacle farther away than that makes no difference to the task.
CLEARANCE_CAP = 2.0

# Polynomial segments with zero end velocities peak at 1.5 (cubic) and
# 1.875 (quintic) times their mean speed and at 6 and 5.77 D / T^2 in
# acceleration: their durations are stretched by these factors so the peaks
# meet the speed and acceleration the LSPB planner is given.
_POLY_TIMING = {"cubic_via": (1.5, 6.0), "quintic_via": (1.875, 5.78)}
# No segment is planned shorter than this (s): repeated points still get time.
_MIN_SEGMENT = 0.05
# The LSPB minimum-time search: the factors it tries, in rounds of geometric grids.
_FACTOR_BRACKET = (1.0 / 64.0, 64.0)
_FACTOR_ROUNDS = 2
_FACTOR_GRID = np.linspace(0.0, 1.0, 65)  # exponents: factors lo * (hi / lo) ** e
_SPEED_RTOL = 1e-9  # a speed this close to its limit meets it (the planner's v_max timing reaches it exactly)


# ----------------------------------------------------------------- actions
@dataclass(frozen=True)
class CheckedAction:
    """An action after the checks: ``value`` is finite and inside the Box (or None)."""

    value: np.ndarray | None
    invalid: bool
    reason: str | None


def check_action(action, space) -> CheckedAction:
    """Validate an action against a ``[-1, 1]`` Box without ever raising.

    * wrong size, not numbers, NaN or inf: invalid and unusable (``value`` None);
    * finite but outside the Box: invalid, clipped into it and usable.
    """
    try:
        arr = np.asarray(action, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return CheckedAction(None, True, f"the action is not numeric: {action!r}")
    if arr.size != space.shape[0]:
        return CheckedAction(None, True, f"the action has {arr.size} entries, the action space {space.shape[0]}")
    if not np.isfinite(arr).all():
        return CheckedAction(
            None, True, f"the action holds NaN or inf at indices {np.flatnonzero(~np.isfinite(arr)).tolist()}"
        )
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    clipped = np.clip(arr, low, high)
    if not np.array_equal(clipped, arr):
        worst = float(np.max(np.maximum(arr - high, low - arr)))
        return CheckedAction(clipped, True, f"the action leaves the Box by up to {worst:.4g}: clipped")
    return CheckedAction(arr, False, None)


class RewardWeights(Mapping[str, float]):
    """An env's reward weights: a read-only mapping that copies and pickles (a ``MappingProxyType`` does not)."""

    __slots__ = ("_weights",)

    def __init__(self, weights: Mapping[str, float]):
        self._weights = dict(weights)

    def __getitem__(self, name: str) -> float:
        return self._weights[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._weights)

    def __len__(self) -> int:
        return len(self._weights)

    def __repr__(self) -> str:
        return f"RewardWeights({self._weights!r})"

    def __reduce__(self) -> tuple[type[RewardWeights], tuple[dict[str, float]]]:
        return (RewardWeights, (self._weights,))


def merge_weights(defaults: Mapping[str, float], overrides) -> RewardWeights:
    """Default reward weights updated with ``overrides`` (a mapping); unknown names or non-finite values raise."""
    weights = dict(defaults)
    for name, value in dict(overrides or {}).items():
        choice("reward_weights key", name, tuple(weights))
        weights[name] = number(f"reward_weights[{name!r}]", value)
    return RewardWeights(weights)


# ---------------------------------------------------------------- planning
def polynomial_durations(points: np.ndarray, v_max: np.ndarray, acc: np.ndarray, planner: str) -> np.ndarray:
    """Segment durations for cubic or quintic segments whose peaks meet ``v_max`` and ``acc``."""
    speed_factor, acc_factor = _POLY_TIMING[planner]
    dist = np.abs(np.diff(points, axis=0))
    needed = np.maximum(speed_factor * dist / v_max, np.sqrt(acc_factor * dist / acc))
    return np.maximum(needed.max(axis=1), _MIN_SEGMENT)


def plan_through(points: np.ndarray, planner: str, *, v_max, acc):
    """Plan start -> vias -> goal with ``planner`` at its nominal timing, at rest at both ends.

    The nominal timing is the planner's own for the speed ``v_max`` and
    acceleration ``acc`` (per joint): ``lspb_via(v_max=...)`` for LSPB, or
    :func:`polynomial_durations` for cubic and quintic segments
    (:func:`plan_timed` plans them).
    """
    if planner == "lspb_via":
        return lspb_via(points, v_max=v_max, acc=acc)
    if planner == "scurve":
        return scurve_via(points, v_max=v_max, acc=acc, jerk=_scurve_jerk(acc))
    return plan_timed(
        points, planner, polynomial_durations(points, np.asarray(v_max), np.asarray(acc), planner), acc=acc
    )


def _lspb_fits(q: np.ndarray, t_d: np.ndarray, acc: np.ndarray, v_limit: np.ndarray) -> np.ndarray:
    """Which timings ``t_d`` ``(K, P-1)`` let Craig's LSPB through ``q`` ``(P, n)``, P >= 3, hold its blends within ``v_limit``.

    The planner's own conditions, in closed form (docs/reference.md): the
    first segment accelerates from rest and then cruises at
    2 D / (t_d (1 + sqrt(1 - x))), x = 2 D / (a t_d^2) <= 1 (the last one
    mirrored), interior segments at D / t_d; every blend lasts |dv| / a; and
    every linear part, t_d minus its share of the blends (whole ones at the
    ends, halves inside), is not negative. Speeds must stay within
    ``v_limit``. Each condition only eases as a timing is stretched.
    """
    dist = q[1:] - q[:-1]
    v = dist[None] / t_d[:, :, None]
    ok = np.ones(len(t_d), dtype=bool)
    for end in (0, -1):
        moved = np.abs(dist[end])
        span = t_d[:, end, None]
        reach = 2.0 * moved / (acc * span * span)
        ok &= np.all(reach <= 1.0, axis=1)
        v[:, end] = np.copysign(2.0 * moved / (span * (1.0 + np.sqrt(np.clip(1.0 - reach, 0.0, None)))), dist[end])
    ok &= np.all(np.abs(v) <= v_limit * (1.0 + _SPEED_RTOL), axis=(1, 2))
    tb = np.abs(np.concatenate([v[:, :1], np.diff(v, axis=1), -v[:, -1:]], axis=1)) / acc
    taken = 0.5 * (tb[:, :-1] + tb[:, 1:])
    taken[:, 0] += 0.5 * tb[:, 0]
    taken[:, -1] += 0.5 * tb[:, -1]
    ok &= np.all(t_d[:, :, None] >= taken, axis=(1, 2))
    return ok


def _smallest_factors(q: np.ndarray, bases: np.ndarray, acc: np.ndarray, v_limit: np.ndarray) -> np.ndarray:
    """Per timing of ``bases`` ``(B, P-1)``, the smallest factor k (to 0.2 %) with ``k * base`` feasible
    by :func:`_lspb_fits`; inf where no factor in 1/64..64 is.

    Two rounds of a geometric grid of 65 factors, the second inside the
    bracket the first found; every factor returned is feasible.
    """
    lo, hi = np.full(len(bases), _FACTOR_BRACKET[0]), np.full(len(bases), _FACTOR_BRACKET[1])
    found = np.ones(len(bases), dtype=bool)
    for _ in range(_FACTOR_ROUNDS):
        factors = lo[:, None] * (hi / lo)[:, None] ** _FACTOR_GRID[None, :]  # (B, G)
        factors[:, -1] = hi  # exactly: the bracket's top is known to be feasible after the first round
        timings = (factors[:, :, None] * bases[:, None, :]).reshape(-1, bases.shape[1])
        ok = _lspb_fits(q, timings, acc, v_limit).reshape(factors.shape)
        found &= ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        rows = np.arange(len(bases))
        hi = factors[rows, first]
        lo = np.where(first > 0, factors[rows, np.maximum(first - 1, 0)], hi)
        lo = np.where(lo < hi, lo, hi / (1.0 + 1e-12))
    return np.where(found, hi, math.inf)


def _lspb_minimum_durations(points: np.ndarray, v_limit: np.ndarray, acc: np.ndarray) -> np.ndarray:
    """Segment durations of the fastest LSPB through ``points`` this search finds (see :func:`minimum_durations`)."""
    planners = np.asarray(lspb_via(points, v_max=v_limit, acc=acc).durations, dtype=float)
    dist = np.abs(np.diff(points, axis=0))
    if len(points) < 3 or not np.any(dist > 0.0):  # one segment (the planner's timing is the minimum), or no motion
        return planners
    natural = dist / v_limit
    ends = dist[[0, -1]]
    reaches = 2.0 * acc * ends >= v_limit * v_limit
    natural[[0, -1]] = np.where(reaches, ends / v_limit + v_limit / (2.0 * acc), np.sqrt(2.0 * ends / acc))
    natural = np.maximum(natural.max(axis=1), _MIN_SEGMENT)
    bases = np.vstack([natural, planners])
    totals = _smallest_factors(points, bases, acc, v_limit) * bases.sum(axis=1)
    best = int(np.argmin(totals))
    if not totals[best] < planners.sum():  # the planner's own timing is feasible and within the limits too
        return planners
    return totals[best] / bases[best].sum() * bases[best]


def minimum_durations(points: np.ndarray, planner: str, *, v_limit, acc) -> np.ndarray:
    """Segment durations of the fastest plan of ``planner`` through ``points`` within the limits.

    Cubic and quintic segments: :func:`polynomial_durations` at ``v_limit``
    (a rest-to-rest segment's peak speed or acceleration then meets its
    limit; these planners accept any timing). LSPB: ``lspb_via(v_max=...)``
    is no minimum, since its rule that keeps the blends feasible lengthens a
    short segment by up to v_max / a, so a higher v_max can give a longer
    plan. Two timings are squeezed instead, each to the smallest common
    factor at which the blends fit with ``acc`` and no joint exceeds
    ``v_limit`` (:func:`_lspb_fits`): the planner's ``v_max`` timing, and
    every segment's time at full speed (its slowest joint at ``v_limit``;
    the first and last including the acceleration from rest). The shorter
    one is the minimum; stretching it by any factor >= 1 stays feasible.
    It is the minimum of these two families of timings, not of every
    timing: over 300 random paths of 1-4 via points it was within 5.3 % of
    the shortest of a wider search (four families) in nine of ten.
    """
    v_limit, acc = np.asarray(v_limit, dtype=float), np.asarray(acc, dtype=float)
    if planner == "lspb_via":
        return _lspb_minimum_durations(np.asarray(points, dtype=float), v_limit, acc)
    if planner == "scurve":  # rest to rest at every point: each segment's own minimum, its slowest joint
        dist = np.abs(np.diff(np.asarray(points, dtype=float), axis=0))
        fastest = scurve_minimum_time(dist, v_limit, acc, _scurve_jerk(acc)).max(axis=1)
        return np.maximum(fastest, _MIN_SEGMENT)
    return polynomial_durations(points, v_limit, acc, planner)


def plan_timed(points: np.ndarray, planner: str, durations: np.ndarray, *, acc, v_max=None):
    """Plan start -> vias -> goal with ``planner`` and the given segment durations, at rest at both ends.

    The S-curve also needs the speed limit ``v_max`` its durations were computed with.
    """
    if planner == "lspb_via":
        return lspb_via(points, durations=durations, acc=acc)
    if planner == "scurve":
        return scurve_via(points, v_max=v_max, acc=acc, jerk=_scurve_jerk(acc), durations=durations)
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return (cubic_via if planner == "cubic_via" else quintic_via)(points, times)


def _scurve_jerk(acc):
    return np.asarray(acc, dtype=float) / SCURVE_JERK_TIME


def try_plan(plan):
    """``(trajectory, None)`` or ``(None, message)``: a planner's refusal is an outcome, not a crash."""
    try:
        return plan(), None
    except InfeasibleTrajectoryError as exc:
        return None, str(exc)
    except (ValueError, FloatingPointError, ArithmeticError) as exc:
        return None, f"{type(exc).__name__}: {exc}"


def via_error(trajectory, vias: np.ndarray) -> float:
    """Largest joint distance (rad) between the via points and where the trajectory is at their times."""
    if len(vias) == 0:
        return 0.0
    known = trajectory.facts.get("via_error")
    if known is not None:
        return float(known)
    times = np.asarray(trajectory.facts["via_times"])[1:-1]
    return float(np.abs(trajectory.position(times) - vias).max())


def blank_info(
    checked: CheckedAction, *, max_obstacles: int, final_error: float, duration_action: bool, return_log: bool
) -> dict[str, Any]:
    """The ``info`` values of a via-point step before (or without) a run: nothing moved, the arm at rest where it was.

    What only a motion defines is NaN; the env adds its own keys (its via points).
    """
    info: dict[str, Any] = {
        "success": False,
        "collision": False,
        "contact": "",
        "min_clearance": math.inf,
        "clearances": np.full(max_obstacles, math.inf),
        "penetration": math.nan,
        "duration": 0.0,
        "tracking_rms": 0.0,
        "final_error": float(final_error),
        "via_error": math.nan,
        "joint_limit_violation": False,
        "acceleration_cost": math.nan,
        "jerk_cost": math.nan,
        "infeasible": False,
        "message": "",
        "invalid_action": checked.invalid,
        "invalid_reason": checked.reason or "",
    }
    if duration_action:
        info.update(minimum_duration=math.nan, duration_stretch=math.nan)
    if return_log:
        info["log"] = None
    return info


def pad_slots(values: np.ndarray, size: int, fill: float = math.inf) -> np.ndarray:
    """Per-obstacle values padded to ``size`` slots, so every info array has one shape (vector envs stack them)."""
    out = np.full(size, fill)
    out[: len(values)] = values
    return out


# ----------------------------------------------------------------- outcome
@dataclass(frozen=True)
class Outcome:
    """What one executed trajectory did, in the numbers the reward and ``info`` use."""

    collided: bool
    first_contact: str | None
    clearances: np.ndarray  # per obstacle slot (m), capped at CLEARANCE_CAP
    penetration: float  # deepest penetration of an obstacle (m, >= 0)
    duration: float
    tracking_rms: float
    final_q: np.ndarray
    final_qd: np.ndarray
    limit_violation: bool
    acceleration_cost: float
    jerk_cost: float
    saturation: float

    @property
    def min_clearance(self) -> float:
        return float(self.clearances.min()) if self.clearances.size else CLEARANCE_CAP


def _collision(log, obstacle_keys, grounded_links) -> tuple[bool, str | None, float]:
    """Whether the run touched an obstacle of the episode, the arm itself or the floor (links not resting on it)."""
    keys = set(obstacle_keys)
    hits = [
        c
        for c in log.contacts
        if (c.kind == "obstacle" and c.body in keys)
        or c.kind == "self"
        or (c.kind == "ground" and c.link not in grounded_links)
    ]
    if not hits:
        return False, None, 0.0
    first = min(hits, key=lambda c: c.t_first)
    what = f"{first.kind} contact of {first.link}" + (f" with {first.other_link}" if first.other_link else "")
    depth = max((c.max_penetration for c in hits if c.kind == "obstacle"), default=0.0)
    return True, f"{what} at t = {first.t_first:.3f} s", float(depth)


def _smoothness(log, acc_ref: np.ndarray) -> tuple[float, float]:
    """Mean squared acceleration and jerk of the setpoints, normalised by ``acc_ref`` (per joint)."""
    qdd = log.qdd_des / acc_ref
    if qdd.shape[0] < 2:
        return 0.0, 0.0
    return float(np.mean(qdd**2)), float(np.mean(np.diff(qdd, axis=0) ** 2))


def outcome_from_log(log, obstacle_keys, *, acc_ref, grounded_links=frozenset()) -> Outcome:
    """Read an :class:`~robotraj_gym.sim.ExecutionLog` (physics, kinematic or analytic) into an :class:`Outcome`."""
    collided, first, depth = _collision(log, obstacle_keys, grounded_links)
    clear = np.array([min(log.clearance.get(k, math.inf), CLEARANCE_CAP) for k in obstacle_keys], dtype=float)
    if clear.size:
        depth = max(depth, float(max(0.0, -clear.min())))
    acc_cost, jerk_cost = _smoothness(log, np.asarray(acc_ref, dtype=float))
    err = log.error
    return Outcome(
        collided=collided,
        first_contact=first,
        clearances=clear,
        penetration=depth,
        duration=log.duration,
        tracking_rms=float(np.sqrt(np.mean(err * err))) if err.size else 0.0,
        final_q=np.array(log.q[-1]),
        final_qd=np.array(log.qd[-1]),
        limit_violation=bool(log.limit_violations),
        acceleration_cost=acc_cost,
        jerk_cost=jerk_cost,
        saturation=float(log.saturation.max()) if log.saturation.size else 0.0,
    )


#: The reward terms :func:`outcome_penalties` charges (0 on a step that executed nothing).
OUTCOME_TERMS = (
    "collision",
    "penetration",
    "clearance",
    "duration",
    "tracking",
    "acceleration",
    "jerk",
    "joint_limits",
)

#: The dense clearance term charges a run whose smallest obstacle clearance is below this (m).
CLEARANCE_MARGIN = 0.1
#: How the duration term measures a run: in seconds, or relative to the episode's straight move.
DURATION_REFERENCES = ("absolute", "straight")
#: A straight move shorter than one servo tick (start on the goal) is measured against one tick (s).
_SHORTEST_REFERENCE = 0.005


def clearance_shortfall(min_clearance: float) -> float:
    """How far (0 to 1) a run came inside :data:`CLEARANCE_MARGIN` of an obstacle: 0 at the margin or beyond, 1 on contact.

    A dense version of the collision penalty: it grows as the arm passes
    closer, so a near miss already costs a little and a learner sees which
    way is safer before it ever collides. Penetration is charged apart.
    """
    if not math.isfinite(min_clearance):  # no obstacle, or nothing ran
        return 0.0
    return float(np.clip((CLEARANCE_MARGIN - min_clearance) / CLEARANCE_MARGIN, 0.0, 1.0))


def duration_measure(duration: float, straight_duration: float | None) -> float:
    """The duration term's measure: seconds, or (with the straight move's duration) ``T / T_straight - 1``.

    Relative to the straight move, a detour of the same shape costs the same
    on a short move as on a long one, and 0 means as fast as the straight
    move (negative: faster, e.g. with the duration entry).
    """
    if straight_duration is None:
        return duration
    return duration / max(straight_duration, _SHORTEST_REFERENCE) - 1.0


def outcome_penalties(
    weights: Mapping[str, float], outcome, straight_duration: float | None = None
) -> dict[str, float]:
    """The reward terms every via-point env charges for an executed trajectory (:data:`OUTCOME_TERMS`).

    ``straight_duration`` (s): measure the duration relative to it (:func:`duration_measure`).
    """
    return {
        "collision": -weights["collision"] * float(outcome.collided),
        "penetration": -weights["penetration"] * outcome.penetration,
        "clearance": -weights["clearance"] * clearance_shortfall(outcome.min_clearance),
        "duration": -weights["duration"] * duration_measure(outcome.duration, straight_duration),
        "tracking": -weights["tracking"] * outcome.tracking_rms,
        "acceleration": -weights["acceleration"] * outcome.acceleration_cost,
        "jerk": -weights["jerk"] * outcome.jerk_cost,
        "joint_limits": -weights["joint_limits"] * float(outcome.limit_violation),
    }
