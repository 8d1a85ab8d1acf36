"""``RoboTraj/SequentialVia2R-v0``: the ViaPoint2R task, one via point per step."""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from ..planning import SERVO_PERIOD, Trajectory, cubic_via, quintic_via
from ..validation import choice, in_range, integer, positive, positive_per_joint
from ._common import (
    OUTCOME_TERMS,
    check_action,
    merge_weights,
    outcome_from_log,
    outcome_penalties,
    pad_slots,
    polynomial_durations,
    try_plan,
)
from ._planar_task import OBSTACLE_RADII
from ._via_actions import ViaFrame, duration_entry, duration_stretch
from ._via_task import VIA_REWARD_WEIGHTS, Scenario
from ._world import SimWorld
from .via_point_2r import (
    COLLISION_CHECKS,
    draw_planar_scenario,
    execute_planar,
    planar_arm,
    planar_observation,
    planar_observation_space,
    planar_task,
)

__all__ = ["MAX_SEGMENTS", "SEQUENTIAL_REWARD_WEIGHTS", "SequentialVia2REnv", "sequential_info_keys"]

#: The via-point weights plus ``progress`` (per rad the commanded joints got closer to the goal).
SEQUENTIAL_REWARD_WEIGHTS = MappingProxyType({**VIA_REWARD_WEIGHTS, "progress": 0.2})

#: ``max_segments``' default, and the ``max_episode_steps`` of the registered spec.
MAX_SEGMENTS = 8

_PLANNERS = {"cubic_via": cubic_via, "quintic_via": quintic_via}

_STEP_KEYS = (
    "success",
    "collision",
    "reached_goal",
    "segment",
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
    "via",
    "reward_terms",
)


def sequential_info_keys(*, duration_action: bool, return_log: bool) -> frozenset[str]:
    """The ``info`` keys every step of ``SequentialVia2R-v0`` returns, for its settings."""
    extra = (("minimum_duration", "duration_stretch") if duration_action else ()) + (("log",) if return_log else ())
    return frozenset(_STEP_KEYS + extra)


class SequentialVia2REnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """The ViaPoint2R task with one via point per step, re-planned from the current state.

    Episodes are drawn exactly as in :class:`ViaPoint2REnv` (same arm,
    obstacles, ``collision_share`` and options): the same seed and world
    settings give the same start, goal and obstacles in both envs, whatever
    either's action settings. Each step places one via
    point; the planner (``cubic_via`` or ``quintic_via``: both can start
    moving, which ``lspb_via`` cannot) plans current state -> via -> goal with
    Craig's via velocity and the arm executes the first segment only, so the
    next step starts where this one ended, at its velocity (velocity and,
    for quintics, acceleration stay continuous). A via within
    ``snap_radius`` of the goal becomes the goal itself: that segment ends at
    rest there.

    **Action space**: ``Box(-1, 1, (2 + duration_action,), float32)``

    ============  ============================================================
    entries       meaning
    ============  ============================================================
    0, 1          the via point: from the point ``max_step`` (rad, joint-space
                  norm) along the straight line to the goal (the goal itself
                  when nearer), offset by ``a * via_range * (hi - lo) / 2``;
                  clipped to the joint limits. The zero action walks
                  straight to the goal.
    2 (optional)  with ``duration_action=True``: the plan's timing, from its
                  minimum time at the arm's speed limits (3 rad/s) and
                  ``max_acceleration`` (``a = -1``) to three times it
                  (``a = 1``), linearly; every value is feasible.
    ============  ============================================================

    Nominal timing (no duration entry): cubic or quintic durations whose
    peaks meet ``speed_fraction * 3 rad/s`` and ``max_acceleration``.
    ``straight_action()`` is the zero offset at the nominal duration.

    **Observation space**: ``Box(float32, (11 + 9 * max_obstacles,))``: the
    :class:`ViaPoint2REnv` layout (q and qd are the arm's state after the
    segment: measured with physics; the straight-segment features run from
    the current q to the goal) plus, last, the fraction of ``max_segments``
    used.

    **Reward** per step (``reward_weights`` overrides
    :data:`SEQUENTIAL_REWARD_WEIGHTS`): the ViaPoint2R terms for the executed
    segment (success only on arrival), plus ``0.2 * progress`` where
    progress is how much closer (rad) the commanded joints came to the goal.

    **Starting state**: as :class:`ViaPoint2REnv`, at rest at the start.

    **Episode end**: terminated at the goal (success), on a collision, on an
    infeasible plan or an unusable (NaN, inf, wrong size) action;
    truncated after ``max_segments`` segments. The spec's
    ``max_episode_steps`` is 8, the default ``max_segments`` (one segment per
    step): with more segments pass ``max_episode_steps`` to
    ``gymnasium.make`` as well, or its ``TimeLimit`` cuts the episode at 8.

    **info**: the same keys after every step (``env.unwrapped.info_keys()``),
    with the meanings and the values when nothing ran of
    :class:`ViaPoint2REnv`'s table, for the segment, except that ``via``
    (the via point, ``(2,)``, the goal when snapped) stands for ``vias`` and
    ``final_error`` is measured from where the arm is; plus ``segment`` (its
    number, from 1) and ``reached_goal``. ``reward_terms`` always has every
    term, ``progress`` among them. A consumer that wants the episode's
    duration sums ``duration`` over the steps (``robotraj evaluate`` does).

    **Arguments**: ``planner="cubic_via"``, ``max_step=0.8``,
    ``snap_radius=0.2`` (rad), ``max_segments=8``, ``via_range=0.5``,
    ``duration_action=False``, ``physics=True``,
    ``collision_check="analytic"``, ``n_obstacles=(1, 3)``,
    ``obstacle_radii``, ``collision_share=0.5``, ``speed_fraction=0.5``,
    ``max_acceleration=4.0``, ``goal_tolerance=0.05``,
    ``reward_weights=None``, ``control="position"``, ``return_log=False``,
    ``render_mode``, ``render_size=(320, 240)``.

    **Version History**

    * v0, issue K: episodes no longer depend on ``speed_fraction`` and
      ``max_acceleration``; the duration entry maps onto one to three times
      the minimum time instead of ``2**a`` times the nominal timing;
      ``info`` has the same keys on every step (9 were missing when nothing
      ran; ``penetration``, ``acceleration_cost`` and ``jerk_cost`` are new;
      ``minimum_duration``, ``duration_stretch`` with a duration entry);
      ``reward_terms`` always holds every term; the spec declares
      ``max_episode_steps=8`` (it said None). Default episodes are unchanged.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4, "autoreset_mode": AutoresetMode.SAME_STEP}

    action_space: gym.spaces.Box[np.float32]
    observation_space: gym.spaces.Box[np.float32]

    def __init__(
        self,
        planner: str = "cubic_via",
        max_step: float = 0.8,
        snap_radius: float = 0.2,
        max_segments: int = MAX_SEGMENTS,
        via_range: float = 0.5,
        duration_action: bool = False,
        physics: bool = True,
        collision_check: str = "analytic",
        n_obstacles=(1, 3),
        obstacle_radii=OBSTACLE_RADII,
        collision_share: float = 0.5,
        speed_fraction: float = 0.5,
        max_acceleration=4.0,
        goal_tolerance: float = 0.05,
        reward_weights=None,
        control: str = "position",
        return_log: bool = False,
        render_mode: str | None = None,
        render_size=(320, 240),
    ):
        choice("planner", planner, _PLANNERS, hint="lspb_via cannot start from a moving state")
        choice("collision_check", collision_check, COLLISION_CHECKS)
        max_step, snap_radius = positive("max_step", max_step), positive("snap_radius", snap_radius)
        max_segments = integer("max_segments", max_segments, low=1)
        choice("render_mode", render_mode, self.metadata["render_modes"], none_ok=True)
        speed_fraction = in_range("speed_fraction", speed_fraction, 0.0, 1.0, low_open=True)
        self.robot = planar_arm()
        # Episodes are ViaPoint2R's: the same world settings and seed give the same start, goal and obstacles.
        self.task = planar_task(self.robot, n_obstacles, obstacle_radii, collision_share)
        self.planner = planner
        self.max_step, self.snap_radius, self.max_segments = float(max_step), float(snap_radius), int(max_segments)
        self.physics, self.collision_check = bool(physics), collision_check
        self.duration_action, self.return_log = bool(duration_action), bool(return_log)
        self.goal_tolerance = float(goal_tolerance)
        self.weights = merge_weights(SEQUENTIAL_REWARD_WEIGHTS, reward_weights)
        lower, upper = np.asarray(self.robot.joint_limits, dtype=float).T
        self.frame = ViaFrame("line", lower, upper, float(via_range))
        self.v_limit = np.asarray(self.robot.velocity_limits, dtype=float)
        self.v_max = float(speed_fraction) * self.v_limit
        self.acc = positive_per_joint("max_acceleration", max_acceleration, self.robot.n_joints).copy()
        self.max_obstacles = self.task.n_obstacles[1]
        self._info_keys = sequential_info_keys(duration_action=self.duration_action, return_log=self.return_log)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2 + int(self.duration_action),), np.float32)
        self.observation_space = planar_observation_space(self.robot, self.max_obstacles, extra=1)
        self.render_mode, self.render_size = render_mode, tuple(int(v) for v in render_size)
        self._world = SimWorld(self.robot, gui=render_mode == "human", sim_options={"control": control})
        self._scenario: Scenario | None = None
        self._last_path: NDArray[np.float64] | None = None

    # ----------------------------------------------------------------- reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        scenario = self._scenario = draw_planar_scenario(self.task, self.np_random, dict(options or {}))
        self._world.set_obstacles(scenario.obstacles)
        self._q, self._qd = scenario.start.copy(), np.zeros(2)
        self._measured = (self._q, self._qd)
        self._segments = 0
        self._last_path = None
        if self.render_mode == "human":
            self._world.sim.reset(self._q)
        return self._observe(), {"blocked": scenario.blocked, "n_obstacles": len(scenario.obstacles)}

    def _require_scenario(self) -> Scenario:
        if self._scenario is None:
            raise RuntimeError("call reset() before step(): there is no episode yet")
        return self._scenario

    def _observe(self) -> NDArray[np.float32]:
        s, task = self._require_scenario(), self.task
        s.line_clearance, s.line_fraction, s.line_escape = task.line_features(
            self._q, s.goal, s.extra["centers"], s.extra["radii"]
        )
        q, qd = self._measured
        return planar_observation(
            self.observation_space,
            self.robot,
            q,
            qd,
            s,
            self.max_obstacles,
            extra=(self._segments / self.max_segments,),
        )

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
        plan = _PLANNERS[self.planner](points, times, v0=self._qd, vf=0.0)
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
        # nothing executed: the arm stays where it is, at rest or moving; what only a motion defines is NaN
        info: dict[str, Any] = {
            "success": False,
            "collision": False,
            "reached_goal": False,
            "segment": self._segments + 1,
            "contact": "",
            "min_clearance": math.inf,
            "clearances": np.full(self.max_obstacles, math.inf),
            "penetration": math.nan,
            "duration": 0.0,
            "tracking_rms": 0.0,
            "final_error": float(np.linalg.norm(self._measured[0] - self._require_scenario().goal)),
            "via_error": math.nan,
            "joint_limit_violation": False,
            "acceleration_cost": math.nan,
            "jerk_cost": math.nan,
            "infeasible": False,
            "message": "",
            "invalid_action": checked.invalid,
            "invalid_reason": checked.reason or "",
            "via": np.full(2, np.nan),
        }
        if self.duration_action:
            info.update(minimum_duration=math.nan, duration_stretch=math.nan)
        if self.return_log:
            info["log"] = None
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
        log, keys = self._run(segment)
        outcome = outcome_from_log(log, keys, acc_ref=self.acc)
        goal = self._require_scenario().goal
        before = float(np.linalg.norm(goal - self._q))
        end = segment.position(segment.duration)
        self._q, self._qd = end, segment.velocity(segment.duration)
        self._measured = (np.array(log.q[-1]), np.array(log.qd[-1]))
        self._segments += 1
        reached = bool(final and float(np.linalg.norm(self._measured[0] - goal)) <= self.goal_tolerance)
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
            final_error=float(np.linalg.norm(self._measured[0] - goal)),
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

    def _run(self, segment):
        """Execute one segment from the current state: physics, or kinematic (analytic or PyBullet)."""
        return execute_planar(self, segment, reset=self._segments == 0)

    # ---------------------------------------------------------------- render
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: pass render_mode='rgb_array' or 'human' to the constructor"
            )
            return None
        if self._scenario is not None and not (self.physics and self._world.is_open):
            self._world.sim.reset(self._measured[0])
        if self.render_mode == "human":
            return None
        goal = None if self._scenario is None else self._scenario.goal
        return self._world.render(*self.render_size, path=self._last_path, goal=goal)

    def close(self) -> None:
        world = getattr(self, "_world", None)
        if world is not None:
            world.close()
