"""``RoboTraj/ViaPointArm-v0``: via points around spheres and boxes for a 6-7 joint arm."""

from __future__ import annotations

from ..robots import ARMS
from ..validation import choice, count_range, in_range
from ._arm_task import GOALS, ArmTask
from ._executors import COLLISION_CHECKS, arm_executors
from ._via_task import ViaPointEnv
from ._world import SimWorld

__all__ = ["COLLISION_CHECKS", "GOALS", "ViaPointArmEnv"]


class ViaPointArmEnv(ViaPointEnv):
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
    in the frames of :class:`ViaPoint2REnv` (``via_frame="line"`` default;
    ``"residual"`` offsets the heuristic's plan, which on these arms is the
    straight move, so it equals ``"line"``; ``"two_mode"`` needs two joints).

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
    default weights and options, ``duration_reference`` included; ``final_error`` is the tool distance in m for
    ``goal="position"``). Contacts of links other than those resting on the
    floor at home count as collisions (self and floor too).

    **Starting state**: start and goal within ``home +- 0.6`` rad (0.15 rad
    inside the limits, 0.6-1.4 rad apart, free of self and floor contact);
    with probability ``collision_share`` one obstacle sits on a link at a
    random instant of the straight move (so it collides, by at least 3 cm),
    the others beside the moving links, 3 cm clear of the straight move.
    Obstacles are placed and the straight move classified tick by tick
    (5 ms servo ticks) with capsule bounds of PyBullet's geometry
    (:mod:`._arm_geometry`: inner capsules prove the 3 cm penetration, outer
    ones the 3 cm clearance; PyBullet only for the arm's own contacts the
    capsules cannot rule out), so the verdict is the one PyBullet's
    kinematic run gives; a draw they cannot decide is drawn again, and
    PyBullet classifies the last draw when none is decided. The straight
    move has fixed reference settings (this env's defaults: 2 via points,
    ``lspb_via``, half the speed limits, 4 rad/s^2), so the episode drawn
    for a seed depends on the seed, the robot, ``goal``, ``n_obstacles``
    and ``collision_share`` only, not on the action settings. A detour is
    looked for in the env's own action space (four random common offsets
    of the via points, all four always drawn, so the random stream does not
    depend on which one works), checked conservatively (outer capsules
    clear of every obstacle, the floor and each other, coarse ticks first),
    and kept in ``env.unwrapped.scenario.witness`` when found: a reported
    witness succeeds in PyBullet's kinematic run; unlike the 2R task an
    episode is not guaranteed to have one.
    ``options``: ``"start"``,
    ``"goal"`` (rad), ``"obstacles"`` (list of ``{"kind": "sphere",
    "position": (x, y, z), "radius": r}`` or ``{"kind": "box", "position":
    ..., "half_extents": ...}``), ``"blocked"`` (bool).

    **Arguments**: ``robot="kuka_iiwa"``, ``goal="joints"``, ``n_vias=2``,
    ``planner="lspb_via"``, ``via_frame="line"``, ``via_range=0.5``,
    ``duration_action=False``, ``physics=True``, ``collision_check="analytic"``
    (with ``physics=False``: ideal tracking checked by the capsules,
    conservatively: a contact is reported where an outer capsule touches
    an obstacle or the floor, so no contact PyBullet's kinematic run sees
    is missed and the first contact is never later than its, but one may
    be reported while the meshes are still up to the outer capsules'
    looseness apart (tolerance in :mod:`._arm_geometry`); self contacts are
    PyBullet's, asked where the capsules cannot rule them out; clearances
    never above PyBullet's; ``"pybullet"``: PyBullet's kinematic run; obstacle
    keys the slots), ``n_obstacles=(1, 3)``,
    ``collision_share=0.5``, ``speed_fraction=0.5`` (of the URDF speeds,
    at most 2 rad/s), ``max_acceleration=4.0``, ``goal_tolerance=0.05``
    (rad), ``position_tolerance=0.02`` (m), ``reward_weights=None``,
    ``control="position"``, ``return_log=False``, ``render_mode``,
    ``render_size=(320, 240)``.

    **Version History**

    * v0, issue K: as :class:`ViaPoint2REnv`'s (episodes independent of the
      action settings, the duration entry on ``[T_min, 3 T_min]``, the same
      ``info`` keys on every step, ``max_episode_steps=1`` in the spec); the
      witness search always draws its four directions. Later in issue K
      (item 5): episodes are drawn with capsule bounds (obstacles placed
      from numpy kinematics, endpoints and the straight move classified by
      the capsules, PyBullet asked only where they cannot decide), so the
      episodes of a seed changed: a draw the capsules cannot classify by
      the 3 cm margin is given up like an undecided one (PyBullet classifies
      the last draw when none is decided); the observed line clearance is
      the outer capsules' (at most a few cm below PyBullet's); obstacles
      reach PyBullet only when it is used with them;
      ``collision_check`` added. Then (still item 5) obstacles are placed so
      that the capsules decide them (a blocker penetrates an inner capsule
      by the margin, another is redrawn until the outer capsules clear it
      by the margin), so the episodes of a seed changed again; the analytic
      check became conservative for obstacles and the floor (outer
      capsules: never a missed contact, maybe an early one) and the
      witness is checked by the capsules alone. Then (item 5 again) each
      obstacle is the first that passes of a batch of candidate places
      drawn at once (a blocker on the side of its link away from where
      that link is at both ends), so the episodes of a seed changed again.
      Then (item 5) cheaper checks with the same draw, random stream and
      decision rule: a self pair of capsules is evaluated only where its
      travel bound can reach zero, a blocker's candidates are checked at
      the ends only when they penetrate, and a draw is given up at its
      first obstacle that fails.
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
        collision_check: str = "analytic",
        n_obstacles=(1, 3),
        collision_share: float = 0.5,
        speed_fraction: float = 0.5,
        max_acceleration=4.0,
        goal_tolerance: float = 0.05,
        position_tolerance: float = 0.02,
        reward_weights=None,
        duration_reference: str = "absolute",
        control: str = "position",
        return_log: bool = False,
        render_mode: str | None = None,
        render_size=(320, 240),
    ):
        choice("robot", robot, ARMS)
        choice("goal", goal, GOALS)
        n_obstacles = count_range("n_obstacles", n_obstacles, 1, 3)
        collision_share = in_range("collision_share", collision_share, 0.0, 1.0)
        choice("collision_check", collision_check, COLLISION_CHECKS)
        world = SimWorld(robot, gui=render_mode == "human", sim_options={"control": control})
        task = ArmTask(
            world,
            goal_kind=goal,
            n_obstacles=n_obstacles,
            collision_share=collision_share,
            goal_tolerance=goal_tolerance,
            position_tolerance=position_tolerance,
        )
        self._setup_via_task(
            task.robot,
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
        self.arm_name, self.goal_kind, self.model = robot, goal, task.model
        self.physics, self.collision_check = bool(physics), collision_check
        self._compose(task, world, *arm_executors(task, physics=self.physics, collision_check=collision_check))
