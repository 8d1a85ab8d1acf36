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
from ._planar_task import MAX_DRAWS, OBSTACLE_RADII, PlanarTask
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
    last (optional)     with ``duration_action=True``: the nominal timing is
                        scaled by ``2**a`` (0.5 to 2); squeezing may make the
                        plan infeasible.
    ==================  ==========================================================

    Nominal timing: ``lspb_via(v_max=speed_fraction * 3 rad/s,
    acc=max_acceleration)``; cubic and quintic segments get durations whose
    peaks meet the same speed and acceleration.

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
    1-3 obstacles drawn from the reset seed (``options`` may fix
    ``"start"``, ``"goal"`` (rad, (2,)), ``"obstacles"`` (rows x, y, r in m)
    or the episode type ``"blocked"`` (bool)). ``reset``'s info has
    ``blocked`` (does the straight move collide; for given obstacles, whether
    the straight segment touches one, without a margin) and ``n_obstacles``.

    **Episode end**: always after one step (terminated). An invalid action
    that cannot be used (NaN, inf, wrong size) executes nothing; one that is
    merely out of the Box is clipped, executed and penalised; an infeasible
    plan executes nothing and ``info["message"]`` has the planner's reason.

    **info** after the step: ``success``, ``collision``, ``contact`` (the
    first contact), ``min_clearance`` and ``clearances`` (per slot, m),
    ``duration``, ``tracking_rms``, ``final_error``, ``via_error``,
    ``joint_limit_violation``, ``infeasible``, ``message``,
    ``invalid_action``, ``invalid_reason``, ``vias``, ``duration_scale``,
    ``reward_terms``, and ``log`` (the :class:`~robotraj_gym.sim.ExecutionLog`)
    when ``return_log=True``.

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
        return new_planar_scenario(self, options)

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


def new_planar_scenario(env, options: dict) -> Scenario:
    """An episode for a 2R env (``env.task``, its planner and action space) from ``env.np_random``."""
    task, rng = env.task, env.np_random
    start, goal = _option_array(options, "start", (2,)), _option_array(options, "goal", (2,))
    given = options.get("obstacles")
    if given is not None:
        table = finite("options['obstacles']", given).reshape(-1, 3)
        if not 1 <= len(table) <= env.max_obstacles:
            raise ValueError(
                f"options['obstacles'] must have 1..{env.max_obstacles} rows (x, y, r), got {len(table)} rows: {given!r}"
            )
        positive_array("the radii r of options['obstacles']", table[:, 2])
        drawn = task.draw_endpoints(rng)
        start = drawn[0] if start is None else start
        goal = drawn[1] if goal is None else goal
        return _scenario(env, start, goal, table[:, :2], table[:, 2], None, None)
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
        candidate = _scenario(env, s, g, centers, radii, blocked, None)
        straight = env.straight_action()
        straight_q = _trajectory_q(env, straight, s, g)
        if straight_q is None or not task.straight_ok(centers, radii, blocker, straight_q):
            continue
        witness = straight if not blocked else _search_witness(env, rng, s, g, centers, radii)
        if witness is not None:
            candidate.witness = witness
            return candidate
    if candidate is None:  # not one draw placed its obstacles: keep the last endpoints, obstacles out of the way
        candidate = _scenario(env, s, g, np.array([[0.0, -2.0]]), np.array([task.radii[0]]), None, None)
    return candidate


def _scenario(env, start, goal, centers, radii, blocked, witness) -> Scenario:
    clear, frac, escape = env.task.line_features(start, goal, centers, radii)
    scenario = Scenario(
        start=np.array(start, dtype=float),
        goal=np.array(goal, dtype=float),
        obstacles=env.task.obstacles(centers, radii),
        blocked=blocked if blocked is not None else bool((clear < 0.0).any()),
        witness=witness,
        line_clearance=clear,
        line_fraction=frac,
        line_escape=escape,
        extra={"centers": np.array(centers, dtype=float).reshape(-1, 2), "radii": np.array(radii, dtype=float)},
    )
    env._scenario = scenario  # the straight action and the witness search read it
    return scenario


def _trajectory_q(env, action, start, goal):
    trajectory, _, _, _ = env.plan(action, start, goal)
    return None if trajectory is None else trajectory.sample(SERVO_PERIOD).q


def _search_witness(env, rng, start, goal, centers, radii):
    task = env.task
    base = start + (np.arange(1, env.n_vias + 1)[:, None] / (env.n_vias + 1)) * (goal - start)
    offsets = task.detour_offsets(env.frame.half_range, env.frame.via_range)
    candidates = [env.encode(base + offset, start, goal) for offset in offsets]
    polylines = np.array([np.vstack([start, env.decode(a, start, goal)[0], goal]) for a in candidates])
    screen = task.polyline_clearance(polylines, centers, radii)

    def clearance_of(action):
        q = _trajectory_q(env, action, start, goal)
        return -math.inf if q is None else float(task.clearances(q, centers, radii).min())

    return task.find_witness(rng, candidates, screen, clearance_of)
