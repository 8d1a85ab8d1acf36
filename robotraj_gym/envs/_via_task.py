"""The one-step via-point env shared by ``ViaPoint2R-v0`` and ``ViaPointArm-v0``.

One action is one whole trajectory: start -> K via points -> goal, planned,
executed, judged, and the episode ends (a contextual bandit). An env
composes a task (the episodes and the observation), a world and an
executor (:mod:`._task`); :class:`ViaPointEnv` does the step with them,
and :meth:`ViaPointEnv.evaluate_actions` judges many actions at once.

Every step returns the same ``info`` keys (:func:`via_info_keys`), whether
the action was used, clipped, refused by the planner or unusable; a value
that could not be computed is NaN (see the env docstrings' info tables).
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import ArrayLike, NDArray

from ..planning import SERVO_PERIOD, Trajectory
from ..validation import choice, in_range, integer, positive, positive_per_joint
from ._common import (
    DURATION_REFERENCES,
    PLANNERS,
    CheckedAction,
    Outcome,
    blank_info,
    check_action,
    merge_weights,
    outcome_from_log,
    pad_slots,
    plan_through,
    try_plan,
    via_error,
)
from ._executors import Executor, Run
from ._state import EpisodeStateMixin, action_batch
from ._task import Scenario, Task
from ._via_actions import PlannedAction, ViaActions, ViaFrame
from ._world import SimWorld

__all__ = ["VIA_REWARD_WEIGHTS", "VIA_STEP_KEYS", "Scenario", "ViaPointEnv", "via_info_keys"]

#: Default reward weights of the via-point tasks (see the env docstrings).
VIA_REWARD_WEIGHTS = MappingProxyType(
    {
        "success": 1.0,  # bonus: goal reached, no collision
        "collision": 1.0,  # penalty: any contact with an obstacle, the arm itself or the floor
        "penetration": 5.0,  # per m of the deepest penetration
        "clearance": 0.0,  # dense: per unit of shortfall below the 0.1 m clearance margin (0 at it, 1 on contact)
        "duration": 0.1,  # per s of motion (duration_reference="straight": per unit of T / T_straight - 1)
        "tracking": 1.0,  # per rad of tracking-error RMS
        "acceleration": 0.02,  # per unit of mean (qdd / acc)^2
        "jerk": 0.02,  # per unit of mean (delta qdd / acc)^2 between ticks
        "joint_limits": 0.5,  # any setpoint or measured state beyond a position or speed limit
        "infeasible": 2.0,  # the planner refused the points or timing
        "invalid": 2.0,  # NaN, inf, wrong size or out-of-range action
    }
)

#: ``info`` keys of every via-point step, in order (plus :data:`_DURATION_KEYS`
#: with a duration entry and ``log`` with ``return_log=True``).
VIA_STEP_KEYS = (
    "success",
    "collision",
    "contact",
    "min_clearance",
    "clearances",
    "penetration",
    "duration",
    "tracking_rms",
    "final_error",
    "via_error",
    "joint_limit_violation",
    "acceleration_cost",
    "jerk_cost",
    "infeasible",
    "message",
    "invalid_action",
    "invalid_reason",
    "vias",
    "reward_terms",
)
_DURATION_KEYS = ("minimum_duration", "duration_stretch")


def via_info_keys(*, duration_action: bool, return_log: bool) -> frozenset[str]:
    """The ``info`` keys every step of a via-point env returns, for its settings."""
    return frozenset(VIA_STEP_KEYS + (_DURATION_KEYS if duration_action else ()) + (("log",) if return_log else ()))


class ViaPointEnv(EpisodeStateMixin, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """The one-step via-point env: a task, a world, an executor and the action settings, composed.

    See :class:`~robotraj_gym.envs.ViaPoint2REnv` for the task's tables and
    :mod:`._task` for the composition. A subclass's constructor calls
    :meth:`_setup_via_task` and then :meth:`_compose` with its
    :class:`~._task.Task`, :class:`~._world.SimWorld` and executors.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4, "autoreset_mode": AutoresetMode.SAME_STEP}
    EPISODE_FIELDS = ("_scenario", "_last_path", "_last_vias")

    action_space: gym.spaces.Box[np.float32]
    observation_space: gym.spaces.Box[np.float32]
    #: Obstacle slots of the observation and of the per-slot infos.
    max_obstacles: int
    #: What the episodes ask: how they are drawn, the observation, when the goal is reached.
    task: Task
    #: Runs the step's trajectory: physics, kinematic or analytic (chosen in the constructor).
    executor: Executor
    #: The executor without dynamics that :meth:`evaluate_actions` uses (the executor itself when it has none).
    ideal_executor: Executor
    #: The simulator the trajectories run on (and that renders).
    _world: SimWorld

    def _compose(self, task: Task, world: SimWorld, executor: Executor, ideal_executor: Executor) -> None:
        if not ideal_executor.ideal:
            raise TypeError(f"ideal_executor must run without dynamics, got a {ideal_executor.kind!r} executor")
        self.task, self._world, self.executor, self.ideal_executor = task, world, executor, ideal_executor
        self.max_obstacles = task.max_obstacles
        self.observation_space = task.observation_space

    # ------------------------------------------------------------ the parts
    def _new_scenario(self, options: dict[str, Any]) -> Scenario:
        """This episode's scenario, drawn from ``np_random`` (``options`` from :meth:`reset`), with its witness."""
        scenario = self.task.new_scenario(self.np_random, options)
        if self.frame.anchored:  # the residual frame's zero action: the heuristic's plan for this episode
            scenario.extra["anchor"] = self.task.heuristic_vias(scenario, self.actions.bind(None), full_range=True)
        if self.duration_reference == "straight":
            scenario.extra["straight_duration"] = self._straight_duration(scenario)
        scenario.witness = self.task.witness(self.np_random, scenario, self._bound(scenario))
        return scenario

    def _bound(self, scenario: Scenario) -> ViaActions:
        """:attr:`actions` with ``scenario``'s anchor bound (the same object for frames without one)."""
        return self.actions.bind(scenario.extra["anchor"]) if self.frame.anchored else self.actions

    def _episode_actions(self) -> ViaActions:
        return self._bound(self._require_scenario())

    def _straight_duration(self, scenario: Scenario) -> float:
        """The straight move's duration (s) at this env's nominal timing: the reference of ``duration_reference="straight"``."""
        points = np.vstack([scenario.start, self.actions.straight_vias(scenario.start, scenario.goal), scenario.goal])
        trajectory, _ = try_plan(lambda: plan_through(points, self.planner, v_max=self.v_max, acc=self.acc))
        duration = self.actions.minimum_duration(points) if trajectory is None else float(trajectory.duration)
        # as executed: the servo loop runs whole ticks, the last one reaching the end
        return math.ceil(duration / SERVO_PERIOD - 1e-6) * SERVO_PERIOD

    def heuristic_vias(self) -> NDArray[np.float64]:
        """The heuristic's via points ``(K, n)`` for this episode (:meth:`~._task.Task.heuristic_vias`, in this env's range).

        In the ``"residual"`` frame they are the anchor, the zero action's via points.
        """
        scenario = self._require_scenario()
        if self.frame.anchored:
            return np.array(scenario.extra["anchor"])
        return self.task.heuristic_vias(scenario, self.actions, full_range=False)

    def _observe(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float32]:
        """The observation of the arm at ``q``, ``qd`` in the current scenario."""
        return self.task.observe(self._require_scenario(), q, qd)

    def _setup_via_task(
        self,
        robot,
        *,
        n_vias: int,
        planner: str,
        via_frame: str,
        via_range: float,
        duration_action: bool,
        speed_fraction: float,
        max_acceleration,
        reward_weights,
        goal_tolerance: float,
        return_log: bool,
        render_mode,
        render_size,
        duration_reference: str = "absolute",
    ) -> None:
        choice("render_mode", render_mode, self.metadata["render_modes"], none_ok=True)
        choice("planner", planner, PLANNERS)
        n_vias = integer("n_vias", n_vias, low=1, high=8)
        speed_fraction = in_range("speed_fraction", speed_fraction, 0.0, 1.0, low_open=True)
        goal_tolerance = positive("goal_tolerance", goal_tolerance)
        self.robot = robot
        self.render_mode = render_mode
        self.render_size = tuple(int(v) for v in render_size)
        self.planner = planner
        self.n_vias = int(n_vias)
        self.duration_action = bool(duration_action)
        self.return_log = bool(return_log)
        self.goal_tolerance = float(goal_tolerance)
        self.weights = merge_weights(VIA_REWARD_WEIGHTS, reward_weights)
        self.duration_reference = choice("duration_reference", duration_reference, DURATION_REFERENCES)
        lower, upper = np.asarray(robot.joint_limits, dtype=float).T
        self.frame = ViaFrame(via_frame, lower, upper, float(via_range))
        v_limit = np.asarray(robot.velocity_limits, dtype=float)
        self.v_max = float(speed_fraction) * v_limit
        self.acc = positive_per_joint("max_acceleration", max_acceleration, robot.n_joints).copy()
        #: How this env's actions become trajectories (:class:`~._via_actions.ViaActions`).
        self.actions = ViaActions(
            self.frame, self.n_vias, planner, self.v_max, v_limit, self.acc, duration_action=self.duration_action
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (self.actions.size,), np.float32)
        self._info_keys = via_info_keys(duration_action=self.duration_action, return_log=self.return_log)
        self._scenario: Scenario | None = None
        self._last_path: np.ndarray | None = None
        self._last_vias: np.ndarray | None = None

    # --------------------------------------------------------------- actions
    def decode(self, action: np.ndarray, start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        """Via points ``(K, n)`` and the asked duration stretch (NaN without a duration entry) of a checked action."""
        return self._episode_actions().decode(action, start, goal)

    def encode(self, vias: np.ndarray, start: np.ndarray, goal: np.ndarray, stretch: float | None = None) -> np.ndarray:
        """The action (float32) that asks for ``vias`` (and ``stretch`` x the minimum time, default the nominal duration)."""
        return self._episode_actions().encode(vias, start, goal, stretch)

    def straight_action(self) -> np.ndarray:
        """The action whose vias lie evenly on the straight joint-space line of this episode (nominal duration)."""
        s = self._require_scenario()
        return self._episode_actions().straight(s.start, s.goal)

    def plan(self, action: np.ndarray, start: np.ndarray, goal: np.ndarray) -> PlannedAction:
        """``(trajectory or None, message, vias, stretch, minimum_duration)`` for a checked action."""
        return self._episode_actions().plan(action, start, goal)

    # ------------------------------------------------------------------ step
    def step(self, action: NDArray[np.float32]) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        scenario = self._require_scenario()
        info, planned = self._attempt(check_action(action, self.action_space), scenario)
        run = None
        if planned is not None:
            self._last_vias = planned.vias
            if planned.trajectory is not None:
                run = self.executor.run(planned.trajectory, scenario)
                self._last_path = run.log.q
        outcome = self._judge(info, planned, run)
        q, qd = (
            (scenario.start, np.zeros_like(scenario.start)) if outcome is None else (outcome.final_q, outcome.final_qd)
        )
        obs = self._observe(q, qd)
        if self.render_mode == "human":
            self.render()
        return obs, float(sum(info["reward_terms"].values())), True, False, info

    def evaluate_actions(self, actions: ArrayLike) -> tuple[NDArray[np.float64], list[dict[str, Any]]]:
        """The rewards ``(K,)`` and infos of K actions ``(K, action size)`` for this episode, none of them taken.

        Each action is judged as :meth:`step` would judge it, from the
        episode's start, but run without dynamics: through the executor of
        ``physics=False`` (analytic or kinematic, as the env's
        ``collision_check`` says), all K in one batch where that executor
        batches. So with ``physics=False`` the results equal K separate
        steps from this state; with physics they are the ideal-tracking
        ones. The env is left as it was: the episode, the random generator
        and what ``render`` draws do not change. For bandit and search
        methods (e.g. :func:`robotraj_gym.rl.baselines.cem_action`).
        """
        scenario = self._require_scenario()
        batch = action_batch(actions, self.action_space.shape[0])
        attempts = [self._attempt(check_action(row, self.action_space), scenario) for row in batch]
        runnable: list[tuple[int, Trajectory]] = []
        for i, (_, planned) in enumerate(attempts):
            if planned is not None and planned.trajectory is not None:
                runnable.append((i, planned.trajectory))
        runs: list[Run | None] = [None] * len(attempts)
        done = self.ideal_executor.run_many([trajectory for _, trajectory in runnable], scenario)
        for (i, _), result in zip(runnable, done, strict=True):
            runs[i] = result
        infos = []
        for (info, planned), run in zip(attempts, runs, strict=True):
            self._judge(info, planned, run)
            infos.append(info)
        return np.array([sum(info["reward_terms"].values()) for info in infos], dtype=float), infos

    def _attempt(self, checked: CheckedAction, scenario: Scenario) -> tuple[dict[str, Any], PlannedAction | None]:
        """The info of an action before it runs, and its plan (None when the action is unusable)."""
        info = self._blank_info(checked)
        if checked.value is None:
            return info, None
        planned = self.plan(checked.value, scenario.start, scenario.goal)
        info["vias"] = planned.vias
        if self.duration_action:
            info.update(minimum_duration=planned.minimum_duration, duration_stretch=planned.stretch)
        if planned.trajectory is None:
            info.update(infeasible=True, message=planned.message)
        return info, planned

    def _judge(self, info: dict[str, Any], planned: PlannedAction | None, run: Run | None) -> Outcome | None:
        """Complete ``info`` from the run (if any) with every reward term; the run's outcome."""
        outcome = None
        if run is not None and planned is not None and planned.trajectory is not None:
            outcome = outcome_from_log(run.log, run.keys, acc_ref=self.acc, grounded_links=run.grounded)
            info.update(self._outcome_info(outcome, planned.trajectory, planned.vias))
            if self.return_log:
                info["log"] = run.log
        info["reward_terms"] = self._reward_terms(info, outcome)
        if info.keys() != self._info_keys:  # a broken promise to vector envs and loggers: fail loudly
            raise RuntimeError(f"internal error: info keys {sorted(info)} differ from {sorted(self._info_keys)}")
        return outcome

    def _blank_info(self, checked: CheckedAction) -> dict[str, Any]:
        # nothing executed: the arm stays at rest at the start
        info = blank_info(
            checked,
            max_obstacles=self.max_obstacles,
            final_error=self._goal_error(self._require_scenario().start),
            duration_action=self.duration_action,
            return_log=self.return_log,
        )
        info["vias"] = np.full((self.n_vias, self.robot.n_joints), np.nan)
        return info

    def _outcome_info(self, outcome: Outcome, trajectory: Trajectory, vias: np.ndarray) -> dict[str, Any]:
        error = self._goal_error(outcome.final_q)
        return {
            "success": bool(not outcome.collided and self.task.reaches_goal(error)),
            "collision": outcome.collided,
            "contact": outcome.first_contact or "",
            "min_clearance": outcome.min_clearance,
            "clearances": pad_slots(outcome.clearances, self.max_obstacles),
            "penetration": outcome.penetration,
            "duration": outcome.duration,
            "tracking_rms": outcome.tracking_rms,
            "final_error": error,
            "via_error": via_error(trajectory, vias),
            "joint_limit_violation": outcome.limit_violation,
            "acceleration_cost": outcome.acceleration_cost,
            "jerk_cost": outcome.jerk_cost,
        }

    def _reward_terms(self, info: dict[str, Any], outcome: Outcome | None) -> dict[str, float]:
        # every term on every step: one not charged is 0
        return Task.reward_terms(
            self.weights,
            invalid=info["invalid_action"],
            infeasible=info["infeasible"],
            success=info["success"],
            outcome=outcome,
            straight_duration=self._require_scenario().extra.get("straight_duration"),
        )

    def _goal_error(self, q: np.ndarray) -> float:
        """The task's distance to the goal (joint-space norm, rad, unless the task says otherwise)."""
        return self.task.goal_error(self._require_scenario(), q)

    def info_keys(self) -> frozenset[str]:
        """The keys of every step's ``info`` for this env's settings."""
        return self._info_keys

    # ----------------------------------------------------------------- reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        scenario = self._scenario = self._new_scenario(dict(options or {}))
        self._last_path = None
        self._last_vias = None
        self._world.set_obstacles(scenario.obstacles)
        start = scenario.start
        if self.render_mode == "human":
            self._world.sim.reset(start)
        info = {"blocked": scenario.blocked, "n_obstacles": len(scenario.obstacles)}
        return self._observe(start, np.zeros_like(start)), info

    # ---------------------------------------------------------------- render
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: pass render_mode='rgb_array' or 'human' to the constructor"
            )
            return None
        self._pose_for_render()
        if self.render_mode == "human":
            return None
        goal = None if self._scenario is None else self._scenario.goal
        return self._world.render(*self.render_size, path=self._last_path, vias=self._last_vias, goal=goal)

    def _pose_for_render(self) -> None:
        if self._scenario is None:
            return
        sim = self._world.sim
        q = self._scenario.start if self._last_path is None else self._last_path[-1]
        sim.reset(q)
