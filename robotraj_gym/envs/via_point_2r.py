"""``RoboTraj/ViaPoint2R-v0``: choose via points that take a planar 2R arm around obstacles (Fig. 7.10)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence, Set
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..chapter import EXAMPLE_7_1_ARM
from ..planning import SERVO_PERIOD, Trajectory
from ..robots import Planar2R
from ..sim import ExecutionLog, setpoints
from ..sim.kinematic import execute_kinematic
from ..validation import choice, count_range, finite, in_range, positive_array
from ._common import CLEARANCE_CAP
from ._planar import analytic_log, with_planar_clearance
from ._planar_task import MAX_DRAWS, OBSTACLE_RADII, WITNESS_MARGIN, PlanarTask
from ._via_actions import ViaActions
from ._via_task import Scenario, ViaPointTask
from ._world import SimWorld

__all__ = ["PLANAR_JOINT_LIMITS", "ViaPoint2REnv", "planar_arm"]

#: Joint limits (rad) of the envs' 2R arm: joint 1 half a turn either way,
#: joint 2 short of folding onto link 1 (149 deg).
PLANAR_JOINT_LIMITS = ((-math.pi, math.pi), (-2.6, 2.6))

COLLISION_CHECKS = ("analytic", "pybullet")
_OBSTACLE_FEATURES = 9  # x, y, radius, present, line clearance, line fraction, way out (2 + 1)


def planar_arm() -> Planar2R:
    """Example 7.1's arm (two 1 m links, 20 N m, 3 rad/s) with :data:`PLANAR_JOINT_LIMITS`."""
    return Planar2R(**EXAMPLE_7_1_ARM, joint_limits=PLANAR_JOINT_LIMITS)


def planar_observation_space(robot: Planar2R, max_obstacles: int, extra: int = 0) -> gym.spaces.Box[np.float32]:
    """The Box of :func:`planar_observation` (bounds in the order of the layout table)."""
    lo, hi = np.asarray(robot.joint_limits, dtype=float).T
    speed = 2.0 * np.asarray(robot.velocity_limits, dtype=float)
    reach = robot.l1 + robot.l2
    low = [*lo, *-speed, *lo, -reach, -reach, -reach, -reach]
    high = [*hi, *speed, *hi, reach, reach, reach, reach]
    low += [-2.5, -2.5, 0.0, 0.0, -1.0, 0.0, -1.0, -1.0, -math.pi] * max_obstacles + [0.0] * extra
    high += [2.5, 2.5, 0.5, 1.0, CLEARANCE_CAP, 1.0, 1.0, 1.0, math.pi] * max_obstacles + [1.0] * extra
    return gym.spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)


def planar_observation(
    space: gym.spaces.Box[np.float32],
    robot: Planar2R,
    q: NDArray[np.float64],
    qd: NDArray[np.float64],
    scenario: Scenario,
    max_obstacles: int,
    extra: ArrayLike = (),
) -> NDArray[np.float32]:
    """Flat float32 observation (layout in the env docstrings), clipped into ``space``."""
    centers, radii = scenario.extra["centers"], scenario.extra["radii"]
    slots = np.zeros((max_obstacles, _OBSTACLE_FEATURES))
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
        robot.fk(q)[:2],
        robot.fk(scenario.goal)[:2],
        slots.reshape(-1),
        np.asarray(extra, dtype=float),
    ]
    obs = np.concatenate(parts).astype(np.float32)
    return np.clip(obs, space.low, space.high)


class ViaPoint2REnv(ViaPointTask):
    """Choose via points that take the planar 2R arm from start to goal around circular obstacles.

    The chapter's Fig. 7.10 as a learning problem: the straight joint-space
    move hits an obstacle in a known share of the episodes, and the agent
    places ``n_vias`` via points for the planner (``lspb_via`` by default)
    so that the executed trajectory goes around. One action is one whole
    trajectory, executed through the 5 ms servo loop; then the episode ends.

    The arm is Example 7.1's (two 1 m links, :func:`planar_arm`) with joint
    limits :data:`PLANAR_JOINT_LIMITS`; obstacles are spheres centred on the
    arm's plane (circles in it), see :mod:`robotraj_gym.envs._planar_task`
    for how episodes are drawn.

    **Action space**: ``Box(-1, 1, (2 * n_vias + duration_action,), float32)``

    ==================  ==========================================================
    entries             meaning
    ==================  ==========================================================
    ``2k, 2k + 1``      via point k (joint 1, joint 2). ``via_frame="line"``:
                        offset from the point k / (n_vias + 1) of the straight
                        line start -> goal by ``a * via_range * (hi - lo) / 2``
                        (zero action = straight move); ``"absolute"``: ``a``
                        maps linearly onto ``[lo, hi]``. Clipped to the limits.
    last (optional)     with ``duration_action=True``: the duration,
                        ``T = T_min (1 + (a + 1) / 2 * 2)``, from the path's
                        minimum time ``T_min`` at the arm's speed limits
                        (3 rad/s) and ``max_acceleration`` (``a = -1``) to
                        ``3 T_min`` (``a = 1``); every value is feasible.
    ==================  ==========================================================

    Nominal timing (no duration entry): ``lspb_via(v_max=speed_fraction *
    3 rad/s, acc=max_acceleration)``; cubic and quintic segments get
    durations whose peaks meet the same speed and acceleration. ``T_min``
    plans the same path at the full speed limits
    (:func:`~robotraj_gym.envs._common.minimum_durations`; for LSPB the
    shortest timing found whose blends fit and whose speeds stay within the
    limits); :mod:`robotraj_gym.envs._via_actions` explains why stretching
    it never fails. ``straight_action()`` asks for the nominal duration.

    **Observation space**: ``Box(float32, (10 + 9 * max_obstacles,))``,
    ``max_obstacles = n_obstacles[1]``; values are clipped into the bounds.

    ===========  ==============================================  ==============
    index        observation                                     bounds
    ===========  ==============================================  ==============
    0-1          joint positions q (rad): the start, after the   joint limits
                 step the final configuration
    2-3          joint velocities (rad/s; zero at rest)          +-6
    4-5          goal joint positions (rad)                      joint limits
    6-7          tool position x, y (m)                          +-2
    8-9          goal tool position x, y (m)                     +-2
    10 + 9i ...  obstacle slot i: centre x, y (m), radius (m),   +-2.5, [0, .5],
                 present (1/0), the straight segment's smallest  {0, 1},
                 clearance to it (m, negative = penetration,     [-1, 2],
                 capped at 2 m), where along the segment (0-1),  [0, 1],
                 the way out: unit joint-space gradient of that  [-1, 1],
                 clearance at the closest configuration (2),     +-pi
                 and the step along it (rad) that linearly
                 brings the clearance to zero (negative: clear)
    ===========  ==============================================  ==============

    Empty slots are all zeros.

    **Reward** (weights: ``reward_weights`` overrides any of
    :data:`~robotraj_gym.envs._via_task.VIA_REWARD_WEIGHTS`)::

        r = success * 1.0                    goal within goal_tolerance (rad), no collision
            - collision * 1.0 - 5.0 * penetration (m, deepest)
            - 0.1 * duration (s) - 1.0 * tracking RMS (rad)
            - 0.02 * mean (qdd / acc)^2 - 0.02 * mean (delta qdd / acc)^2
            - 0.5 * [joint position or speed limit exceeded]
            - 2.0 * [plan infeasible] - 2.0 * [invalid action]

    ``info["reward_terms"]`` holds every term.

    **Starting state**: at rest at the start configuration; start, goal and
    1-3 obstacles drawn from the reset seed. The draw depends on the seed
    and the world settings only (``n_obstacles``, ``obstacle_radii``,
    ``collision_share``), not on the action settings (``n_vias``,
    ``via_frame``, ``via_range``, ``planner``, ``duration_action``,
    ``speed_fraction``, ``max_acceleration``): the same seeds give the same
    episodes in every setting, and :class:`SequentialVia2REnv` gets them
    too (how: :mod:`robotraj_gym.envs._planar_task`). ``options`` may fix
    ``"start"``, ``"goal"`` (rad, (2,)), ``"obstacles"`` (rows x, y, r in m)
    or the episode type ``"blocked"`` (bool)). ``reset``'s info has
    ``blocked`` (does the straight move collide; for given obstacles, whether
    the straight segment touches one, without a margin) and ``n_obstacles``.

    **Episode end**: always after one step (terminated; the spec's
    ``max_episode_steps`` is 1, so through ``gymnasium.make`` the
    ``TimeLimit`` wrapper marks that step truncated as well). An invalid
    action that cannot be used (NaN, inf, wrong size) executes nothing; one
    that is merely out of the Box is clipped, executed and penalised; an
    infeasible plan executes nothing and ``info["message"]`` has the
    planner's reason.

    **info**: the same keys after every step, whether the action ran, was
    refused by the planner or could not be used (``env.unwrapped.info_keys()``).
    When nothing ran the arm stayed at rest at the start; the last column
    gives the value then.

    =========================  ============================================  ==============
    key                        meaning                                       nothing ran
    =========================  ============================================  ==============
    ``success``                goal within ``goal_tolerance``, no collision  False
    ``collision``              any contact (obstacle, self, floor)           False
    ``contact``                the first contact, in words                   ""
    ``min_clearance``          smallest obstacle clearance (m, capped 2)     inf
    ``clearances``             per obstacle slot (m; empty slots inf)        all inf
    ``penetration``            deepest penetration (m)                       NaN
    ``duration``               of the motion (s)                             0.0
    ``tracking_rms``           tracking error RMS (rad)                      0.0
    ``final_error``            distance to the goal at the end (rad)         the start's
    ``via_error``              largest via point miss (rad)                  NaN
    ``joint_limit_violation``  a position or speed limit exceeded            False
    ``acceleration_cost``      mean (qdd / acc)^2 of the setpoints           NaN
    ``jerk_cost``              mean (delta qdd / acc)^2 between ticks        NaN
    ``infeasible``             the planner refused (``message`` says why)    (the step's)
    ``message``                the planner's reason, or ""                   (the step's)
    ``invalid_action``         NaN, inf, wrong size or out of the Box        (the step's)
    ``invalid_reason``         what was wrong, or ""                         (the step's)
    ``vias``                   the via points planned (rad, ``(K, 2)``)      NaN if unusable
    ``reward_terms``           every reward term (0 where not charged)       all keys
    ``minimum_duration``       with ``duration_action``: ``T_min`` (s)       NaN if unusable
    ``duration_stretch``       with ``duration_action``: T / T_min asked     NaN if unusable
    ``log``                    with ``return_log``: the ExecutionLog         None
    =========================  ============================================  ==============

    **Arguments**: ``n_vias=2``, ``planner="lspb_via"`` (or ``"cubic_via"``,
    ``"quintic_via"``), ``via_frame="line"``, ``via_range=1.0``,
    ``duration_action=False``, ``physics=True`` (``False``: ideal tracking,
    no dynamics), ``collision_check="analytic"`` (with ``physics=False``:
    exact box-circle distances every tick, no PyBullet; ``"pybullet"``: the
    kinematic run of :mod:`robotraj_gym.sim.kinematic`), ``n_obstacles=(1,
    3)``, ``obstacle_radii``, ``collision_share=0.5``,
    ``speed_fraction=0.5``, ``max_acceleration=4.0`` (rad/s^2),
    ``goal_tolerance=0.05`` (rad), ``reward_weights=None``,
    ``control="position"`` (the simulator's), ``return_log=False``,
    ``render_mode`` (``"rgb_array"``: top view, headless; ``"human"``:
    PyBullet's window), ``render_size=(320, 240)``.

    **Version History**

    * v0, issue K: the episode drawn for a seed no longer depends on the
      action settings (before, 12 of 100 held-out seeds gave other episodes
      with ``via_range=0.5``, 18 with ``0.3``); the duration entry maps onto
      ``[T_min, 3 T_min]`` instead of ``2**a`` times the nominal timing
      (whose lower half was infeasible with LSPB: ``a = -1`` in 100 of 100
      episodes); ``info`` has the same keys on every step (``penetration``,
      ``acceleration_cost``, ``jerk_cost`` were missing when nothing ran;
      ``duration_scale`` is replaced by ``minimum_duration`` and
      ``duration_stretch``; ``via_error`` is NaN, not 0, when nothing ran);
      ``reward_terms`` always holds every term; the spec has
      ``max_episode_steps=1``. Episodes with the default settings are
      unchanged.
    """

    def __init__(
        self,
        n_vias: int = 2,
        planner: str = "lspb_via",
        via_frame: str = "line",
        via_range: float = 1.0,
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
        robot = planar_arm()
        self._setup_via_task(
            robot,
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
        choice("collision_check", collision_check, COLLISION_CHECKS)
        self.physics = bool(physics)
        self.collision_check = collision_check
        self.task = planar_task(robot, n_obstacles, obstacle_radii, collision_share)
        self.max_obstacles = self.task.n_obstacles[1]
        self.observation_space = planar_observation_space(robot, self.max_obstacles)
        self._world = SimWorld(robot, gui=render_mode == "human", sim_options={"control": control})

    # ----------------------------------------------------------------- reset
    def _new_scenario(self, options: dict[str, Any]) -> Scenario:
        scenario = draw_planar_scenario(self.task, self.np_random, options)
        scenario.witness = own_witness(self.actions, self.task, scenario)
        return scenario

    def _observe(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float32]:
        return planar_observation(
            self.observation_space, self.robot, q, qd, self._require_scenario(), self.max_obstacles
        )

    # --------------------------------------------------------------- execute
    def _execute(self, trajectory: Trajectory) -> tuple[ExecutionLog, Sequence[int], Set[str]]:
        """Run the trajectory: physics, kinematic in PyBullet, or kinematic analytic."""
        log, keys = execute_planar(self, trajectory)
        return log, keys, frozenset()


def execute_planar(env, program, *, reset: bool = True):
    """``(log, obstacle keys)`` of ``program`` on a 2R env: physics, kinematic in PyBullet, or analytic.

    Analytic (``physics=False``, ``collision_check="analytic"``): ideal
    tracking checked with the exact geometry, no PyBullet, keys are the
    slots. Physics: contacts from the simulator, clearance from the
    geometry on the measured joints (:func:`._planar.with_planar_clearance`).
    ``reset=False`` goes on from the simulator's current state (physics only).
    """
    s = env._scenario
    centers, radii = s.extra["centers"], s.extra["radii"]
    if not env.physics and env.collision_check == "analytic":
        started = time.perf_counter()
        samples = setpoints(program, SERVO_PERIOD, 2)
        return analytic_log(samples, centers, radii, env.robot, servo_dt=SERVO_PERIOD, wall_started=started), range(
            len(s.obstacles)
        )
    sim = env._world.sim
    keys = env._world.obstacle_ids()
    if not env.physics:
        return execute_kinematic(sim, program), keys
    log = sim.execute(program, reset=reset, clearance=False)  # contacts from the physics, clearance from the geometry
    return with_planar_clearance(log, keys, centers, radii, env.robot.l1, env.robot.l2), keys


# --------------------------------------------------------------- scenarios
def planar_task(robot, n_obstacles, obstacle_radii, collision_share) -> PlanarTask:
    """Checked generator settings for the 2R envs."""
    lo, hi = count_range("n_obstacles", n_obstacles, 1, 3)
    radii = tuple(in_range("obstacle_radii", r, 0.02, 0.4, hint="m") for r in np.atleast_1d(obstacle_radii))
    if not radii:
        raise ValueError(f"obstacle_radii must hold at least one radius in [0.02, 0.4] m, got {obstacle_radii!r}")
    return PlanarTask(robot, (lo, hi), radii, in_range("collision_share", collision_share, 0.0, 1.0))


def _option_array(options: dict, name: str, shape: tuple):
    if options.get(name) is None:
        return None
    value = finite(f"options[{name!r}]", options[name])
    if value.shape != shape:
        raise ValueError(f"options[{name!r}] must have shape {shape}, got shape {value.shape}")
    return value


def draw_planar_scenario(task: PlanarTask, rng, options: dict) -> Scenario:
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
