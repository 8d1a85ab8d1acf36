"""The task of ``ViaPointArm-v0``: episodes of a URDF arm among spheres and boxes, drawn and classified.

How an episode is drawn (the env's docstring says what it means for a user):

1. Start and goal within ``home +- 0.6`` rad per joint (0.15 rad inside the
   limits), 0.6 to 1.4 rad apart; neither touching an obstacle, the floor
   (links resting on it at home excepted) or the arm itself.
2. With probability ``collision_share`` the episode is *blocked*: one
   obstacle sits on a link at a random instant of the straight move; the
   others (and all of a free episode's) beside the moving links.
3. The straight move of the fixed reference settings (2 via points,
   ``lspb_via``, half the speed limits, 4 rad/s^2) is checked tick by tick
   with the capsule bounds of :mod:`._arm_geometry` (PyBullet only where
   they cannot decide); the draw is kept when it is decided by the margin
   (blocked: it penetrates by 3 cm, free: it clears everything by 3 cm).
   After twelve draws the last one is kept, classified by PyBullet's own
   kinematic run.

The episode depends on the seed and the world settings (robot, goal kind,
obstacle counts, ``collision_share``), never on the action settings. A
witness (a detour of the env's own action space that clears everything) is
looked for after the draw, with the env's action settings.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..planning import SERVO_PERIOD, Trajectory
from ..robots.capsules import Obstacles, arm_capsules
from ..sim import setpoints
from ..sim.kinematic import execute_kinematic, pose_contacts, resting_links
from ..validation import choice
from ._arm_geometry import ArmGeometry
from ._common import CLEARANCE_CAP, outcome_from_log
from ._task import Scenario, Task
from ._via_actions import ViaActions, ViaFrame
from ._world import Obstacle, SimWorld

__all__ = ["GOALS", "ArmTask", "SpeedCapped"]

GOALS = ("joints", "position")

#: Sphere radii and cube half sizes (m) the generator draws from (short grids: bodies are reused).
SPHERE_RADII = (0.06, 0.08, 0.1)
CUBE_HALF_SIZES = (0.05, 0.07)

_JOINT_MARGIN = 0.15  # start and goal stay this far (rad) inside the joint limits
_MOVE = (0.6, 1.4)  # joint-space distance (rad) between start and goal
_DECISION_MARGIN = 0.03  # the straight move penetrates (blocked) or clears (free) by this (m)
_DRAWS = 12  # episode draws before the conditions are given up
_WITNESS_TRIES = 4
_CANDIDATES = 32  # candidate places drawn at once for an obstacle beside the move
_BLOCKER_CANDIDATES = 128  # ... and for a blocker (most touch the arm at an end)
_CHUNK, _CHUNK_BLOCKER = 8, 128  # candidates checked at a time
_SWEEP_STEP = 0.03  # (m) of capsule travel between the ticks a candidate is checked at
# The action settings the straight move of every episode is checked with (the env's defaults), whatever the env's own.
_REFERENCE_N_VIAS = 2
_REFERENCE_SPEED_FRACTION = 0.5
_REFERENCE_ACCELERATION = 4.0  # rad/s^2
_OBSTACLE_FEATURES = 9  # kind, x, y, z, size x, y, z, present, line clearance


class ArmTask(Task):
    """Draws, classifies and observes the episodes of one URDF arm in ``world`` (see the module docstring)."""

    def __init__(
        self,
        world: SimWorld,
        *,
        goal_kind: str,
        n_obstacles: tuple[int, int],
        collision_share: float,
        goal_tolerance: float,
        position_tolerance: float,
    ):
        self.world = world
        self.model = world.raw_sim.robot
        self.robot = SpeedCapped(self.model)
        self.goal_kind = choice("goal", goal_kind, GOALS)
        self.n_obstacles, self.max_obstacles = n_obstacles, n_obstacles[1]
        self.collision_share = float(collision_share)
        self.goal_tolerance, self.position_tolerance = float(goal_tolerance), float(position_tolerance)
        self.lower, self.upper = np.asarray(self.model.joint_limits, dtype=float).T
        self.resting = resting_links(world.raw_sim)
        #: The capsule checks (plain numpy; the simulator is passed to them).
        self.geometry = ArmGeometry(arm_capsules(self.model), world.raw_sim, self.resting)
        model = self.geometry.model
        links = model.capsule_link_index
        # a blocker sits on a capsule that moves, from the second third of the links on, with room inside
        blockers = np.flatnonzero(
            model.moving & (links >= max(1, (links.max() + 1) // 3)) & (model.inner_radius > 0.01)
        )
        self._blocker_capsules = blockers if blockers.size else np.flatnonzero(model.moving)
        # a blocker on the outer half of the links: they move farthest, so it is clear of both ends more often
        distal = blockers[links[blockers] >= (links.max() + 1) // 2]
        self._distal_capsules = distal if distal.size else self._blocker_capsules
        v_limit = np.asarray(self.robot.velocity_limits, dtype=float)
        #: The fixed settings the straight move is classified with (the env's defaults; the frame does not matter).
        self.reference = ViaActions(
            ViaFrame("line", self.lower, self.upper, 0.5),
            _REFERENCE_N_VIAS,
            "lspb_via",
            _REFERENCE_SPEED_FRACTION * v_limit,
            v_limit,
            np.full(v_limit.size, _REFERENCE_ACCELERATION),
        )

    # ------------------------------------------------------------ observation
    @cached_property
    def observation_space(self) -> gym.spaces.Box[np.float32]:  # type: ignore[override]  # fixed by the settings
        n = self.model.n_joints
        lo, hi = self.lower, self.upper
        speed = 2.0 * np.asarray(self.model.velocity_limits, dtype=float)
        reach = float(self.model.reach) + 0.5
        goal_lo, goal_hi = (lo, hi) if self.goal_kind == "joints" else (np.full(3, -reach), np.full(3, reach))
        slot_lo = [0.0, -reach, -reach, -reach, 0.0, 0.0, 0.0, 0.0, -1.0]
        slot_hi = [1.0, reach, reach, reach, 0.5, 0.5, 0.5, 1.0, CLEARANCE_CAP]
        low = np.concatenate([lo, -speed, goal_lo, np.full(6, -reach), slot_lo * self.max_obstacles])
        high = np.concatenate([hi, speed, goal_hi, np.full(6, reach), slot_hi * self.max_obstacles])
        assert low.size == 2 * n + goal_lo.size + 6 + _OBSTACLE_FEATURES * self.max_obstacles
        return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)

    def _tool(self, q) -> np.ndarray:
        return np.asarray(self.model.fk(q))[:3, 3]

    def observe(
        self, scenario: Scenario, q: NDArray[np.float64], qd: NDArray[np.float64], extra: ArrayLike = ()
    ) -> NDArray[np.float32]:
        slots = np.zeros((self.max_obstacles, _OBSTACLE_FEATURES))
        for i, ob in enumerate(scenario.obstacles):
            size = np.repeat(ob.size[0], 3) if ob.kind == "sphere" else np.asarray(ob.size)
            clear = min(scenario.line_clearance[i], CLEARANCE_CAP)
            slots[i] = [float(ob.kind == "box"), *ob.position, *size, 1.0, clear]
        goal = scenario.goal if self.goal_kind == "joints" else scenario.extra["target"]
        parts = [q, qd, goal, self._tool(q), scenario.extra["target"], slots.reshape(-1), np.asarray(extra, float)]
        space = self.observation_space
        return np.clip(np.concatenate(parts).astype(np.float32), space.low, space.high)

    def goal_error(self, scenario: Scenario, q: NDArray[np.float64]) -> float:
        """Joint-space distance (rad) for a joint goal, the tool's distance to the target (m) for a position goal."""
        if self.goal_kind == "joints":
            return super().goal_error(scenario, q)
        return float(np.linalg.norm(self._tool(q) - scenario.extra["target"]))

    def reaches_goal(self, error: float) -> bool:
        """Within ``goal_tolerance`` (rad) of a joint goal, or ``position_tolerance`` (m) of a position goal."""
        return error <= (self.goal_tolerance if self.goal_kind == "joints" else self.position_tolerance)

    # --------------------------------------------------------------- geometry
    def sim_of(self, obstacles: list[Obstacle]) -> Callable[[bool], Any]:
        """What the capsule checks call for PyBullet: ``(sim, obstacle ids)`` with ``obstacles`` placed, or the bare sim."""

        def sim(with_obstacles: bool):
            if with_obstacles:
                self.world.set_obstacles(obstacles)
                return self.world.sim, self.world.obstacle_ids()
            return self.world.raw_sim

        return sim

    @staticmethod
    def shapes(scenario: Scenario) -> Obstacles:
        """The scenario's obstacles for the capsule checks (made once per scenario)."""
        shapes = scenario.extra.get("shapes")
        if shapes is None:
            shapes = scenario.extra["shapes"] = Obstacles.from_shapes(scenario.obstacles)
        return shapes

    # ------------------------------------------------------------- scenarios
    def new_scenario(self, rng: np.random.Generator, options: Mapping[str, Any]) -> Scenario:
        given = options.get("obstacles")
        wanted = options.get("blocked")
        blocked = bool(rng.random() < self.collision_share) if wanted is None else bool(wanted)
        scenario = None
        for attempt in range(_DRAWS):
            start, goal = self._endpoints(rng, options)
            if given is None and attempt < _DRAWS - 1 and self._arm_touches(start, goal):
                continue  # the arm alone touches itself or the floor at an end: no obstacles drawn
            draft = self._new_draw(start, goal, [])
            q = self._reference_ticks(start, draft.goal)
            # the capsules along the reference move, placed once: the obstacle draw and the classification index them
            poses = None if q is None else self.geometry.model.all_ends(q)
            if given is not None:
                obstacles = _given_obstacles(given)
            else:
                obstacles, placed = self._draw_obstacles(
                    rng, start, draft.goal, q, blocked, keep=attempt == _DRAWS - 1, poses=poses
                )
                if not placed and attempt < _DRAWS - 1:
                    continue  # the capsules would not decide it: drawn again
            scenario = self._classified(start, goal, obstacles, draft=draft, q=q, poses=poses)
            if given is not None or (
                scenario is not None and scenario.blocked == blocked and scenario.extra["decided"]
            ):
                break
        else:
            scenario = None
        if scenario is None or not scenario.extra["decided"]:
            # no draw decided: the last one, obstacles as drawn, classified by PyBullet itself
            scenario = self._classified_pybullet(start, goal, obstacles)
        return scenario

    def _arm_touches(self, start, goal) -> bool:
        """Self or floor contact at an end (PyBullet, the arm alone: obstacle contacts are ignored)."""
        sim = self.world.raw_sim  # its obstacles may be another episode's
        return any(
            kind == "self" or (kind == "ground" and link not in self.resting)
            for q in (start, goal)
            for kind, link in pose_contacts(sim, q)
        )

    def _reference_ticks(self, start, end) -> np.ndarray | None:
        """The servo ticks ``(N, n)`` of the reference straight move, or None when it cannot be planned."""
        trajectory = self._reference_trajectory(start, end)
        return None if trajectory is None else setpoints(trajectory, SERVO_PERIOD, self.robot.n_joints).q

    def _endpoints(self, rng, options: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.lower + _JOINT_MARGIN, self.upper - _JOINT_MARGIN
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

    def _draw_obstacles(
        self, rng, start, goal, q: np.ndarray | None, blocked: bool, *, keep: bool = True, poses=None
    ) -> tuple[list[Obstacle], bool]:
        """The episode's obstacles, placed so that the capsules decide the reference move ``q`` by the margin.

        Each obstacle is chosen among a batch of candidates drawn at once
        (:data:`_CANDIDATES`, a blocker :data:`_BLOCKER_CANDIDATES`), each at
        a random instant (25-75 % of the move; a blocker 40-60 %, on the
        outer half of the links) by a random point of a moving capsule's
        axis: a blocker within the inner capsule's reach by the margin (so
        PyBullet's mesh is penetrated that deep), every other obstacle 2-25
        cm beyond the outer capsule and the margin. The first candidate
        that passes is taken: a blocker penetrated by the margin and clear
        of the outer capsules at both ends, another cleared by the margin
        by the outer capsules over the whole move (a travel bound between
        sampled ticks). The random stream drawn is the same whatever passes.
        Returns the obstacles and whether every one passed; unless ``keep``
        (the draw is kept even so), the obstacles after the first that fails
        are not placed (the draw is given up). ``poses``: the capsule segment
        ends at every tick of ``q`` (``ArmCapsules.all_ends``), made here when not given.
        """
        if q is not None and poses is None:
            poses = self.geometry.model.all_ends(q)
        m = int(rng.integers(self.n_obstacles[0], self.n_obstacles[1] + 1))
        blocker = int(rng.integers(m)) if blocked else -1
        sweep: list = []  # made when an obstacle beside the move is first checked
        obstacles: list[Obstacle] = []
        every = True
        for i in range(m):
            # after one fails the draw is given up: the others only draw their share of the random stream
            ob, placed = self._place(rng, start, goal, q, sweep, i == blocker, check=every or keep, poses=poses)
            obstacles.append(ob)
            every = every and placed
        return obstacles, every

    def _sweep(self, q: np.ndarray, poses) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Outer segment ends ``(3, E, K)`` at ticks of ``q`` about ``_SWEEP_STEP`` of travel apart, and the travel
        ``(E - 1, K)`` of each capsule between them (``poses``: the segment ends at every tick)."""
        model = self.geometry.model
        cum = np.concatenate(
            [np.zeros((1, model.n_capsules)), np.cumsum(np.abs(np.diff(q, axis=0)) @ model.lever_arms, 0)]
        )
        level = np.floor(cum.max(axis=1) / _SWEEP_STEP)
        ticks = np.flatnonzero(np.r_[True, level[1:] != level[:-1]])
        ticks = np.unique(np.r_[ticks, len(q) - 1])
        return poses[0][:, ticks], poses[1][:, ticks], np.diff(cum[ticks], axis=0)

    def _place(
        self, rng, start, goal, q, sweep: list, blocker: bool, *, check: bool = True, poses=None
    ) -> tuple[Obstacle, bool]:
        """One obstacle: the first of a batch of candidates that passes (see :meth:`_draw_obstacles`).

        ``sweep``: a list holding :meth:`_sweep` of ``q`` once made (made here
        when first needed). ``check`` False draws the candidates (the same
        share of the random stream) and returns the first, not passed.
        """
        model = self.geometry.model
        count = _BLOCKER_CANDIDATES if blocker else _CANDIDATES
        u = rng.uniform(0.4, 0.6, count) if blocker else rng.uniform(0.25, 0.75, count)
        is_box = rng.random(count) < 0.5
        size = np.where(is_box, rng.choice(CUBE_HALF_SIZES, count), rng.choice(SPHERE_RADII, count)).astype(float)
        direction = rng.normal(size=(count, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        k = rng.choice(self._distal_capsules if blocker else self._blocker_capsules, count)
        along = rng.uniform(size=count)
        spread = rng.uniform(size=count)
        if not check:
            return _obstacle(bool(is_box[0]), np.zeros(3), float(size[0])), False
        # the capsules (segment ends, coordinate first) at the candidates' instants and at both ends of the move
        if q is None:  # no reference ticks: on the straight line (the candidate is not checked)
            pa, pb = (np.moveaxis(e, -1, 0) for e in model.segments(start + u[:, None] * (goal - start), inner=blocker))
            tick = np.arange(count)
            inner_ends = [np.moveaxis(e, -1, 0) for e in model.segments(np.stack([start, goal]), inner=True)]
        else:  # indexed from the segment ends of every tick
            pa, pb = poses[2:] if blocker else poses[:2]
            tick = np.round(u * (len(q) - 1)).astype(int)
            inner_ends = [poses[2][:, [0, -1]], poses[3][:, [0, -1]]]
        point = (pa[:, tick, k] + along * (pb[:, tick, k] - pa[:, tick, k])).T  # (C, 3)
        if blocker:
            # the blocker goes on the side of the capsule away from where the same point is at both ends
            ea, eb = inner_ends[0][:, :, k], inner_ends[1][:, :, k]  # (3, 2, C)
            ends_point = (ea + along * (eb - ea)).transpose(1, 2, 0)  # (2, C, 3)
            away = point - ends_point.mean(axis=0)
            direction *= np.where((direction * away).sum(axis=1) < 0.0, -1.0, 1.0)[:, None]
            reach = size + model.inner_radius[k] - _DECISION_MARGIN - 0.005
            gap = spread * np.maximum(reach, 0.0)
        else:
            gap = size + model.outer_radius[k] + _DECISION_MARGIN + 0.02 + 0.23 * spread
        center = point + gap[:, None] * direction
        center[:, 2] = np.maximum(center[:, 2], size + 0.02)  # above the floor
        passed = np.zeros(count, dtype=bool)
        if q is None:
            return _obstacle(bool(is_box[0]), center[0], float(size[0])), False
        # spheres and axis-aligned cubes: a size in every column, identity rotations
        candidates = Obstacles(is_box, center, np.repeat(size[:, None], 3, axis=1), np.tile(np.eye(3), (count, 1, 1)))
        if blocker:
            # a box holds the ball of its half size: the inner capsule reaches that deep into either
            inside = np.linalg.norm(center - point, axis=1) - size - model.inner_radius[k] <= -_DECISION_MARGIN
            todo = np.flatnonzero(inside)
            if todo.size:  # only these can pass: the outer capsules at both ends are checked for them alone
                end_a, end_b = poses[0][:, [0, -1]], poses[1][:, [0, -1]]
                ends = model.clearance_bound_ends(end_a, end_b, candidates.subset(todo), 0.0)  # (2, K, C)
                passed[todo] = ends.min(axis=(0, 1)) > 0.0
        if not sweep and not blocker:
            sweep.append(self._sweep(q, poses))
        for lo in range(0, 0 if blocker else count, _CHUNK):  # in chunks, up to the first that passes
            part = slice(lo, lo + _CHUNK)
            oa, ob, travel = sweep[0]
            chunk = candidates.subset(np.arange(count)[part])
            values = model.clearance_bound_ends(oa, ob, chunk, _DECISION_MARGIN + float(travel.max(initial=0.0)))
            bound = (values[:-1] + values[1:] - travel[:, :, None]) / 2.0
            low = np.minimum(values.min(axis=(0, 1)), bound.min(axis=(0, 1), initial=np.inf))
            passed[part] = low >= _DECISION_MARGIN
            if passed[part].any():
                break
        c = int(np.argmax(passed)) if passed.any() else 0
        return _obstacle(bool(is_box[c]), center[c], float(size[c])), bool(passed[c])

    def _reference_trajectory(self, start, end) -> Trajectory | None:
        return self.reference.plan(self.reference.straight(start, end), start, end).trajectory

    def _new_draw(self, start, goal, obstacles) -> Scenario:
        target = self._tool(goal)
        end = self._goal_configuration(start, goal) if self.goal_kind == "position" else goal
        return Scenario(start=start, goal=end, obstacles=obstacles, blocked=None, extra={"target": target})

    def _classified(
        self, start, goal, obstacles, *, draft: Scenario | None = None, q=None, poses=None
    ) -> Scenario | None:
        """The scenario with its straight move checked by the capsules (None when an end touches an obstacle).

        PyBullet is asked only for the arm's own contacts where the capsules
        cannot rule them out. A draw the capsules cannot decide by the
        margin has ``extra["decided"]`` False (given up, or classified by
        PyBullet when it is the last).
        """
        shapes = Obstacles.from_shapes(obstacles)
        if not self.geometry.endpoints_clear(np.stack([start, goal]), shapes):
            return None
        scenario = self._new_draw(start, goal, obstacles) if draft is None else draft
        scenario.obstacles = obstacles
        scenario.extra["shapes"] = shapes
        if q is None:
            q, poses = self._reference_ticks(start, scenario.goal), None
        if q is None:
            scenario.line_clearance, scenario.blocked, scenario.extra["decided"] = (
                np.zeros(len(obstacles)),
                False,
                False,
            )
            return scenario
        verdict = self.geometry.classify(
            q, shapes, self.sim_of(obstacles), _DECISION_MARGIN, ends=None if poses is None else poses[:2]
        )
        scenario.line_clearance = np.minimum(verdict.clearance, CLEARANCE_CAP)
        scenario.line_fraction = verdict.tick / max(len(q) - 1, 1)
        scenario.blocked = verdict.state == "blocked"
        scenario.extra["decided"] = verdict.state in ("blocked", "free")
        return scenario

    def classified_pybullet(self, scenario: Scenario) -> Scenario:
        """A new scenario of ``scenario``'s start, goal and obstacles, classified by PyBullet's kinematic run alone."""
        return self._classified_pybullet(scenario.start, scenario.goal, scenario.obstacles)

    def _classified_pybullet(self, start, goal, obstacles, scenario: Scenario | None = None) -> Scenario:
        """The scenario with its straight move run kinematically in PyBullet (every tick checked), as before."""
        if scenario is None:
            scenario = self._new_draw(start, goal, obstacles)
        self.world.set_obstacles(obstacles)
        sim = self.world.sim
        trajectory = self._reference_trajectory(start, scenario.goal)
        keys = self.world.obstacle_ids()
        if trajectory is None:
            scenario.line_clearance, scenario.blocked, scenario.extra["decided"] = np.zeros(len(keys)), False, False
            return scenario
        log = execute_kinematic(sim, trajectory)
        outcome = outcome_from_log(log, keys, acc_ref=self.reference.acc, grounded_links=self.resting)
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

    def witness(self, rng: np.random.Generator, scenario: Scenario, actions: ViaActions) -> np.ndarray | None:
        """A detour of ``actions`` (the env's settings) that clears everything, or None; blocked episodes only.

        Four random common offsets of the via points, half the via range
        long; all four directions are drawn before any is tried, so the
        random stream does not depend on which one works.
        """
        if not scenario.blocked:
            return None
        directions = rng.normal(size=(_WITNESS_TRIES, self.robot.n_joints))
        base = actions.straight_vias(scenario.start, scenario.goal)
        shapes = self.shapes(scenario)
        frame = actions.frame
        for direction in directions:
            offset = 0.5 * frame.via_range * frame.half_range * direction / np.linalg.norm(direction)
            action = actions.encode(base + offset, scenario.start, scenario.goal)
            trajectory = actions.plan(action, scenario.start, scenario.goal).trajectory
            if trajectory is None:
                continue
            q = setpoints(trajectory, SERVO_PERIOD, self.robot.n_joints).q
            if not self.geometry.collides(q, shapes, self.sim_of(scenario.obstacles)):
                return action
        return None


class SpeedCapped:
    """The arm model with its URDF speed capped at 2 rad/s for timing (the iiwa's URDF says 10).

    Everything else is the model's. Private and special names are never
    delegated: ``copy.deepcopy`` and ``pickle`` look them up on an instance
    whose ``_model`` is not set yet, which would otherwise recurse.
    """

    def __init__(self, model):
        self._model = model
        self.velocity_limits = np.minimum(np.asarray(model.velocity_limits, dtype=float), 2.0)

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._model, name)


def _obstacle(box: bool, center, half: float) -> Obstacle:
    position = tuple(float(v) for v in center)
    return Obstacle("box", position, (half,) * 3) if box else Obstacle("sphere", position, (half,))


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
