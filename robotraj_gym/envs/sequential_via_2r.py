"""``RoboTraj/SequentialVia2R-v0``: the ViaPoint2R task, one via point per step."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from ..planning import SERVO_PERIOD, Trajectory, cubic_via, quintic_via
from ..validation import choice, integer, positive
from ._common import (
    check_action,
    merge_weights,
    outcome_from_log,
    outcome_penalties,
    pad_slots,
    polynomial_durations,
    try_plan,
)
from ._planar_task import OBSTACLE_RADII
from ._via_actions import ViaFrame, duration_scale
from ._via_task import VIA_REWARD_WEIGHTS, Scenario
from ._world import SimWorld
from .via_point_2r import (
    COLLISION_CHECKS,
    ViaPoint2REnv,
    execute_planar,
    new_planar_scenario,
    planar_arm,
    planar_observation,
    planar_observation_space,
)

__all__ = ["SEQUENTIAL_REWARD_WEIGHTS", "SequentialVia2REnv"]

#: The via-point weights plus ``progress`` (per rad the commanded joints got closer to the goal).
SEQUENTIAL_REWARD_WEIGHTS = MappingProxyType({**VIA_REWARD_WEIGHTS, "progress": 0.2})

_PLANNERS = {"cubic_via": cubic_via, "quintic_via": quintic_via}


class SequentialVia2REnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """The ViaPoint2R task with one via point per step, re-planned from the current state.

    Episodes are drawn exactly as in :class:`ViaPoint2REnv` (same arm,
    obstacles, ``collision_share`` and options). Each step places one via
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
    2 (optional)  with ``duration_action=True``: segment timing scaled by 2**a.
    ============  ============================================================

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
    truncated after ``max_segments`` segments.

    **info**: as :class:`ViaPoint2REnv` for the segment, plus ``segment``
    (its number, from 1) and ``reached_goal``.

    **Arguments**: ``planner="cubic_via"``, ``max_step=0.8``,
    ``snap_radius=0.2`` (rad), ``max_segments=8``, ``via_range=0.5``,
    ``duration_action=False``, ``physics=True``,
    ``collision_check="analytic"``, ``n_obstacles=(1, 3)``,
    ``obstacle_radii``, ``collision_share=0.5``, ``speed_fraction=0.5``,
    ``max_acceleration=4.0``, ``goal_tolerance=0.05``,
    ``reward_weights=None``, ``control="position"``, ``return_log=False``,
    ``render_mode``, ``render_size=(320, 240)``.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    action_space: gym.spaces.Box[np.float32]
    observation_space: gym.spaces.Box[np.float32]

    def __init__(
        self,
        planner: str = "cubic_via",
        max_step: float = 0.8,
        snap_radius: float = 0.2,
        max_segments: int = 8,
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
        # Episodes come from the one-shot env's generator (its planner settings define "the straight move").
        self._episodes = ViaPoint2REnv(
            physics=False,
            n_obstacles=n_obstacles,
            obstacle_radii=obstacle_radii,
            collision_share=collision_share,
            speed_fraction=speed_fraction,
            max_acceleration=max_acceleration,
        )
        self.robot = planar_arm()
        self.planner = planner
        self.max_step, self.snap_radius, self.max_segments = float(max_step), float(snap_radius), int(max_segments)
        self.physics, self.collision_check = bool(physics), collision_check
        self.duration_action, self.return_log = bool(duration_action), bool(return_log)
        self.goal_tolerance = float(goal_tolerance)
        self.weights = merge_weights(SEQUENTIAL_REWARD_WEIGHTS, reward_weights)
        lower, upper = np.asarray(self.robot.joint_limits, dtype=float).T
        self.frame = ViaFrame("line", lower, upper, float(via_range))
        self.v_max, self.acc = self._episodes.v_max, self._episodes.acc
        self.max_obstacles = self._episodes.max_obstacles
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
        self._episodes._np_random = self.np_random  # one random stream for the episode
        scenario = self._scenario = new_planar_scenario(self._episodes, dict(options or {}))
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
        s, task = self._require_scenario(), self._episodes.task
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

    def _segment(self, via: np.ndarray, final: bool, scale: float) -> Trajectory:
        goal = self._require_scenario().goal
        points = np.vstack([self._q, goal]) if final else np.vstack([self._q, via, goal])
        durations = polynomial_durations(points, self.v_max, self.acc, self.planner) * scale
        # whole servo periods: a segment ending between two ticks would get a tick at rest appended
        durations = np.ceil(durations / SERVO_PERIOD - 1e-9) * SERVO_PERIOD
        times = np.concatenate([[0.0], np.cumsum(durations)])
        plan = _PLANNERS[self.planner](points, times, v0=self._qd, vf=0.0)
        if final:
            return plan
        # the first segment only: the next step re-plans from its end
        return Trajectory(plan.breakpoints[:2], plan.coefficients[:1])

    def step(self, action: NDArray[np.float32]) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        self._require_scenario()
        checked = check_action(action, self.action_space)
        info: dict[str, Any] = {
            "invalid_action": checked.invalid,
            "invalid_reason": checked.reason or "",
            "infeasible": False,
            "message": "",
        }
        info.update(success=False, collision=False, reached_goal=False, segment=self._segments + 1)
        terms = {"invalid": -self.weights["invalid"] * float(checked.invalid)}
        if checked.value is None:
            return self._finish(info, terms, terminated=True)
        scale = duration_scale(checked.value[-1]) if self.duration_action else 1.0
        via, final = self.via_point(checked.value)
        segment, message = try_plan(lambda: self._segment(via, final, scale))
        if segment is None:
            info.update(infeasible=True, message=message)
            terms["infeasible"] = -self.weights["infeasible"]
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
            duration=outcome.duration,
            tracking_rms=outcome.tracking_rms,
            final_error=float(np.linalg.norm(self._measured[0] - goal)),
            via_error=float(np.abs(end - via).max()),
            joint_limit_violation=outcome.limit_violation,
            via=via,
        )
        if self.return_log:
            info["log"] = log
        self._last_path = log.q
        return self._finish(info, terms, terminated=bool(final or outcome.collided))

    def _finish(self, info, terms, *, terminated: bool):
        info["reward_terms"] = terms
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
