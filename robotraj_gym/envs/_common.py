"""What the environments share: action checks, planning, outcomes of a run, rewards.

An environment step is always the same pipeline: check the action
(:func:`check_action`), turn it into points or planner parameters, plan
(:func:`plan_through`), execute on the arm (physics or kinematic), and read
the :class:`~robotraj_gym.sim.ExecutionLog` into an :class:`Outcome` that
the reward and ``info`` are computed from.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..planning import InfeasibleTrajectoryError, cubic_via, lspb_via, quintic_via
from ..validation import choice, number

__all__ = [
    "CLEARANCE_CAP",
    "PLANNERS",
    "CheckedAction",
    "Outcome",
    "check_action",
    "merge_weights",
    "outcome_from_log",
    "plan_through",
]

PLANNERS = ("lspb_via", "cubic_via", "quintic_via")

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


def merge_weights(defaults: Mapping[str, float], overrides) -> Mapping[str, float]:
    """Default reward weights updated with ``overrides`` (a mapping); unknown names or non-finite values raise."""
    weights = dict(defaults)
    for name, value in dict(overrides or {}).items():
        choice("reward_weights key", name, tuple(weights))
        weights[name] = number(f"reward_weights[{name!r}]", value)
    return MappingProxyType(weights)


# ---------------------------------------------------------------- planning
def polynomial_durations(points: np.ndarray, v_max: np.ndarray, acc: np.ndarray, planner: str) -> np.ndarray:
    """Segment durations for cubic or quintic segments whose peaks meet ``v_max`` and ``acc``."""
    speed_factor, acc_factor = _POLY_TIMING[planner]
    dist = np.abs(np.diff(points, axis=0))
    needed = np.maximum(speed_factor * dist / v_max, np.sqrt(acc_factor * dist / acc))
    return np.maximum(needed.max(axis=1), _MIN_SEGMENT)


def plan_through(points: np.ndarray, planner: str, *, v_max, acc, duration_scale: float = 1.0):
    """Plan start -> vias -> goal with ``planner``, at rest at both ends.

    The nominal timing is the planner's own for the speed ``v_max`` and
    acceleration ``acc`` (per joint): ``lspb_via(v_max=...)`` for LSPB, or
    :func:`polynomial_durations` for cubic and quintic segments. A
    ``duration_scale`` other than 1 stretches or squeezes every segment;
    squeezed LSPB segments may no longer hold their blends, which raises
    :class:`~robotraj_gym.planning.InfeasibleTrajectoryError`.
    """
    if planner == "lspb_via":
        nominal = lspb_via(points, v_max=v_max, acc=acc)
        if duration_scale == 1.0:
            return nominal
        return lspb_via(points, durations=np.asarray(nominal.durations) * duration_scale, acc=acc)
    durations = polynomial_durations(points, np.asarray(v_max), np.asarray(acc), planner) * duration_scale
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return (cubic_via if planner == "cubic_via" else quintic_via)(points, times)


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


def outcome_penalties(weights: Mapping[str, float], outcome) -> dict[str, float]:
    """The reward terms every via-point env charges for an executed trajectory."""
    return {
        "collision": -weights["collision"] * float(outcome.collided),
        "penetration": -weights["penetration"] * outcome.penetration,
        "duration": -weights["duration"] * outcome.duration,
        "tracking": -weights["tracking"] * outcome.tracking_rms,
        "acceleration": -weights["acceleration"] * outcome.acceleration_cost,
        "jerk": -weights["jerk"] * outcome.jerk_cost,
        "joint_limits": -weights["joint_limits"] * float(outcome.limit_violation),
    }
