"""``RoboTraj/ViaPoint2R-v0``: choose via points that take a planar 2R arm around obstacles (Fig. 7.10)."""

from __future__ import annotations

import math

from ..chapter import EXAMPLE_7_1_ARM
from ..robots import Planar2R
from ..validation import choice
from ._executors import COLLISION_CHECKS, planar_executors
from ._planar_task import OBSTACLE_RADII, planar_task
from ._via_task import ViaPointEnv
from ._world import SimWorld

__all__ = ["PLANAR_JOINT_LIMITS", "ViaPoint2REnv", "planar_arm"]

#: Joint limits (rad) of the envs' 2R arm: joint 1 half a turn either way,
#: joint 2 short of folding onto link 1 (149 deg).
PLANAR_JOINT_LIMITS = ((-math.pi, math.pi), (-2.6, 2.6))


def planar_arm() -> Planar2R:
    """Example 7.1's arm (two 1 m links, 20 N m, 3 rad/s) with :data:`PLANAR_JOINT_LIMITS`."""
    return Planar2R(**EXAMPLE_7_1_ARM, joint_limits=PLANAR_JOINT_LIMITS)


class ViaPoint2REnv(ViaPointEnv):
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

    **Action space**: ``Box(-1, 1, (2 * n_vias + 2 * two_mode + duration_action,), float32)``

    ==================  ==========================================================
    entries             meaning
    ==================  ==========================================================
    ``2k, 2k + 1``      via point k (joint 1, joint 2). ``via_frame="line"``:
                        offset from the point k / (n_vias + 1) of the straight
                        line start -> goal by ``a * via_range * (hi - lo) / 2``
                        (zero action = straight move); ``"absolute"``: ``a``
                        maps linearly onto ``[lo, hi]``; ``"residual"``:
                        offset from the heuristic's via point k by the same
                        unit (zero action = the heuristic's plan, the rule of
                        :func:`~robotraj_gym.rl.baselines.heuristic_action`
                        searched over the whole joint range). Clipped to the
                        limits.
    ``two_mode``        ``via_frame="two_mode"`` puts two entries first: the
                        side (``< 0`` right of the straight line, ``>= 0``
                        left, in the joint plane scaled by the unit) and the
                        size ``(a + 1) / 2`` (0 to 1 unit) of a common shift of
                        every via point along that side's normal; the via
                        entries above follow as corrections in the line frame.
                        Size 0 is the straight move on either side.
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

    ``info["reward_terms"]`` holds every term. Two options are off by
    default: ``reward_weights={"clearance": w}`` charges ``w`` times how far
    (0 to 1) the run came inside 0.1 m of an obstacle (a dense version of
    the collision penalty), and ``duration_reference="straight"`` charges the
    duration as ``T / T_straight - 1`` (per unit, instead of per second),
    ``T_straight`` the straight move's duration at the nominal timing.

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
    ``"quintic_via"``, ``"scurve"``: jerk-limited, stopping at every via
    point, jerk limit ``max_acceleration / 0.1 s``), ``via_frame="line"``, ``via_range=1.0``,
    ``duration_action=False``, ``duration_reference="absolute"``, ``physics=True`` (``False``: ideal tracking,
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

    * v0, issue L: ``via_frame="residual"`` and ``"two_mode"``, the
      ``"clearance"`` reward weight (default 0) and ``duration_reference``
      (default ``"absolute"``) are new; ``reward_terms`` gains the key
      ``"clearance"``. The defaults and their episodes are unchanged.

    * v0, issue N: ``planner="scurve"`` (jerk-limited segments, at rest on
      every via point) joins the planners; the defaults are unchanged.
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
      Copies (``deepcopy``, ``pickle``, ``cloudpickle``) are independent
      envs in the same state (before, they failed or shared the original's
      PyBullet client); ``save_state`` / ``restore_state`` /
      ``remove_state``, ``evaluate_actions`` and a public ``scenario`` and
      ``world`` are new.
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
        duration_reference: str = "absolute",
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
            duration_reference=duration_reference,
            goal_tolerance=goal_tolerance,
            return_log=return_log,
            render_mode=render_mode,
            render_size=render_size,
        )
        choice("collision_check", collision_check, COLLISION_CHECKS)
        self.physics = bool(physics)
        self.collision_check = collision_check
        task = planar_task(robot, n_obstacles, obstacle_radii, collision_share, goal_tolerance=goal_tolerance)
        world = SimWorld(robot, gui=render_mode == "human", sim_options={"control": control})
        self._compose(
            task, world, *planar_executors(world, robot, physics=self.physics, collision_check=collision_check)
        )
