"""``RoboTraj/ViaPointArm-v0``: via points around spheres and boxes for a 6-7 joint arm."""

from __future__ import annotations

from collections.abc import Sequence, Set
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from ..planning import Trajectory
from ..robots import ARMS
from ..sim import ExecutionLog
from ..sim.kinematic import execute_kinematic, link_positions, pose_contacts, resting_links
from ..validation import choice, count_range, in_range
from ._common import CLEARANCE_CAP, Outcome, outcome_from_log
from ._via_actions import ViaActions, ViaFrame
from ._via_task import Scenario, ViaPointTask
from ._world import Obstacle, SimWorld

__all__ = ["GOALS", "ViaPointArmEnv"]

GOALS = ("joints", "position")

#: Sphere radii and cube half sizes (m) the generator draws from (short grids: bodies are reused).
SPHERE_RADII = (0.06, 0.08, 0.1)
CUBE_HALF_SIZES = (0.05, 0.07)

_JOINT_MARGIN = 0.15  # start and goal stay this far (rad) inside the joint limits
_MOVE = (0.6, 1.4)  # joint-space distance (rad) between start and goal
_DECISION_MARGIN = 0.03  # the straight move penetrates (blocked) or clears (free) by this (m)
_DRAWS = 12  # episode draws before the conditions are given up
_WITNESS_TRIES = 4
# The action settings the straight move of every episode is checked with (the env's defaults), whatever the env's own.
_REFERENCE_N_VIAS = 2
_REFERENCE_SPEED_FRACTION = 0.5
_REFERENCE_ACCELERATION = 4.0  # rad/s^2
_OBSTACLE_FEATURES = 9  # kind, x, y, z, size x, y, z, present, line clearance


class ViaPointArmEnv(ViaPointTask):
    """Choose via points that take a URDF arm from start to goal around spheres and boxes.

    The :class:`ViaPoint2REnv` task in 3-D: ``robot="kuka_iiwa"`` (default,
    7 joints), ``"panda"`` (7 arm joints, fingers held) or ``"xarm6"`` (6
    joints), 1-3 obstacles (spheres and axis-aligned cubes), and a goal given
    as a joint configuration (``goal="joints"``) or as a tool position
    (``goal="position"``: the planner ends at the inverse-kinematics solution
    found from the start; success is the tool within ``position_tolerance``).
    One action is one whole trajectory, then the episode ends.

    **Action space**: ``Box(-1, 1, (n_vias * n + duration_action,), float32)``,
    ``n`` the arm's joints; via point k is entries ``k n .. k n + n - 1``,
    in the frames of :class:`ViaPoint2REnv` (``via_frame="line"`` default).

    **Observation space**: ``Box(float32, (2n + g + 6 + 9 * max_obstacles,))``
    with ``g = n`` (joint goal) or 3 (position goal), values clipped into
    the bounds:

    ====================  ====================================================
    entries               observation
    ====================  ====================================================
    q (n), qd (n)         joint positions (rad; start, or after the step the
                          final state) and velocities (rad/s)
    goal (g)              goal joints (rad) or goal tool position (m)
    tool (3), target (3)  tool position now and at the goal (m, world)
    slot i (9 each)       kind (0 sphere, 1 box), centre x, y, z (m), size
                          (half extents; a sphere's radius thrice), present,
                          the straight move's smallest clearance (m, capped)
    ====================  ====================================================

    **Reward**, **info**, **episode end**: as :class:`ViaPoint2REnv` (same
    default weights; ``final_error`` is the tool distance in m for
    ``goal="position"``). Contacts of links other than those resting on the
    floor at home count as collisions (self and floor too).

    **Starting state**: start and goal within ``home +- 0.6`` rad (0.15 rad
    inside the limits, 0.6-1.4 rad apart, free of self and floor contact);
    with probability ``collision_share`` one obstacle sits on a link at a
    random instant of the straight move (so it collides, by at least 3 cm),
    the others beside the moving links, 3 cm clear of the straight move.
    Checked kinematically in PyBullet (every tick), with the straight move of
    fixed reference settings (this env's defaults: 2 via points, ``lspb_via``,
    half the speed limits, 4 rad/s^2), so the episode drawn for a seed
    depends on the seed, the robot, ``goal``, ``n_obstacles`` and
    ``collision_share`` only, not on the action settings. A detour is looked
    for in the env's own action space (four random common offsets of the via
    points, all four always drawn, so the random stream does not depend on
    which one works) and kept in ``env.unwrapped.scenario.witness`` when
    found, but unlike the 2R task an episode is not guaranteed to have one.
    ``options``: ``"start"``,
    ``"goal"`` (rad), ``"obstacles"`` (list of ``{"kind": "sphere",
    "position": (x, y, z), "radius": r}`` or ``{"kind": "box", "position":
    ..., "half_extents": ...}``), ``"blocked"`` (bool).

    **Arguments**: ``robot="kuka_iiwa"``, ``goal="joints"``, ``n_vias=2``,
    ``planner="lspb_via"``, ``via_frame="line"``, ``via_range=0.5``,
    ``duration_action=False``, ``physics=True``, ``n_obstacles=(1, 3)``,
    ``collision_share=0.5``, ``speed_fraction=0.5`` (of the URDF speeds,
    at most 2 rad/s), ``max_acceleration=4.0``, ``goal_tolerance=0.05``
    (rad), ``position_tolerance=0.02`` (m), ``reward_weights=None``,
    ``control="position"``, ``return_log=False``, ``render_mode``,
    ``render_size=(320, 240)``.

    **Version History**

    * v0, issue K: as :class:`ViaPoint2REnv`'s (episodes independent of the
      action settings, the duration entry on ``[T_min, 3 T_min]``, the same
      ``info`` keys on every step, ``max_episode_steps=1`` in the spec); the
      witness search always draws its four directions.
    """

    def __init__(
        self,
        robot: str = "kuka_iiwa",
        goal: str = "joints",
        n_vias: int = 2,
        planner: str = "lspb_via",
        via_frame: str = "line",
        via_range: float = 0.5,
        duration_action: bool = False,
        physics: bool = True,
        n_obstacles=(1, 3),
        collision_share: float = 0.5,
        speed_fraction: float = 0.5,
        max_acceleration=4.0,
        goal_tolerance: float = 0.05,
        position_tolerance: float = 0.02,
        reward_weights=None,
        control: str = "position",
        return_log: bool = False,
        render_mode: str | None = None,
        render_size=(320, 240),
    ):
        choice("robot", robot, ARMS)
        choice("goal", goal, GOALS)
        lo, hi = count_range("n_obstacles", n_obstacles, 1, 3)
        collision_share = in_range("collision_share", collision_share, 0.0, 1.0)
        self._world = SimWorld(robot, gui=render_mode == "human", sim_options={"control": control})
        model = self._world.sim.robot
        self._setup_via_task(
            _SpeedCapped(model),
            n_vias=n_vias,
            planner=planner,
            via_frame=via_frame,
            via_range=via_range,
            duration_action=duration_action,
            speed_fraction=speed_fraction,
            max_acceleration=max_acceleration,
            reward_weights=reward_weights,
            goal_tolerance=goal_tolerance,
            return_log=return_log,
            render_mode=render_mode,
            render_size=render_size,
        )
        self.arm_name, self.goal_kind = robot, goal
        self.model = model
        self.physics = bool(physics)
        self.n_obstacles = (lo, hi)
        self.max_obstacles = hi
        self.collision_share = float(collision_share)
        self.position_tolerance = float(position_tolerance)
        self._resting = resting_links(self._world.sim)
        self.observation_space = self._observation_space()
        v_limit = np.asarray(self.robot.velocity_limits, dtype=float)
        #: The fixed settings the straight move is classified with (the env's defaults; the frame does not matter).
        self.reference = ViaActions(
            ViaFrame("line", self.frame.lower, self.frame.upper, 0.5),
            _REFERENCE_N_VIAS,
            "lspb_via",
            _REFERENCE_SPEED_FRACTION * v_limit,
            v_limit,
            np.full(v_limit.size, _REFERENCE_ACCELERATION),
        )

    @property
    def scenario(self) -> Scenario | None:
        """This episode's task (start, goal, obstacles, witness)."""
        return self._scenario

    # ------------------------------------------------------------ observation
    def _observation_space(self) -> gym.spaces.Box[np.float32]:
        n = self.model.n_joints
        lo, hi = self.frame.lower, self.frame.upper
        speed = 2.0 * np.asarray(self.model.velocity_limits, dtype=float)
        reach = float(self.model.reach) + 0.5
        goal_lo, goal_hi = (lo, hi) if self.goal_kind == "joints" else (np.full(3, -reach), np.full(3, reach))
        slot_lo = [0.0, -reach, -reach, -reach, 0.0, 0.0, 0.0, 0.0, -1.0]
        slot_hi = [1.0, reach, reach, reach, 0.5, 0.5, 0.5, 1.0, CLEARANCE_CAP]
        low = np.concatenate([lo, -speed, goal_lo, np.full(6, -reach), slot_lo * self.n_obstacles[1]])
        high = np.concatenate([hi, speed, goal_hi, np.full(6, reach), slot_hi * self.n_obstacles[1]])
        assert low.size == 2 * n + goal_lo.size + 6 + _OBSTACLE_FEATURES * self.n_obstacles[1]
        return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def _tool(self, q) -> np.ndarray:
        return np.asarray(self.model.fk(q))[:3, 3]

    def _observe(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float32]:
        s = self._require_scenario()
        slots = np.zeros((self.n_obstacles[1], _OBSTACLE_FEATURES))
        for i, ob in enumerate(s.obstacles):
            size = np.repeat(ob.size[0], 3) if ob.kind == "sphere" else np.asarray(ob.size)
            slots[i] = [float(ob.kind == "box"), *ob.position, *size, 1.0, min(s.line_clearance[i], CLEARANCE_CAP)]
        goal = s.goal if self.goal_kind == "joints" else s.extra["target"]
        parts = [q, qd, goal, self._tool(q), s.extra["target"], slots.reshape(-1)]
        obs = np.concatenate(parts).astype(np.float32)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    def _goal_error(self, q: np.ndarray) -> float:
        if self.goal_kind == "joints":
            return super()._goal_error(q)
        return float(np.linalg.norm(self._tool(q) - self._require_scenario().extra["target"]))

    def _outcome_info(self, outcome: Outcome, trajectory: Trajectory, vias: np.ndarray) -> dict[str, Any]:
        info = super()._outcome_info(outcome, trajectory, vias)
        if self.goal_kind == "position":
            info["success"] = bool(not outcome.collided and info["final_error"] <= self.position_tolerance)
        return info

    # --------------------------------------------------------------- execute
    def _execute(self, trajectory: Trajectory) -> tuple[ExecutionLog, Sequence[int], Set[str]]:
        sim = self._world.sim
        log = sim.execute(trajectory) if self.physics else execute_kinematic(sim, trajectory)
        return log, self._world.obstacle_ids(), self._resting

    # ------------------------------------------------------------- scenarios
    def _new_scenario(self, options: dict[str, Any]) -> Scenario:
        rng = self.np_random
        given = options.get("obstacles")
        wanted = options.get("blocked")
        blocked = bool(rng.random() < self.collision_share) if wanted is None else bool(wanted)
        scenario = None
        for _ in range(_DRAWS):
            start, goal = self._endpoints(rng, options)
            obstacles = (
                _given_obstacles(given) if given is not None else self._draw_obstacles(rng, start, goal, blocked)
            )
            scenario = self._classified(start, goal, obstacles)
            if given is not None or (
                scenario is not None and scenario.blocked == blocked and scenario.extra["decided"]
            ):
                break
        if scenario is None:  # every draw had an unusable endpoint: the last one, obstacles as drawn
            scenario = self._classified(start, goal, obstacles, force=True)
            if scenario is None:
                raise RuntimeError("internal error: _classified(force=True) gave no scenario")
        if scenario.blocked:
            scenario.witness = self._witness(rng, scenario)
        return scenario

    def _endpoints(self, rng, options) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.frame.lower + _JOINT_MARGIN, self.frame.upper - _JOINT_MARGIN
        home = np.clip(np.asarray(self.model.home, dtype=float), lo, hi)
        start = options.get("start")
        goal = options.get("goal")
        start = (
            np.clip(home + rng.uniform(-0.6, 0.6, home.size), lo, hi)
            if start is None
            else np.asarray(start, dtype=float)
        )
        if goal is None:
            for _ in range(20):
                goal = np.clip(home + rng.uniform(-0.6, 0.6, home.size), lo, hi)
                if _MOVE[0] <= np.linalg.norm(goal - start) <= _MOVE[1]:
                    break
        return start, np.asarray(goal, dtype=float)

    def _draw_obstacles(self, rng, start, goal, blocked: bool) -> list[Obstacle]:
        m = int(rng.integers(self.n_obstacles[0], self.n_obstacles[1] + 1))
        blocker = int(rng.integers(m)) if blocked else -1
        obstacles = []
        for i in range(m):
            q = start + rng.uniform(0.25, 0.75) * (goal - start)
            links = link_positions(self._world.sim, q)
            point = links[rng.integers(max(2, len(links) // 3), len(links))]
            is_box = rng.random() < 0.5
            size = float(rng.choice(CUBE_HALF_SIZES if is_box else SPHERE_RADII))
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            gap = rng.uniform(0.0, 0.5) * size if i == blocker else size + rng.uniform(0.08, 0.3)
            center = point + gap * direction
            center[2] = max(center[2], size + 0.02)  # above the floor
            obstacles.append(
                Obstacle("box", tuple(center), (size,) * 3) if is_box else Obstacle("sphere", tuple(center), (size,))
            )
        return obstacles

    def _classified(self, start, goal, obstacles, force: bool = False) -> Scenario | None:
        """The scenario with its straight move checked (None when an endpoint touches something)."""
        self._world.set_obstacles(obstacles)
        sim = self._world.sim
        if not force and any(
            kind != "ground" or link not in self._resting for q in (start, goal) for kind, link in pose_contacts(sim, q)
        ):
            return None
        target = self._tool(goal)
        end = self._goal_configuration(start, goal) if self.goal_kind == "position" else goal
        scenario = Scenario(start=start, goal=end, obstacles=obstacles, blocked=None, extra={"target": target})
        self._scenario = scenario
        trajectory = self.reference.plan(self.reference.straight(start, end), start, end).trajectory
        keys = self._world.obstacle_ids()
        if trajectory is None:
            scenario.line_clearance, scenario.blocked, scenario.extra["decided"] = np.zeros(len(keys)), False, False
            return scenario
        log = execute_kinematic(sim, trajectory)
        outcome = outcome_from_log(log, keys, acc_ref=self.acc, grounded_links=self._resting)
        clear = outcome.clearances
        scenario.line_clearance = clear
        scenario.line_fraction = np.array([log.clearance_time.get(k, 0.0) / max(log.duration, 1e-9) for k in keys])
        scenario.blocked = bool((clear < 0).any())
        # a clean decision: every obstacle penetrated or cleared by the margin, and nothing else touched
        clean = bool(np.all((clear <= -_DECISION_MARGIN) | (clear >= _DECISION_MARGIN)))
        scenario.extra["decided"] = clean and outcome.collided == scenario.blocked
        return scenario

    def _goal_configuration(self, start, goal) -> np.ndarray:
        """Where IK from the start lands for the goal's tool pose (the goal itself if IK fails)."""
        try:
            return np.asarray(self.model.ik_endpoint(self.model.fk(goal), q_seed=start), dtype=float)
        except (ValueError, RuntimeError):
            return goal

    def _witness(self, rng, scenario) -> np.ndarray | None:
        # every direction is drawn before any is tried: the random stream does not depend on which one works
        directions = rng.normal(size=(_WITNESS_TRIES, self.robot.n_joints))
        base = self.actions.straight_vias(scenario.start, scenario.goal)
        for direction in directions:
            offset = 0.5 * self.frame.via_range * self.frame.half_range * direction / np.linalg.norm(direction)
            action = self.encode(base + offset, scenario.start, scenario.goal)
            trajectory = self.plan(action, scenario.start, scenario.goal).trajectory
            if trajectory is None:
                continue
            log = execute_kinematic(self._world.sim, trajectory)
            if not outcome_from_log(
                log, self._world.obstacle_ids(), acc_ref=self.acc, grounded_links=self._resting
            ).collided:
                return action
        return None


class _SpeedCapped:
    """The arm model with its URDF speed capped at 2 rad/s for timing (the iiwa's URDF says 10)."""

    def __init__(self, model):
        self._model = model
        self.velocity_limits = np.minimum(np.asarray(model.velocity_limits, dtype=float), 2.0)

    def __getattr__(self, name):
        return getattr(self._model, name)


def _given_obstacles(given) -> list[Obstacle]:
    obstacles = []
    for spec in given:
        kind = spec.get("kind", "sphere")
        position = tuple(float(v) for v in spec["position"])
        if choice("an obstacle's kind", kind, ("sphere", "box")) == "sphere":
            obstacles.append(Obstacle("sphere", position, (float(spec["radius"]),)))
        else:
            obstacles.append(Obstacle("box", position, tuple(float(v) for v in spec["half_extents"])))
    return obstacles
