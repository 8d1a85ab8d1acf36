"""The machinery of the sequential via-point env: one via point per step, each step one segment.

:class:`SequentialViaEnv` is ``SequentialVia2R-v0`` without its docstring
table and its composition (:mod:`robotraj_gym.envs.sequential_via_2r`):
the step (the via point of an action, the segment from the current state,
its run through the env's executor), the info and reward terms, the render.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from ..planning import SERVO_PERIOD, Trajectory, cubic_via, quintic_via
from ..robots import Planar2R
from ..validation import positive_per_joint
from ._common import (
    OUTCOME_TERMS,
    blank_info,
    check_action,
    merge_weights,
    outcome_from_log,
    outcome_penalties,
    pad_slots,
    polynomial_durations,
    try_plan,
)
from ._executors import Executor, Run
from ._planar_task import PlanarTask
from ._state import EpisodeStateMixin
from ._task import Scenario
from ._via_actions import ViaFrame, duration_entry, duration_stretch
from ._via_task import VIA_REWARD_WEIGHTS, VIA_STEP_KEYS
from ._world import SimWorld

__all__ = [
    "MAX_SEGMENTS",
    "SEQUENTIAL_PLANNERS",
    "SEQUENTIAL_REWARD_WEIGHTS",
    "SequentialViaEnv",
    "sequential_info_keys",
]

#: The via-point weights plus ``progress`` (per rad the commanded joints got closer to the goal).
SEQUENTIAL_REWARD_WEIGHTS = MappingProxyType({**VIA_REWARD_WEIGHTS, "progress": 0.2})

#: ``max_segments``' default, and the ``max_episode_steps`` of the registered spec.
MAX_SEGMENTS = 8

#: The planners that can start a segment from a moving state.
SEQUENTIAL_PLANNERS = {"cubic_via": cubic_via, "quintic_via": quintic_via}

# the one-step env's keys, with the segment's via point for the via points, its number, whether it reached the goal
_STEP_KEYS = (*(key for key in VIA_STEP_KEYS if key != "vias"), "reached_goal", "segment", "via")


def sequential_info_keys(*, duration_action: bool, return_log: bool) -> frozenset[str]:
    """The ``info`` keys every step of ``SequentialVia2R-v0`` returns, for its settings."""
    extra = (("minimum_duration", "duration_stretch") if duration_action else ()) + (("log",) if return_log else ())
    return frozenset(_STEP_KEYS + extra)


class SequentialViaEnv(EpisodeStateMixin, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """One via point per step from wherever the arm is; see :class:`~robotraj_gym.envs.SequentialVia2REnv`."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4, "autoreset_mode": AutoresetMode.SAME_STEP}
    EPISODE_FIELDS = ("_scenario", "_q", "_qd", "_measured", "_segments", "_last_path")

    action_space: gym.spaces.Box[np.float32]
    observation_space: gym.spaces.Box[np.float32]

    def _setup_sequential(
        self,
        robot: Planar2R,
        task: PlanarTask,
        world: SimWorld,
        executors: tuple[Executor, Executor],
        *,
        planner: str,
        max_step: float,
        snap_radius: float,
        max_segments: int,
        via_range: float,
        duration_action: bool,
        speed_fraction: float,
        max_acceleration,
        reward_weights,
        return_log: bool,
        render_mode: str | None,
        render_size,
    ) -> None:
        """Set the env up from checked settings and its parts (the env's constructor checks the arguments)."""
        self.robot, self.task, self._world = robot, task, world
        self.executor, self.ideal_executor = executors
        self.planner = planner
        self.max_step, self.snap_radius, self.max_segments = float(max_step), float(snap_radius), int(max_segments)
        self.duration_action, self.return_log = bool(duration_action), bool(return_log)
        self.goal_tolerance = task.goal_tolerance
        self.weights = merge_weights(SEQUENTIAL_REWARD_WEIGHTS, reward_weights)
        lower, upper = np.asarray(robot.joint_limits, dtype=float).T
        self.frame = ViaFrame("line", lower, upper, float(via_range))
        self.v_limit = np.asarray(robot.velocity_limits, dtype=float)
        self.v_max = float(speed_fraction) * self.v_limit
        self.acc = positive_per_joint("max_acceleration", max_acceleration, robot.n_joints).copy()
        self.max_obstacles = task.max_obstacles
        self._info_keys = sequential_info_keys(duration_action=self.duration_action, return_log=self.return_log)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2 + int(self.duration_action),), np.float32)
        self.observation_space = task.observation_space
        self.render_mode, self.render_size = render_mode, tuple(int(v) for v in render_size)
        self._scenario: Scenario | None = None
        self._last_path: NDArray[np.float64] | None = None

    # ----------------------------------------------------------------- reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        scenario = self._scenario = self.task.new_scenario(self.np_random, dict(options or {}))
        self._world.set_obstacles(scenario.obstacles)
        self._q, self._qd = scenario.start.copy(), np.zeros(2)
        self._measured = (self._q, self._qd)
        self._segments = 0
        self._last_path = None
        if self.render_mode == "human":
            self._world.sim.reset(self._q)
        return self._observe(), {"blocked": scenario.blocked, "n_obstacles": len(scenario.obstacles)}

    @property
    def commanded_q(self) -> NDArray[np.float64]:
        """Where the next segment starts: the joint position (rad) the last one was planned to end at (a copy)."""
        self._require_scenario()
        return self._q.copy()

    def _observe(self) -> NDArray[np.float32]:
        scenario = self._require_scenario()
        self.task.move_features(scenario, self._q)  # the straight move is from where the arm is now
        q, qd = self._measured
        return self.task.observe(scenario, q, qd, extra=(self._segments / self.max_segments,))

    # ------------------------------------------------------------------ step
    def via_point(self, action: np.ndarray) -> tuple[np.ndarray, bool]:
        """The via point of a checked action from the current state, and whether it is the goal."""
        goal = self._require_scenario().goal
        gap = goal - self._q
        length = float(np.linalg.norm(gap))
        base = self._q + gap * min(1.0, self.max_step / length) if length > 0 else goal
        via = np.clip(
            base + action[:2] * (self.frame.via_range * self.frame.half_range), self.frame.lower, self.frame.upper
        )
        if np.linalg.norm(goal - via) <= self.snap_radius:
            return goal.copy(), True
        return via, False

    def _points(self, via: np.ndarray, final: bool) -> np.ndarray:
        goal = self._require_scenario().goal
        return np.vstack([self._q, goal]) if final else np.vstack([self._q, via, goal])

    def _segment(self, via: np.ndarray, final: bool, stretch: float) -> Trajectory:
        """Current state -> via -> goal (or -> goal), of which the first segment runs.

        Nominal timing at ``v_max``; with a duration entry, the minimum time
        at the arm's speed limits stretched by ``stretch`` (1 to 3).
        """
        points = self._points(via, final)
        if self.duration_action:
            durations = polynomial_durations(points, self.v_limit, self.acc, self.planner) * stretch
        else:
            durations = polynomial_durations(points, self.v_max, self.acc, self.planner)
        # whole servo periods: a segment ending between two ticks would get a tick at rest appended
        durations = np.ceil(durations / SERVO_PERIOD - 1e-9) * SERVO_PERIOD
        times = np.concatenate([[0.0], np.cumsum(durations)])
        plan = SEQUENTIAL_PLANNERS[self.planner](points, times, v0=self._qd, vf=0.0)
        if final:
            return plan
        # the first segment only: the next step re-plans from its end
        return Trajectory(plan.breakpoints[:2], plan.coefficients[:1])

    def encode(self, offset: np.ndarray) -> np.ndarray:
        """The action (float32) with the via offset entries ``offset`` ``(2,)``, at the nominal duration.

        With a duration entry, it asks for the nominal timing of that segment
        as a multiple of its minimum time (as far as 1 to 3 reaches).
        """
        block = np.clip(np.asarray(offset, dtype=float).reshape(2), -1.0, 1.0)
        if not self.duration_action:
            return block.astype(np.float32)
        points = self._points(*self.via_point(block))
        nominal = polynomial_durations(points, self.v_max, self.acc, self.planner)[0]
        fastest = polynomial_durations(points, self.v_limit, self.acc, self.planner)[0]
        return np.append(block, duration_entry(nominal / fastest)).astype(np.float32)

    def straight_action(self) -> np.ndarray:
        """The zero offset (the next via straight towards the goal), at the nominal duration."""
        return self.encode(np.zeros(2))

    def info_keys(self) -> frozenset[str]:
        """The keys of every step's ``info`` for this env's settings."""
        return self._info_keys

    def _blank_info(self, checked) -> dict[str, Any]:
        # nothing executed: the arm stays where it is, at rest or moving
        info = blank_info(
            checked,
            max_obstacles=self.max_obstacles,
            final_error=float(np.linalg.norm(self._measured[0] - self._require_scenario().goal)),
            duration_action=self.duration_action,
            return_log=self.return_log,
        )
        info.update(reached_goal=False, segment=self._segments + 1, via=np.full(2, np.nan))
        return info

    def step(self, action: NDArray[np.float32]) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self._require_scenario()
        checked = check_action(action, self.action_space)
        info = self._blank_info(checked)
        w = self.weights
        terms = {"invalid": -w["invalid"] * float(checked.invalid), "infeasible": 0.0, "progress": 0.0, "success": 0.0}
        terms.update(dict.fromkeys(OUTCOME_TERMS, 0.0))
        if checked.value is None:
            return self._finish(info, terms, terminated=True)
        stretch = duration_stretch(checked.value[-1]) if self.duration_action else math.nan
        via, final = self.via_point(checked.value)
        info["via"] = via
        if self.duration_action:
            fastest = polynomial_durations(self._points(via, final), self.v_limit, self.acc, self.planner)[0]
            info.update(minimum_duration=float(fastest), duration_stretch=stretch)
        segment, message = try_plan(lambda: self._segment(via, final, stretch))
        if segment is None:
            info.update(infeasible=True, message=message)
            terms["infeasible"] = -w["infeasible"]
            return self._finish(info, terms, terminated=True)
        return self._execute_segment(segment, via, final, info, terms)

    def _execute_segment(self, segment, via, final, info, terms):
        run = self._run(segment)
        log, keys = run.log, run.keys
        outcome = outcome_from_log(log, keys, acc_ref=self.acc)
        goal = self._require_scenario().goal
        before = float(np.linalg.norm(goal - self._q))
        end = segment.position(segment.duration)
        self._q, self._qd = end, segment.velocity(segment.duration)
        self._measured = (np.array(log.q[-1]), np.array(log.qd[-1]))
        self._segments += 1
        error = self.task.goal_error(self._require_scenario(), self._measured[0])
        reached = bool(final and self.task.reaches_goal(error))
        success = reached and not outcome.collided
        w = self.weights
        terms.update(
            progress=w["progress"] * (before - float(np.linalg.norm(goal - end))),
            success=w["success"] * float(success),
        )
        terms.update(outcome_penalties(w, outcome))
        info.update(
            success=success,
            collision=outcome.collided,
            reached_goal=reached,
            contact=outcome.first_contact or "",
            min_clearance=outcome.min_clearance,
            clearances=pad_slots(outcome.clearances, self.max_obstacles),
            penetration=outcome.penetration,
            duration=outcome.duration,
            tracking_rms=outcome.tracking_rms,
            final_error=error,
            via_error=float(np.abs(end - via).max()),
            joint_limit_violation=outcome.limit_violation,
            acceleration_cost=outcome.acceleration_cost,
            jerk_cost=outcome.jerk_cost,
        )
        if self.return_log:
            info["log"] = log
        self._last_path = log.q
        return self._finish(info, terms, terminated=bool(final or outcome.collided))

    def _finish(self, info, terms, *, terminated: bool):
        info["reward_terms"] = terms
        if info.keys() != self._info_keys:  # a broken promise to vector envs and loggers: fail loudly
            raise RuntimeError(f"internal error: info keys {sorted(info)} differ from {sorted(self._info_keys)}")
        truncated = not terminated and self._segments >= self.max_segments
        if self.render_mode == "human":
            self.render()
        return self._observe(), float(sum(terms.values())), bool(terminated), bool(truncated), info

    def _run(self, segment: Trajectory) -> Run:
        """Execute one segment from the current state: physics, or kinematic (analytic or PyBullet)."""
        return self.executor.run(segment, self._require_scenario(), reset=self._segments == 0)

    # ---------------------------------------------------------------- render
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: pass render_mode='rgb_array' or 'human' to the constructor"
            )
            return None
        # a physics run leaves the arm where it stopped; else pose it where the measured state is
        if self._scenario is not None and not (self.executor.kind == "physics" and self._world.is_open):
            self._world.sim.reset(self._measured[0])
        if self.render_mode == "human":
            return None
        goal = None if self._scenario is None else self._scenario.goal
        return self._world.render(*self.render_size, path=self._last_path, goal=goal)
