"""``RoboTraj/SequentialVia2R-v0``: the ViaPoint2R task, one via point per step."""

from __future__ import annotations

from ..validation import choice, in_range, integer, positive
from ._executors import COLLISION_CHECKS, planar_executors
from ._planar_task import OBSTACLE_RADII, planar_task
from ._sequential import (
    MAX_SEGMENTS,
    SEQUENTIAL_PLANNERS,
    SEQUENTIAL_REWARD_WEIGHTS,
    SequentialViaEnv,
    sequential_info_keys,
)
from ._world import SimWorld
from .via_point_2r import planar_arm

__all__ = ["MAX_SEGMENTS", "SEQUENTIAL_REWARD_WEIGHTS", "SequentialVia2REnv", "sequential_info_keys"]


class SequentialVia2REnv(SequentialViaEnv):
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
      Copies (``deepcopy``, ``pickle``, ``cloudpickle``) are independent
      envs in the same state (before, they failed or shared the original's
      PyBullet client); ``save_state`` / ``restore_state`` /
      ``remove_state``, ``evaluate_actions`` and a public ``scenario`` and
      ``world`` are new.
    """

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
        choice("planner", planner, SEQUENTIAL_PLANNERS, hint="lspb_via cannot start from a moving state")
        choice("collision_check", collision_check, COLLISION_CHECKS)
        max_step, snap_radius = positive("max_step", max_step), positive("snap_radius", snap_radius)
        max_segments = integer("max_segments", max_segments, low=1)
        choice("render_mode", render_mode, self.metadata["render_modes"], none_ok=True)
        speed_fraction = in_range("speed_fraction", speed_fraction, 0.0, 1.0, low_open=True)
        robot = planar_arm()
        # Episodes are ViaPoint2R's: the same world settings and seed give the same start, goal and obstacles.
        task = planar_task(
            robot, n_obstacles, obstacle_radii, collision_share, goal_tolerance=goal_tolerance, extra_features=1
        )
        world = SimWorld(robot, gui=render_mode == "human", sim_options={"control": control})
        self.physics, self.collision_check = bool(physics), collision_check
        self._setup_sequential(
            robot,
            task,
            world,
            planar_executors(world, robot, physics=self.physics, collision_check=collision_check),
            planner=planner,
            max_step=max_step,
            snap_radius=snap_radius,
            max_segments=max_segments,
            via_range=via_range,
            duration_action=duration_action,
            speed_fraction=speed_fraction,
            max_acceleration=max_acceleration,
            reward_weights=reward_weights,
            return_log=return_log,
            render_mode=render_mode,
            render_size=render_size,
        )
