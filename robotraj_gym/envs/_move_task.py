"""The task of ``LSPBTuning-v0``: one free move (start, a few via points, goal), no obstacles.

Episodes: the 2R's start and goal as the via-point task draws them
(:meth:`~._planar_task.PlanarTask.draw_endpoints`); a URDF arm's within
``home +- 0.6`` rad, 0.15 rad inside the joint limits. Via points sit evenly
on the straight joint-space line, each joint moved by up to +-0.3 rad
(clipped to the limits). The observation is the move itself, the points and
its minimum duration: the arm is at rest at the start until the step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..planning import lspb_via
from ..robots import Planar2R
from ..sim import ExecutionLog
from ._common import try_plan
from ._planar_task import PlanarTask
from ._task import Scenario, Task

__all__ = ["MoveTask"]

_JOINT_MARGIN = 0.15  # start and goal of a URDF arm stay this far (rad) inside the joint limits
_HOME_SPREAD = 0.6  # ... and this close (rad) to home, per joint
_VIA_JITTER = 0.3  # via points leave the straight line by up to this (rad), per joint
_MAX_DURATION = 20.0  # s: the observation's bound on the minimum duration


@dataclass(frozen=True, eq=False)
class MoveTask(Task):
    """A move for ``robot`` through ``n_vias`` via points, timed at ``v_max`` and ``acc_limit``.

    ``scenario.extra`` holds ``points`` (start, vias, goal: ``(n_vias + 2, n)``)
    and ``nominal`` (the segment durations of the LSPB at the limits, s).
    """

    robot: Any  # Planar2R or UrdfArm
    n_vias: int
    v_max: NDArray[np.float64]
    acc_limit: NDArray[np.float64]
    goal_tolerance: float = 0.02
    max_obstacles: int = 0

    @property
    def limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        lo, hi = np.asarray(self.robot.joint_limits, dtype=float).T
        return lo, hi

    @cached_property
    def observation_space(self) -> gym.spaces.Box[np.float32]:  # type: ignore[override]  # fixed by the settings
        lo, hi = self.limits
        low = np.concatenate([np.tile(lo, 2 + self.n_vias), [0.0]]).astype(np.float32)
        high = np.concatenate([np.tile(hi, 2 + self.n_vias), [_MAX_DURATION]]).astype(np.float32)
        return gym.spaces.Box(low, high, dtype=np.float32)

    def observe(
        self, scenario: Scenario, q: NDArray[np.float64], qd: NDArray[np.float64], extra: ArrayLike = ()
    ) -> NDArray[np.float32]:
        points, nominal = scenario.extra["points"], scenario.extra["nominal"]
        obs = np.concatenate([points.reshape(-1), [float(nominal.sum())], np.asarray(extra, dtype=float)])
        space = self.observation_space
        return np.clip(obs.astype(np.float32), space.low, space.high)

    def goal_error(self, scenario: Scenario, q: NDArray[np.float64]) -> float:
        """The largest joint's distance to the goal (rad)."""
        return float(np.abs(np.asarray(q) - scenario.goal).max())

    def new_scenario(self, rng: np.random.Generator, options: Mapping[str, Any]) -> Scenario:
        """A move drawn from ``rng``; ``options`` may fix ``"start"``, ``"goal"`` and ``"vias"`` (rad)."""
        start, goal = self._endpoints(rng)
        start = start if options.get("start") is None else np.asarray(options["start"], dtype=float)
        goal = goal if options.get("goal") is None else np.asarray(options["goal"], dtype=float)
        vias = (
            self._vias(rng, start, goal)
            if options.get("vias") is None
            else np.asarray(options["vias"], dtype=float).reshape(-1, start.size)
        )
        points = np.vstack([start, vias, goal])
        nominal, message = try_plan(lambda: lspb_via(points, v_max=self.v_max, acc=self.acc_limit))
        if nominal is None or nominal.duration <= 0.0:
            raise ValueError(f"the move in options cannot be planned: {message or 'start and goal coincide'}")
        durations = np.asarray(nominal.durations, dtype=float)
        return Scenario(start, goal, [], None, extra={"points": points, "nominal": durations})

    def _endpoints(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(self.robot, Planar2R):
            return PlanarTask(self.robot, (1, 1), (0.1,), 0.0).draw_endpoints(rng)
        lo, hi = self.limits
        lo, hi = lo + _JOINT_MARGIN, hi - _JOINT_MARGIN
        home = np.clip(np.asarray(self.robot.home, dtype=float), lo, hi)
        start = np.clip(home + rng.uniform(-_HOME_SPREAD, _HOME_SPREAD, home.size), lo, hi)
        goal = np.clip(home + rng.uniform(-_HOME_SPREAD, _HOME_SPREAD, home.size), lo, hi)
        return start, goal

    def _vias(self, rng: np.random.Generator, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        fractions = np.arange(1, self.n_vias + 1)[:, None] / (self.n_vias + 1)
        jitter = rng.uniform(-_VIA_JITTER, _VIA_JITTER, (self.n_vias, start.size))
        return np.clip(start + fractions * (goal - start) + jitter, *self.limits)

    # ------------------------------------------------------------- judging
    def judge(self, scenario: Scenario, log: ExecutionLog) -> dict[str, Any]:
        """What a run of the move did, as the env's ``info`` reports it.

        ``overshoot``: how far (rad) any joint passed beyond its goal in the
        direction of its motion; ``success``: the last sample within
        ``goal_tolerance`` of the goal (largest joint) and no overshoot
        beyond it; ``saturation``: the largest fraction of ticks a joint's
        torque sat at its effort limit; ``peak_torque_ratio``: the largest
        |torque| / effort limit.
        """
        start, goal = scenario.start, scenario.goal
        overshoot = float(max(0.0, np.max((log.q - goal) * np.sign(goal - start))))
        final_error = self.goal_error(scenario, log.q[-1])
        error = log.error
        return {
            "success": bool(final_error <= self.goal_tolerance and overshoot <= self.goal_tolerance),
            "duration": log.duration,
            "saturation": float(log.saturation.max()),
            "peak_torque_ratio": float(np.max(np.abs(log.torque) / log.effort_limits)) if log.torque.size else 0.0,
            "tracking_rms": float(np.sqrt(np.mean(error * error))),
            "overshoot": overshoot,
            "final_error": final_error,
            "joint_limit_violation": bool(log.limit_violations),
        }

    @staticmethod
    def run_terms(
        weights: Mapping[str, float], measures: Mapping[str, Any], minimum_duration: float
    ) -> dict[str, float]:
        """The reward terms a run is charged (the env's docstring lists the weights)."""
        return {
            "success": weights["success"] * float(measures["success"]),
            "duration": -weights["duration"] * measures["duration"] / max(minimum_duration, 1e-9),
            "saturation": -weights["saturation"] * measures["saturation"],
            "tracking": -weights["tracking"] * measures["tracking_rms"],
            "overshoot": -weights["overshoot"] * measures["overshoot"],
            "joint_limits": -weights["joint_limits"] * float(measures["joint_limit_violation"]),
        }
