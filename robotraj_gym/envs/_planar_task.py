"""Episodes of the planar 2R via-point tasks: start, goal and circular obstacles.

How an episode is drawn (all from the env's ``np_random``). It depends on
the seed and the world settings alone (the arm, ``n_obstacles``,
``obstacle_radii``, ``collision_share``), never on the env's action settings
(``via_range``, ``n_vias``, ``via_frame``, ``planner``, ``duration_action``,
``speed_fraction``, ``max_acceleration``): every check below that plans a
motion uses the fixed :attr:`PlanarTask.reference` settings, ViaPoint2R's
defaults (:data:`REFERENCE_N_VIAS` via points for ``lspb_via`` in the
``"line"`` frame with :data:`REFERENCE_VIA_RANGE`, at
:data:`REFERENCE_SPEED_FRACTION` of the speed limits and
:data:`REFERENCE_ACCELERATION`). So the same seed gives the same start, goal
and obstacles, and the same random stream is consumed, whatever the action
settings, and results of different settings compare seed for seed.

1. Start and goal: joint 1 anywhere in [-2.4, 2.4] rad, moving 0.8 to
   2.0 rad; joint 2 anywhere in [-2.2, 2.2] rad at both ends.
2. With probability ``collision_share`` the episode is *blocked*: one
   obstacle is centred on link 2 at a random instant of the straight
   joint-space move (between 30 % and 100 % of its length, up to half a
   radius to the side), wholly beyond link 1's reach (5 cm), so that the
   arm can pass it by folding its elbow; an obstacle that link 1 sweeps
   could only be passed by turning joint 1 the other way round, which the
   joint limits forbid. Every other obstacle (and every obstacle of a
   *free* episode) is put beside the swept arm (on link 2 seven times in
   ten, else on link 1), 5 to 40 cm clear of it.
3. The draw is kept only if (a) the start and goal poses clear every
   obstacle by 5 cm, (b) the straight segment (sampled every 1 cm of arm
   motion) and the reference straight action (tick by tick) both penetrate
   the blocking obstacle by at least :data:`DECISION_MARGIN` and clear every
   other one by at least that, and (c) a blocked episode has a *witness*:
   an action of the reference action space whose trajectory clears every
   obstacle by 2 cm, tick by tick. Candidates are detours that shift every
   via point by the same offset (8 directions x 4 sizes), ranked by the
   clearance of their via polyline; the six best are planned and checked,
   then a few random actions. Otherwise the episode is drawn again.

So the straight move collides in a ``collision_share`` fraction of the
episodes (a Bernoulli draw per episode), exactly in those flagged
``blocked``, with a margin that the PyBullet and analytic models cannot
disagree about; and every episode can be solved with the reference actions.
An env's own straight action with the cubic or quintic planner runs exactly
along the straight segment, so it collides in exactly the blocked episodes.
LSPB's blends leave the segment (its clearances differ from the segment's
by centimetres), so for LSPB settings other than the reference the same
verdict is measured rather than guaranteed: it held on 100 held-out seeds
for every setting tried (1 to 4 via points, speed fractions 0.2 to 1,
accelerations 1 to 8 rad/s^2, the duration entry). Whether an env with
other action settings can solve an episode is that env's own matter (a
smaller ``via_range`` may not reach around an obstacle): its witness,
searched without random draws, is ``None`` where none was found.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..planning import SERVO_PERIOD
from ..robots import Planar2R
from ..sim import PLANAR_BASE_HEIGHT
from ..validation import count_range, finite, in_range, positive, positive_array
from ._common import CLEARANCE_CAP
from ._planar import DECISION_MARGIN, clearance_along, line_samples_for, straight_line
from ._task import Scenario, Task
from ._via_actions import ViaActions, ViaFrame
from ._world import Obstacle

__all__ = [
    "MAX_DRAWS",
    "OBSTACLE_RADII",
    "REFERENCE_ACCELERATION",
    "REFERENCE_N_VIAS",
    "REFERENCE_SPEED_FRACTION",
    "REFERENCE_VIA_RANGE",
    "WITNESS_MARGIN",
    "PlanarTask",
    "planar_task",
]

#: The action settings episodes are classified with (ViaPoint2R's defaults), whatever the env's own.
REFERENCE_N_VIAS = 2
REFERENCE_VIA_RANGE = 1.0
REFERENCE_SPEED_FRACTION = 0.5
REFERENCE_ACCELERATION = 4.0  # rad/s^2

#: Obstacle radii (m) the generator draws from (a short grid: the simulator's bodies are reused).
OBSTACLE_RADII = (0.1, 0.125, 0.15, 0.175, 0.2)

_ENDPOINT_MARGIN = 0.05  # start and goal poses clear every obstacle by this (m)
WITNESS_MARGIN = 0.02  #: a witness trajectory clears every obstacle by this (m)
#: Clearance (m) the heuristic wants between the via polyline and every obstacle.
HEURISTIC_MARGIN = 0.05
_SEGMENT_RESOLUTION = 0.01  # arm motion (m) between two samples of the straight segment
_BLOCKER_BEYOND_LINK1 = 0.05  # a blocking obstacle lies this far (m) beyond link 1's reach
_BASE_KEEPOUT = 0.15  # obstacles stay this far (m) outside the base
_MAX_CENTER = 2.2  # ... and centred within this distance of it (m)
MAX_DRAWS = 60  # episode draws before giving up on the conditions
_CANDIDATES = 8  # centres tried at once for each obstacle of a draw
_RANDOM_WITNESSES = 8  # random actions tried when no ranked detour works
_PLANNED_CANDIDATES = 6  # best-ranked detours planned and checked
_GRADIENT_STEP = 1e-4  # rad, central differences of the clearance
_OBSTACLE_FEATURES = 9  # x, y, radius, present, line clearance, line fraction, way out (2 + 1)


def planar_task(
    robot: Planar2R, n_obstacles, obstacle_radii, collision_share, *, goal_tolerance=0.05, extra_features: int = 0
) -> PlanarTask:
    """A :class:`PlanarTask` from an env's arguments, each checked (a ``ValueError`` names the one that is wrong)."""
    lo, hi = count_range("n_obstacles", n_obstacles, 1, 3)
    radii = tuple(in_range("obstacle_radii", r, 0.02, 0.4, hint="m") for r in np.atleast_1d(obstacle_radii))
    if not radii:
        raise ValueError(f"obstacle_radii must hold at least one radius in [0.02, 0.4] m, got {obstacle_radii!r}")
    share = in_range("collision_share", collision_share, 0.0, 1.0)
    return PlanarTask(robot, (lo, hi), radii, share, positive("goal_tolerance", goal_tolerance), int(extra_features))


@dataclass(frozen=True)
class PlanarTask(Task):
    """The 2R world: draws and classifies episodes, observes the arm in them.

    ``extra_features`` entries in ``[0, 1]`` end the observation (the
    sequential env's step count); the layout is the table of
    :class:`~robotraj_gym.envs.ViaPoint2REnv`.
    """

    robot: Planar2R
    n_obstacles: tuple[int, int]  # (min, max)
    radii: tuple[float, ...]
    collision_share: float
    goal_tolerance: float = 0.05
    extra_features: int = 0

    @property
    def max_obstacles(self) -> int:  # type: ignore[override]  # a read-only view of n_obstacles
        return self.n_obstacles[1]

    # -------------------------------------------------------- observation
    @cached_property
    def observation_space(self) -> gym.spaces.Box[np.float32]:  # type: ignore[override]  # fixed by the settings
        """The Box of :meth:`observe` (bounds in the order of the layout table)."""
        robot = self.robot
        lo, hi = np.asarray(robot.joint_limits, dtype=float).T
        speed = 2.0 * np.asarray(robot.velocity_limits, dtype=float)
        reach = robot.l1 + robot.l2
        low = [*lo, *-speed, *lo, -reach, -reach, -reach, -reach]
        high = [*hi, *speed, *hi, reach, reach, reach, reach]
        low += [-2.5, -2.5, 0.0, 0.0, -1.0, 0.0, -1.0, -1.0, -math.pi] * self.max_obstacles
        low += [0.0] * self.extra_features
        high += [2.5, 2.5, 0.5, 1.0, CLEARANCE_CAP, 1.0, 1.0, 1.0, math.pi] * self.max_obstacles
        high += [1.0] * self.extra_features
        return gym.spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)

    def observe(
        self, scenario: Scenario, q: NDArray[np.float64], qd: NDArray[np.float64], extra: ArrayLike = ()
    ) -> NDArray[np.float32]:
        """Flat float32 observation (layout in the env docstrings), clipped into :attr:`observation_space`."""
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        slots = np.zeros((self.max_obstacles, _OBSTACLE_FEATURES))
        m = len(radii)
        slots[:m, 0:2] = centers
        slots[:m, 2] = radii
        slots[:m, 3] = 1.0
        slots[:m, 4] = np.minimum(scenario.line_clearance, CLEARANCE_CAP)
        slots[:m, 5] = scenario.line_fraction
        slots[:m, 6:9] = scenario.line_escape
        parts = [
            q,
            qd,
            scenario.goal,
            self.robot.fk(q)[:2],
            self.robot.fk(scenario.goal)[:2],
            slots.reshape(-1),
            np.asarray(extra, dtype=float),
        ]
        space = self.observation_space
        return np.clip(np.concatenate(parts).astype(np.float32), space.low, space.high)

    # ----------------------------------------------------------- episodes
    def new_scenario(self, rng: np.random.Generator, options: Mapping[str, Any]) -> Scenario:
        """An episode drawn from ``rng`` (how: the module docstring).

        What is drawn and how much of ``rng`` it consumes depend on the random
        state, the world settings (arm, obstacle counts and radii,
        ``collision_share``) and ``options`` alone: every planned check uses
        :attr:`reference`, never an env's action settings. ``witness`` is left
        to :meth:`witness`; the reference's is ``extra["reference_witness"]``.
        """
        return draw_planar_scenario(self, rng, options)

    def witness(self, rng: np.random.Generator, scenario: Scenario, actions: ViaActions) -> np.ndarray | None:
        """An action of ``actions`` that takes the arm around ``scenario``'s obstacles, or None (draws nothing)."""
        return own_witness(actions, self, scenario)

    def move_features(self, scenario: Scenario, q: NDArray[np.float64]) -> None:
        """Re-measure the straight move's features in ``scenario`` from ``q`` to the goal (the sequential env)."""
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        scenario.line_clearance, scenario.line_fraction, scenario.line_escape = self.line_features(
            q, scenario.goal, centers, radii
        )

    @cached_property
    def reference(self) -> ViaActions:
        """The fixed action settings the straight move and the witness of every episode are checked with."""
        lower, upper = np.asarray(self.robot.joint_limits, dtype=float).T
        v_limit = np.asarray(self.robot.velocity_limits, dtype=float)
        return ViaActions(
            ViaFrame("line", lower, upper, REFERENCE_VIA_RANGE),
            REFERENCE_N_VIAS,
            "lspb_via",
            REFERENCE_SPEED_FRACTION * v_limit,
            v_limit,
            np.full(lower.size, REFERENCE_ACCELERATION),
        )

    # ----------------------------------------------------------- geometry
    @property
    def reach(self) -> float:
        return self.robot.l1 + self.robot.l2

    def clearances(self, q: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Smallest distance per obstacle ``(M,)`` over configurations ``q`` ``(N, 2)``."""
        if len(centers) == 0:
            return np.zeros(0)
        return clearance_along(q, centers, radii, self.robot.l1, self.robot.l2).min(axis=0)

    def segment(self, start, goal) -> np.ndarray:
        return straight_line(start, goal, line_samples_for(start, goal, self.reach, _SEGMENT_RESOLUTION))

    def line_features(self, start, goal, centers, radii) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per obstacle: the straight segment's smallest clearance (m), where along it (0..1), and the way out.

        The way out ``(M, 3)`` is the joint-space gradient of that
        obstacle's clearance at the segment's closest configuration, as a
        unit direction (2) and the linearised joint-space step (rad) along it
        that would bring the clearance to zero (``-clearance / |gradient|``,
        clipped to +-pi; negative when the segment is already clear). Central
        differences of the exact link-circle distance; the gradient tells a
        policy which way a via point must move, which the obstacle's
        Cartesian centre only implies through the arm's kinematics.
        """
        if len(centers) == 0:
            return np.zeros(0), np.zeros(0), np.zeros((0, 3))
        q = self.segment(start, goal)
        per = clearance_along(q, centers, radii, self.robot.l1, self.robot.l2)
        worst = per.argmin(axis=0)
        clear = per[worst, np.arange(len(radii))]
        return clear, worst / max(len(q) - 1, 1), self._way_out(q[worst], clear, centers, radii)

    def _way_out(self, closest: np.ndarray, clear: np.ndarray, centers, radii) -> np.ndarray:
        m = len(radii)
        steps = np.array([[_GRADIENT_STEP, 0.0], [-_GRADIENT_STEP, 0.0], [0.0, _GRADIENT_STEP], [0.0, -_GRADIENT_STEP]])
        probes = (closest[:, None, :] + steps[None]).reshape(-1, 2)  # (4M, 2): obstacle i's probes at 4i..4i+3
        values = clearance_along(probes, centers, radii, self.robot.l1, self.robot.l2).reshape(m, 4, m)
        own = values[np.arange(m), :, np.arange(m)]  # (M, 4): each obstacle's clearance at its own probes
        gradient = np.column_stack([own[:, 0] - own[:, 1], own[:, 2] - own[:, 3]]) / (2.0 * _GRADIENT_STEP)
        norm = np.linalg.norm(gradient, axis=1)
        safe = np.where(norm > 1e-9, norm, 1.0)
        direction = np.where(norm[:, None] > 1e-9, gradient / safe[:, None], 0.0)
        step = np.where(norm > 1e-9, np.clip(-clear / safe, -math.pi, math.pi), 0.0)
        return np.column_stack([direction, step])

    # ------------------------------------------------------------ drawing
    def draw_endpoints(self, rng) -> tuple[np.ndarray, np.ndarray]:
        q1 = rng.uniform(-2.4, 2.4)
        for _ in range(100):
            move = rng.uniform(0.8, 2.0) * rng.choice((-1.0, 1.0))
            if abs(q1 + move) <= 2.4:
                break
        else:
            move = -math.copysign(1.4, q1)
        q2 = rng.uniform(-2.2, 2.2, size=2)
        return np.array([q1, q2[0]]), np.array([q1 + move, q2[1]])

    def _points_on_arm(self, rng, start, goal, on_link2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points ``(C, 2)`` on link centre lines at random instants of the straight move, and the links' normals."""
        q = start + rng.uniform(0.25, 0.75, size=(len(on_link2), 1)) * (goal - start)
        elbow = self.robot.l1 * np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
        angle = np.where(on_link2, q[:, 0] + q[:, 1], q[:, 0])
        length = np.where(on_link2, self.robot.l2, self.robot.l1)
        direction = np.column_stack([np.cos(angle), np.sin(angle)])
        base = np.where(on_link2[:, None], elbow, 0.0)
        points = base + (rng.uniform(0.3, 1.0, size=len(angle)) * length)[:, None] * direction
        return points, np.column_stack([-direction[:, 1], direction[:, 0]])

    def _candidates(self, rng, start, goal, radius: float, blocking: bool) -> np.ndarray:
        """:data:`_CANDIDATES` possible centres for one obstacle (see the module docstring)."""
        count = _CANDIDATES
        on_link2 = np.ones(count, dtype=bool) if blocking else rng.random(count) < 0.7
        points, normals = self._points_on_arm(rng, start, goal, on_link2)
        side = rng.choice((-1.0, 1.0), size=(count, 1))
        if blocking:
            offset = rng.uniform(0.0, 0.5, size=(count, 1)) * radius
        else:
            offset = radius + 0.02 + rng.uniform(0.05, 0.4, size=(count, 1))
        return points + side * offset * normals

    def _admissible(self, centers, radius: float, blocking: bool, ends: np.ndarray, segment: np.ndarray) -> np.ndarray:
        """Which candidate centres meet conditions (a) and (b) on their own (cheap tests first)."""
        radii = np.full(len(centers), radius)
        distance = np.linalg.norm(centers, axis=1)
        ok = (distance >= radius + _BASE_KEEPOUT) & (distance <= _MAX_CENTER)
        if blocking:
            ok &= distance - radius >= self.robot.l1 + _BLOCKER_BEYOND_LINK1
        ok[ok] = self.clearances(ends, centers[ok], radii[ok]) >= _ENDPOINT_MARGIN
        if ok.any():
            line = self.clearances(segment, centers[ok], radii[ok])
            ok[ok] = (line <= -DECISION_MARGIN) if blocking else (line >= DECISION_MARGIN)
        return ok

    def draw_obstacles(self, rng, start, goal, blocked: bool):
        """Centres ``(M, 2)``, radii ``(M,)`` and the blocking slot (-1 when free), or None when a slot finds no place."""
        lo, hi = self.n_obstacles
        m = int(rng.integers(lo, hi + 1))
        radii = rng.choice(np.asarray(self.radii, dtype=float), size=m)
        blocker = int(rng.integers(m)) if blocked else -1
        ends, segment = np.vstack([start, goal]), self.segment(start, goal)
        centers = np.empty((m, 2))
        for i in range(m):
            options = self._candidates(rng, start, goal, radii[i], i == blocker)
            good = np.flatnonzero(self._admissible(options, radii[i], i == blocker, ends, segment))
            if good.size == 0:
                return None
            centers[i] = options[good[0]]
        return centers, radii, blocker

    def straight_ok(self, centers, radii, blocker: int, straight_q: np.ndarray) -> bool:
        """The env's straight action agrees with the segment, with the margin (condition (b))."""
        clear = self.clearances(straight_q, centers, radii)
        wanted_free = np.arange(len(radii)) != blocker
        return bool(np.all(np.where(wanted_free, clear >= DECISION_MARGIN, clear <= -DECISION_MARGIN)))

    # ------------------------------------------------------------ witness
    @staticmethod
    def detour_offsets(half_range: np.ndarray, via_range: float) -> list[np.ndarray]:
        """Common offsets for every via point: 8 directions x 4 sizes, small first."""
        offsets = []
        for size in (0.25, 0.5, 0.8, 1.0):
            for k in range(8):
                angle = k * math.pi / 4.0
                offsets.append(size * via_range * half_range * np.array([math.cos(angle), math.sin(angle)]))
        return offsets

    def heuristic_vias(self, scenario: Scenario, actions: ViaActions, *, full_range: bool) -> NDArray[np.float64]:
        """The geometric rule's via points ``(K, 2)``: the straight line's, shifted beside the obstacles.

        From the via points evenly on the straight joint-space line, try
        one common shift of all of them: none first, then 8 directions x 4
        sizes (:meth:`detour_offsets`, sized by ``actions``' via range, or by
        the whole half range with ``full_range``), smallest first; keep the
        first whose polyline start -> vias -> goal keeps the arm
        :data:`HEURISTIC_MARGIN` from every obstacle by the exact link-circle
        distance, or else the one with the most clearance. It judges the
        polyline, not the planned trajectory, whose blends cut its corners.
        """
        start, goal = scenario.start, scenario.goal
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        straight = actions.straight_vias(start, goal)
        if len(radii) == 0:
            return straight
        via_range = 1.0 if full_range else actions.frame.via_range
        offsets = [np.zeros(2), *self.detour_offsets(actions.frame.half_range, via_range)]
        vias = straight[None] + np.array(offsets)[:, None, :]
        ends = np.broadcast_to(start, (len(vias), 1, 2)), np.broadcast_to(goal, (len(vias), 1, 2))
        clearance = self.polyline_clearance(np.concatenate([ends[0], vias, ends[1]], axis=1), centers, radii)
        good = np.flatnonzero(clearance >= HEURISTIC_MARGIN)
        best = int(good[0]) if good.size else int(np.argmax(clearance))
        return np.clip(vias[best], actions.frame.lower, actions.frame.upper)

    def observed_geometry(self, obs: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q, goal, centers, radii)`` read back from an observation of :meth:`observe` (float32 precision).

        What a policy that acts from the observation alone knows of the
        episode's geometry: the arm's joints (the start, before the step),
        the goal joints and the present obstacle slots' centres and radii.
        """
        obs = np.asarray(obs, dtype=float)
        slots = obs[10 : 10 + _OBSTACLE_FEATURES * self.max_obstacles].reshape(self.max_obstacles, _OBSTACLE_FEATURES)
        present = slots[:, 3] > 0.5
        return obs[0:2].copy(), obs[4:6].copy(), slots[present, 0:2].copy(), slots[present, 2].copy()

    def polyline_clearance(self, points: np.ndarray, centers, radii, per_piece: int = 24) -> np.ndarray:
        """Smallest clearance ``(C,)`` along the joint-space polylines ``points`` ``(C, P, 2)``: a quick screen."""
        s = np.linspace(0.0, 1.0, per_piece, endpoint=False)[None, None, :, None]
        a, b = points[:, :-1, None, :], points[:, 1:, None, :]
        q = (a + s * (b - a)).reshape(len(points), -1, 2)
        q = np.concatenate([q, points[:, -1:, :]], axis=1)
        per = clearance_along(q.reshape(-1, 2), centers, radii, self.robot.l1, self.robot.l2)
        return per.reshape(len(points), -1, len(radii)).min(axis=(1, 2))

    def find_witness(self, rng, candidates, screen, clearance_of) -> np.ndarray | None:
        """A candidate action (or a random one) whose trajectory clears everything by 2 cm.

        ``screen`` ranks the candidates cheaply (their via polylines'
        clearance); only the most promising are planned and checked tick by
        tick with ``clearance_of``, then random actions (none when ``rng`` is
        None: the search then draws nothing).
        """
        order = np.argsort(-screen, kind="stable")
        for i in order[:_PLANNED_CANDIDATES]:
            if screen[i] < WITNESS_MARGIN:
                break
            if clearance_of(candidates[i]) >= WITNESS_MARGIN:
                return candidates[i]
        if rng is None:
            return None
        for _ in range(_RANDOM_WITNESSES):
            action = rng.uniform(-1.0, 1.0, size=candidates[0].shape).astype(np.float32)
            if clearance_of(action) >= WITNESS_MARGIN:
                return action
        return None

    @staticmethod
    def obstacles(centers: np.ndarray, radii: np.ndarray) -> list[Obstacle]:
        """The simulator's spheres, centred on the arm's plane."""
        return [
            Obstacle("sphere", (float(x), float(y), PLANAR_BASE_HEIGHT), (float(r),))
            for (x, y), r in zip(centers, radii, strict=True)
        ]


# ------------------------------------------------------------ scenarios
def _option_array(options: Mapping[str, Any], name: str, shape: tuple):
    if options.get(name) is None:
        return None
    value = finite(f"options[{name!r}]", options[name])
    if value.shape != shape:
        raise ValueError(f"options[{name!r}] must have shape {shape}, got shape {value.shape}")
    return value


def draw_planar_scenario(task: PlanarTask, rng, options: Mapping[str, Any]) -> Scenario:
    """An episode of the 2R world ``task`` drawn from ``rng`` (how: :mod:`._planar_task`).

    What is drawn and how much of ``rng`` it consumes depend on the random
    state, ``task`` (arm, obstacle counts and radii, ``collision_share``) and
    ``options`` alone: every planned check uses ``task.reference``, never an
    env's action settings. ``witness`` is left to the env
    (:func:`own_witness`); the reference's is ``extra["reference_witness"]``.
    """
    reference = task.reference
    start, goal = _option_array(options, "start", (2,)), _option_array(options, "goal", (2,))
    given = options.get("obstacles")
    if given is not None:
        table = finite("options['obstacles']", given).reshape(-1, 3)
        slots = task.n_obstacles[1]
        if not 1 <= len(table) <= slots:
            raise ValueError(
                f"options['obstacles'] must have 1..{slots} rows (x, y, r), got {len(table)} rows: {given!r}"
            )
        positive_array("the radii r of options['obstacles']", table[:, 2])
        drawn = task.draw_endpoints(rng)
        start = drawn[0] if start is None else start
        goal = drawn[1] if goal is None else goal
        return _scenario(task, start, goal, table[:, :2], table[:, 2], None)
    wanted = options.get("blocked")
    blocked = (
        bool(rng.random() < task.collision_share) if wanted is None else bool(wanted)
    )  # once: the share stays exact
    candidate = None
    for _ in range(MAX_DRAWS):
        s, g = task.draw_endpoints(rng)
        s, g = (s if start is None else start), (g if goal is None else goal)
        drawn = task.draw_obstacles(rng, s, g, blocked)
        if drawn is None:
            continue
        centers, radii, blocker = drawn
        candidate = _scenario(task, s, g, centers, radii, blocked)
        straight = reference.straight(s, g)
        straight_q = _trajectory_q(reference, straight, s, g)
        if straight_q is None or not task.straight_ok(centers, radii, blocker, straight_q):
            continue
        witness = straight if not blocked else _search_witness(reference, task, rng, s, g, centers, radii)
        if witness is not None:
            candidate.extra["reference_witness"] = witness
            return candidate
    if candidate is None:  # not one draw placed its obstacles: keep the last endpoints, obstacles out of the way
        candidate = _scenario(task, s, g, np.array([[0.0, -2.0]]), np.array([task.radii[0]]), None)
    return candidate


def own_witness(actions: ViaActions, task: PlanarTask, scenario: Scenario) -> np.ndarray | None:
    """An action of ``actions`` (an env's settings) that takes the arm around ``scenario``'s obstacles, or None.

    The reference's witness when the settings are the reference's; else the
    first of these that clears every obstacle by 2 cm, tick by tick, planned
    with ``actions``: the env's straight action, the reference witness's
    via polyline resampled at the env's number of via points, then the
    ranked detours of the reference search. No random draws: the env's
    random stream stays the reference's.
    """
    reference = scenario.extra.get("reference_witness")
    if reference is None:  # obstacles given in options, or a draw that never succeeded: nothing was searched
        return None
    if actions.same_as(task.reference):
        return reference
    s, g = scenario.start, scenario.goal
    centers, radii = scenario.extra["centers"], scenario.extra["radii"]

    def clears(action) -> bool:
        q = _trajectory_q(actions, action, s, g)
        return q is not None and float(task.clearances(q, centers, radii).min()) >= WITNESS_MARGIN

    polyline = np.vstack([s, task.reference.decode(reference, s, g)[0], g])
    for candidate in (actions.straight(s, g), actions.encode(_resampled(polyline, actions.n_vias), s, g)):
        if clears(candidate):
            return candidate
    return _search_witness(actions, task, None, s, g, centers, radii)


def _resampled(polyline: np.ndarray, k: int) -> np.ndarray:
    """``k`` points on ``polyline`` evenly in its point index (its own interior points when it has ``k``)."""
    u = np.arange(1, k + 1) * (len(polyline) - 1) / (k + 1)
    i = np.minimum(np.floor(u).astype(int), len(polyline) - 2)
    return polyline[i] + (u - i)[:, None] * (polyline[i + 1] - polyline[i])


def _scenario(task: PlanarTask, start, goal, centers, radii, blocked) -> Scenario:
    clear, frac, escape = task.line_features(start, goal, centers, radii)
    return Scenario(
        start=np.array(start, dtype=float),
        goal=np.array(goal, dtype=float),
        obstacles=task.obstacles(centers, radii),
        blocked=blocked if blocked is not None else bool((clear < 0.0).any()),
        line_clearance=clear,
        line_fraction=frac,
        line_escape=escape,
        extra={"centers": np.array(centers, dtype=float).reshape(-1, 2), "radii": np.array(radii, dtype=float)},
    )


def _trajectory_q(actions: ViaActions, action, start, goal):
    trajectory = actions.plan(action, start, goal).trajectory
    return None if trajectory is None else trajectory.sample(SERVO_PERIOD).q


def _search_witness(actions: ViaActions, task: PlanarTask, rng, start, goal, centers, radii):
    base = actions.straight_vias(start, goal)
    offsets = task.detour_offsets(actions.frame.half_range, actions.frame.via_range)
    candidates = [actions.encode(base + offset, start, goal) for offset in offsets]
    polylines = np.array([np.vstack([start, actions.decode(a, start, goal)[0], goal]) for a in candidates])
    screen = task.polyline_clearance(polylines, centers, radii)

    def clearance_of(action):
        q = _trajectory_q(actions, action, start, goal)
        return -math.inf if q is None else float(task.clearances(q, centers, radii).min())

    return task.find_witness(rng, candidates, screen, clearance_of)
