"""What an episode asks of the agent: the :class:`Task` base and the :class:`Scenario` it draws.

An environment is a composition (the shape of panda-gym's ``RobotTaskEnv``,
kept small):

* a :class:`Task`: draws each episode's :class:`Scenario` from the env's
  random generator (:meth:`Task.new_scenario`), turns the arm's state into
  the observation (:meth:`Task.observe`, :attr:`Task.observation_space`),
  says how far the arm is from the goal and when it got there, and charges
  the reward terms every via-point env shares (:meth:`Task.reward_terms`);
* a world (:class:`~._world.SimWorld`): the PyBullet scene through
  :class:`~robotraj_gym.sim.Simulator`, made when first needed;
* an executor (:mod:`._executors`), chosen once in the constructor:
  physics, kinematic or analytic;
* the action settings (:class:`~._via_actions.ViaActions`): how an action
  becomes via points, a timing and a trajectory.

The env's ``step`` checks the action, plans, runs the trajectory through the
executor and asks the task for the observation and the reward terms; the
env file itself is its docstring table and this composition.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._common import OUTCOME_TERMS, Outcome, outcome_penalties
from ._world import Obstacle

if TYPE_CHECKING:
    from ._via_actions import ViaActions

__all__ = ["Scenario", "Task"]


@dataclass
class Scenario:
    """One episode's task: where the arm starts, where it must go, what is in the way."""

    start: np.ndarray
    goal: np.ndarray
    obstacles: list[Obstacle]  # in slot order
    blocked: bool | None  # does the straight move collide (None: not classified)
    witness: np.ndarray | None = None  # an action of the env's own action space known to succeed kinematically
    line_clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    line_fraction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # planar tasks: unit gradient (2), step (rad)
    line_escape: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    extra: dict[str, Any] = field(default_factory=dict)


class Task(ABC):
    """An episode generator and observer for one arm (see the module docstring)."""

    #: The flat float32 observation the task gives.
    observation_space: gym.spaces.Box[np.float32]
    #: Obstacle slots of the observation and of the per-slot infos.
    max_obstacles: int
    #: The goal counts as reached within this of :meth:`goal_error`.
    goal_tolerance: float

    @abstractmethod
    def new_scenario(self, rng: np.random.Generator, options: Mapping[str, Any]) -> Scenario:
        """An episode drawn from ``rng`` (``options`` from ``reset`` may fix parts of it)."""

    @abstractmethod
    def observe(
        self, scenario: Scenario, q: NDArray[np.float64], qd: NDArray[np.float64], extra: ArrayLike = ()
    ) -> NDArray[np.float32]:
        """The observation of the arm at ``q``, ``qd`` in ``scenario`` (``extra`` appended, e.g. the step count)."""

    def witness(self, rng: np.random.Generator, scenario: Scenario, actions: ViaActions) -> np.ndarray | None:
        """An action of ``actions`` known to solve ``scenario`` kinematically, or None (none searched by default)."""
        return None

    def heuristic_vias(self, scenario: Scenario, actions: ViaActions, *, full_range: bool) -> NDArray[np.float64]:
        """The heuristic's via points ``(K, n)`` for ``scenario``: the straight line's unless the task has a rule.

        ``full_range``: search detours over the whole joint range rather than
        ``actions``' ``via_range`` (the residual frame's anchor).
        """
        return actions.straight_vias(scenario.start, scenario.goal)

    def goal_error(self, scenario: Scenario, q: NDArray[np.float64]) -> float:
        """How far ``q`` is from the goal: the joint-space distance (rad) unless the task says otherwise."""
        return float(np.linalg.norm(np.asarray(q) - scenario.goal))

    def reaches_goal(self, error: float) -> bool:
        """Whether a :meth:`goal_error` of ``error`` counts as the goal reached (within ``goal_tolerance``)."""
        return error <= self.goal_tolerance

    @staticmethod
    def reward_terms(
        weights: Mapping[str, float],
        *,
        invalid: bool,
        infeasible: bool,
        success: bool,
        outcome: Outcome | None,
        straight_duration: float | None = None,
    ) -> dict[str, float]:
        """Every via-point reward term (0 where not charged): the action's faults, the success bonus, the run's costs.

        ``straight_duration`` (s): charge the duration relative to the straight move's (``duration_reference="straight"``).
        """
        terms = {
            "invalid": -weights["invalid"] * float(invalid),
            "infeasible": -weights["infeasible"] * float(infeasible),
            "success": weights["success"] * float(success),
        }
        if outcome is None:
            terms.update(dict.fromkeys(OUTCOME_TERMS, 0.0))
        else:
            terms.update(outcome_penalties(weights, outcome, straight_duration))
        return terms
