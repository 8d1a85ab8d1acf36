"""Cartesian-space straight lines (chapter section 7.6) and their three hazards (section 7.2).

:func:`cartesian_line` runs LSPB (eqs. 7.6-7.9, :func:`lspb`) on X, Y, Z and
on the orientation, samples the result every servo period, and solves the
inverse kinematics at every tick, warm-started from the previous tick. The
:class:`CartesianPlan` it returns carries the Cartesian samples, the joint
samples, a joint-space :class:`Trajectory` through them (so a simulator can
execute it) and a :class:`PathReport` that measures the chapter's dangers:

* Fig. 7.2, near a singularity: peak joint speed (joint and time), whether a
  joint velocity limit is exceeded, minimum manipulability;
* Fig. 7.3, outside the workspace: the first tick whose pose no
  configuration reaches, joint limits or not; planning goes on with the best
  effort and the plan is marked infeasible;
* joint limits: the first tick the tracked configuration cannot follow
  because a joint is pinned at its limit although the pose is in reach.
  The planner then solves that pose globally (``robot.ik_endpoint``); when
  another configuration reaches it the path goes on from there and the jump
  is reported as a configuration change (Fig. 7.4), otherwise the ticks stay
  unreached and the plan infeasible;
* Fig. 7.4, configuration change: the IK branch changes along the path.

:func:`compare_joint_cartesian` plans the same endpoints in joint space too,
the chapter's rule of thumb side by side.

Choices this module makes (the chapter leaves them open):

* **Poses** follow the robot's ``task``: ``"planar"`` robots (the 2R) take
  ``(x, y)``, ``"spatial"`` robots a 4 x 4 homogeneous transform.
* **Straightness.** ``acc`` and ``v_max`` are magnitudes *along the line*
  (m/s^2, m/s). Each axis gets its component, ``acc * |dx_i| / L``, so every
  position axis blends for the same time and the tool stays on the segment
  (one shared magnitude per axis would bend the path, as Example 7.1's two
  joints blend for different times). A scalar is used for the orientation
  axes too (rad/s^2, rad/s); a pair ``(linear, angular)`` separates them.
* **Orientation.** ``"rpy"``: LSPB on roll, pitch, yaw (scipy's extrinsic
  ``"xyz"``, R = Rz(yaw) Ry(pitch) Rx(roll)), each goal angle taken within pi
  of the start one; the path in rotation space is not the shortest. The
  angular ``acc`` and ``v_max`` bound the angle that turns most; the others
  get the share ``|d_i| / max |d|`` of it, so the three angles blend and
  cruise for the same times (a shared ``v_max`` would make a move with
  unequal angle changes infeasible for every speed, as the LSPB of the
  smaller turn could not cruise that fast in the same ``tf``).
  ``"quaternion"``: LSPB on the rotation angle from 0 to the angle between
  the two orientations, and a slerp by the fraction reached: a geodesic.
* **Joint velocities** at the ticks come from the Jacobian, ``qd = J^+ [v;
  omega]`` (exact for the path being followed, finite even next to a
  singularity, and unaffected by a branch jump between two ticks); at ticks
  the arm cannot reach, from central finite differences of the best-effort
  configurations. The joint trajectory is the piecewise cubic Hermite
  through the (q, qd) of every tick.
* **Branch changes.** Robots with a ``branch(q)`` method (the 2R: elbow up
  or down) report a change of label; for every robot a step of more than
  :data:`BRANCH_JUMP` rad of any joint between two ticks is a jump to
  another IK solution (at the 5 ms servo period that is 100 rad/s, far above
  any joint's velocity limit, so a continuous fast motion is not mistaken
  for it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation, Slerp

from ..validation import finite, positive, positive_array, rigid_transform
from .errors import InfeasibleTrajectoryError, format_pair
from .lspb import lspb
from .polynomial import cubic_coefficients
from .results import HermiteTrajectory, LSPBTrajectory
from .trajectory import SERVO_PERIOD, FloatArray, Samples, Trajectory

__all__ = [
    "BRANCH_JUMP",
    "HAZARDS",
    "BranchChange",
    "CartesianPlan",
    "CartesianSamples",
    "JointLimitHit",
    "JointSpacePlan",
    "PathReport",
    "PlanComparison",
    "VelocityExcess",
    "WorkspaceExit",
    "cartesian_line",
    "compare_joint_cartesian",
]

#: A joint step larger than this between two ticks (rad) is a jump to
#: another IK solution.
BRANCH_JUMP = 0.5

#: The hazards of Cartesian paths: the chapter's three with their figures,
#: and the joint limits the chapter's figures leave out.
HAZARDS = {"singularity": "Fig. 7.2", "workspace": "Fig. 7.3", "branch": "Fig. 7.4", "joint_limit": "joint limits"}

# While the tracked configuration is pinned at a joint limit, a global IK
# solve is tried at the first such tick and again every this many ticks.
_RETRY_TICKS = 25

_ORIENTATIONS = ("rpy", "quaternion")
_RPY_NAMES = ("roll", "pitch", "yaw")
_EULER = "xyz"  # extrinsic x, then y, then z: roll, pitch, yaw
# a speed counts as over its limit beyond this relative rounding
_LIMIT_RTOL = 1e-9

# A robot model: any object with the robot interface of robotraj_gym.robots
# (task, n_joints, velocity_limits, fk, jacobian, ik_endpoint, ik_track).
# Its Protocol lives in robots, a layer above planning that planning may not
# import, and the interface is checked at run time (_check_robot).
_Robot = Any


# ---------------------------------------------------------------- value types
@dataclass(frozen=True, eq=False)
class CartesianSamples:
    """The tool path on the servo grid.

    ``position``, ``velocity``, ``acceleration`` are ``(N, d)`` with d = 2
    for planar robots and 3 for spatial ones. ``orientation`` (a
    :class:`~scipy.spatial.transform.Rotation` of N rotations) and
    ``angular_velocity`` ``(N, 3)`` (world axes) are None for planar robots;
    ``rpy`` holds the planned roll, pitch, yaw in ``"rpy"`` mode.
    """

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    orientation: Rotation | None = None
    angular_velocity: FloatArray | None = None
    rpy: FloatArray | None = None

    def poses(self) -> FloatArray:
        """The poses the robot is asked for: ``(N, 2)`` positions for planar
        robots, ``(N, 4, 4)`` homogeneous transforms for spatial ones."""
        if self.orientation is None:
            return self.position
        out = np.zeros((self.t.size, 4, 4))
        out[:, :3, :3] = self.orientation.as_matrix().reshape(-1, 3, 3)
        out[:, :3, 3] = self.position
        out[:, 3, 3] = 1.0
        return out

    def twist(self) -> FloatArray:
        """The velocity the Jacobian maps to: ``(N, 2)`` or ``(N, 6)`` = [v, omega]."""
        if self.angular_velocity is None:
            return self.velocity
        return np.concatenate([self.velocity, self.angular_velocity], axis=1)


@dataclass(frozen=True)
class VelocityExcess:
    """The first tick at which a joint is asked to move faster than its limit."""

    index: int
    time: float
    joint: int
    speed: float
    limit: float


@dataclass(frozen=True)
class WorkspaceExit:
    """The first tick the arm cannot reach; ``error`` is the IK residual there
    (m for the 2R: how far outside the annulus; (m, rad) for URDF arms)."""

    index: int
    time: float
    position: tuple[float, ...]
    error: Any
    n_outside: int


@dataclass(frozen=True)
class JointLimitHit:
    """The first tick at which the tracked configuration is stopped by a joint limit.

    The pose there is in reach (a configuration reaches it once the limits
    are ignored), but ``joint`` would have to pass ``limit`` (rad). When
    another configuration reaches the pose within the limits, the path goes
    on from it (``resolved``: a configuration change, reported as the
    plan's ``branch_change``); ``n_unreached`` ticks stayed unreached.
    """

    index: int
    time: float
    joint: int
    limit: float
    resolved: bool
    n_unreached: int


@dataclass(frozen=True)
class BranchChange:
    """The first tick at which the IK solution changes branch.

    ``before``/``after`` are the branch labels (None for robots without
    them); ``jump`` is the largest joint step between the two ticks (rad),
    at ``joint``.
    """

    index: int
    time: float
    before: str | None
    after: str | None
    joint: int
    jump: float


@dataclass(frozen=True)
class PathReport:
    """What a planned move asks of the arm, and which of the chapter's hazards it meets.

    Attributes
    ----------
    space : str
        ``"cartesian"`` or ``"joint"``: how the move was planned.
    duration : float
    peak_speed, peak_speed_joint, peak_speed_time
        The largest joint speed (rad/s), its joint and time, over the ticks
        the arm reaches.
    velocity_excess : VelocityExcess or None
        The first tick a joint exceeds its velocity limit.
    min_manipulability, min_manipulability_time
        The smallest ``sqrt(det(J J^T))`` along the move and when.
    workspace_exit : WorkspaceExit or None
        The first tick outside the workspace: no configuration reaches it,
        joint limits or not.
    branch_change : BranchChange or None
        The first change of IK branch (always None for joint-space plans,
        which move between branches continuously).
    max_line_deviation : float
        Largest distance of the tool from the straight segment between the
        endpoints (about zero for a Cartesian plan, what a joint-space plan
        gives up).
    joint_limit : JointLimitHit or None
        The first tick the tracked configuration is pinned at a joint limit
        although the pose is in reach.

    Joint indices count from 0; :meth:`summary` prints them from 1.
    """

    space: str
    duration: float
    peak_speed: float
    peak_speed_joint: int
    peak_speed_time: float
    velocity_excess: VelocityExcess | None
    min_manipulability: float
    min_manipulability_time: float
    workspace_exit: WorkspaceExit | None
    branch_change: BranchChange | None
    max_line_deviation: float
    joint_limit: JointLimitHit | None = None

    @property
    def feasible(self) -> bool:
        """True when every tick is reached (within the joint limits)."""
        return self.workspace_exit is None and (self.joint_limit is None or self.joint_limit.n_unreached == 0)

    @property
    def velocity_limit_exceeded(self) -> bool:
        return self.velocity_excess is not None

    @property
    def hazards(self) -> tuple[str, ...]:
        """The chapter's hazards this move meets: names from :data:`HAZARDS`.

        A path that leaves the workspace is reported as exactly that
        (``("workspace",)``): its joint motion near and past the boundary is
        a best effort, not a plan, and the boundary of a 2R's workspace is
        itself singular, so speeds and branches there say nothing more.
        """
        if self.workspace_exit is not None:
            return ("workspace",)
        found = []
        if self.velocity_excess is not None:
            found.append("singularity")
        if self.joint_limit is not None:
            found.append("joint_limit")
        if self.branch_change is not None:
            found.append("branch")
        return tuple(found)

    def summary(self) -> str:
        """A few lines for a terminal or a figure caption."""
        lines = [
            f"{self.space}-space move, {self.duration:.3g} s",
            f"  peak joint speed {self.peak_speed:.3g} rad/s (joint {self.peak_speed_joint + 1} "
            f"at t = {self.peak_speed_time:.3f} s)",
            f"  min manipulability {self.min_manipulability:.3g} at t = {self.min_manipulability_time:.3f} s",
            f"  max distance from the straight line {self.max_line_deviation:.3g} m",
        ]
        if self.velocity_excess:
            v = self.velocity_excess
            lines.append(
                f"  joint {v.joint + 1} at {v.speed:.3g} rad/s exceeds its limit {v.limit:.3g} at t = {v.time:.3f} s"
            )
        if self.workspace_exit:
            w = self.workspace_exit
            lines.append(f"  leaves the workspace at t = {w.time:.3f} s ({w.n_outside} ticks unreachable)")
        if self.joint_limit:
            h = self.joint_limit
            then = (
                "another configuration reaches the path from there"
                if h.resolved
                else f"{h.n_unreached} ticks unreached"
            )
            lines.append(
                f"  joint {h.joint + 1} is pinned at its limit {h.limit:.6g} rad at t = {h.time:.3f} s "
                f"though the pose is in reach; {then}"
            )
        if self.branch_change:
            b = self.branch_change
            change = (
                f"{b.before} -> {b.after}" if b.before or b.after else f"a {b.jump:.3g} rad jump of joint {b.joint + 1}"
            )
            lines.append(f"  changes IK branch ({change}) at t = {b.time:.3f} s")
        lines.append(f"  hazards: {', '.join(f'{h} ({HAZARDS[h]})' for h in self.hazards) or 'none'}")
        return "\n".join(lines)

    __str__ = summary


@dataclass(frozen=True, eq=False)
class _PlannedMove:
    robot: _Robot
    cartesian: CartesianSamples
    joints: Samples
    trajectory: Trajectory
    report: PathReport
    space: ClassVar[str] = ""

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def feasible(self) -> bool:
        return self.report.feasible

    def require_feasible(self) -> _PlannedMove:
        """Return self, or raise :class:`InfeasibleTrajectoryError` when some
        tick is unreachable (call this before executing the plan)."""
        exit_ = self.report.workspace_exit
        hit = self.report.joint_limit
        if exit_ is None and hit is not None and hit.n_unreached:
            raise InfeasibleTrajectoryError(
                f"the {self.space}-space path is stopped by a joint limit at t = {hit.time:.4g} s "
                f"(tick {hit.index}): joint {hit.joint + 1} is pinned at {hit.limit:.6g} rad though the pose "
                f"is in reach, and no configuration within the limits carries the path on; "
                f"{hit.n_unreached} ticks are unreached",
                quantity="joint position",
                asked=hit.limit,
                bound=hit.limit,
                kind="maximum",
                joint=hit.joint,
            )
        if exit_ is None:
            return self
        residual = float(np.max(exit_.error))
        raise InfeasibleTrajectoryError(
            f"the {self.space}-space path leaves the workspace at t = {exit_.time:.4g} s "
            f"(tick {exit_.index}, target {np.round(exit_.position, 6).tolist()}, IK residual {residual:.3g}); "
            f"{exit_.n_outside} ticks are unreachable",
            quantity="ik residual",
            asked=residual,
            bound=0.0,
            kind="maximum",
        )


@dataclass(frozen=True, eq=False)
class CartesianPlan(_PlannedMove):
    """A straight line planned in Cartesian space (:func:`cartesian_line`).

    Attributes
    ----------
    robot
        The robot it was planned for.
    cartesian : CartesianSamples
        The planned tool path on the servo grid.
    joints : Samples
        The IK solution at every tick (``q``), joint velocities from the
        Jacobian (``qd``) and the accelerations of :attr:`trajectory`.
    trajectory : HermiteTrajectory
        Piecewise cubic Hermite through ``joints`` (one piece per tick).
    report : PathReport
    path : LSPBTrajectory
        The LSPB on the Cartesian axes, named by :attr:`axes`.
    axes : tuple of str
    reached : numpy.ndarray of bool
        Per tick: whether the IK reached the pose (False where the joint
        samples are a best effort).
    """

    path: LSPBTrajectory | None = None
    axes: tuple[str, ...] = ()
    reached: npt.NDArray[np.bool_] | None = None
    space: ClassVar[str] = "cartesian"


@dataclass(frozen=True, eq=False)
class JointSpacePlan(_PlannedMove):
    """The same endpoints planned in joint space (one LSPB per joint).

    ``cartesian`` is where the tool actually goes (forward kinematics of the
    samples, tool velocity ``J qd``, acceleration by finite differences).
    """

    space: ClassVar[str] = "joint"


@dataclass(frozen=True, eq=False)
class PlanComparison:
    """One move planned both ways (:func:`compare_joint_cartesian`)."""

    cartesian: CartesianPlan
    joint: JointSpacePlan

    def table(self) -> str:
        """The two reports side by side."""
        rows = [("", "Cartesian", "joint space")]
        for name, get in _COMPARISON_ROWS:
            rows.append((name, get(self.cartesian.report), get(self.joint.report)))
        width = [max(len(r[i]) for r in rows) for i in range(3)]
        return "\n".join(f"{r[0]:<{width[0]}}  {r[1]:>{width[1]}}  {r[2]:>{width[2]}}" for r in rows)

    __str__ = table


_Event = TypeVar("_Event", VelocityExcess, WorkspaceExit, BranchChange, JointLimitHit)


def _fmt_event(event: _Event | None, what: Callable[[_Event], str]) -> str:
    return "no" if event is None else f"{what(event)} at {event.time:.3f} s"


_COMPARISON_ROWS: tuple[tuple[str, Callable[[PathReport], str]], ...] = (
    ("duration (s)", lambda r: f"{r.duration:.3f}"),
    ("peak joint speed (rad/s)", lambda r: f"{r.peak_speed:.3g} (joint {r.peak_speed_joint + 1})"),
    ("velocity limit exceeded", lambda r: _fmt_event(r.velocity_excess, lambda v: f"joint {v.joint + 1}")),
    ("min manipulability", lambda r: f"{r.min_manipulability:.3g}"),
    ("leaves the workspace", lambda r: _fmt_event(r.workspace_exit, lambda w: "yes")),
    ("stopped by a joint limit", lambda r: _fmt_event(r.joint_limit, lambda h: f"joint {h.joint + 1}")),
    ("IK branch change", lambda r: _fmt_event(r.branch_change, lambda b: "yes")),
    ("max distance from the line (m)", lambda r: f"{r.max_line_deviation:.3g}"),
    ("hazards", lambda r: ", ".join(r.hazards) or "none"),
)


# ---------------------------------------------------------------- endpoints
@dataclass(frozen=True)
class _Endpoint:
    position: FloatArray
    rotation: Rotation | None
    native: FloatArray  # what the robot's IK takes


_ROBOT_NEEDS = ("task", "n_joints", "velocity_limits", "fk", "jacobian", "ik_endpoint", "ik_track")


def _check_robot(robot: _Robot) -> None:
    missing = [name for name in _ROBOT_NEEDS if not hasattr(robot, name)]
    if missing:
        raise TypeError(
            f"robot {type(robot).__name__} lacks {', '.join(missing)} of the robot interface (see robotraj_gym.robots)"
        )
    if robot.task not in ("planar", "spatial"):
        raise ValueError(f"robot.task must be 'planar' or 'spatial', got {robot.task!r}")


def _endpoint(robot: _Robot, pose: npt.ArrayLike, name: str) -> _Endpoint:
    if robot.task != "planar":
        arr = rigid_transform(name, pose)
        return _Endpoint(arr[:3, 3].copy(), Rotation.from_matrix(arr[:3, :3]), arr.copy())
    arr = finite(name, pose)
    if arr.shape != (2,):
        raise ValueError(
            f"{name} must be a planar position (x, y) of shape (2,) for {type(robot).__name__}, got shape {arr.shape}"
        )
    return _Endpoint(arr.copy(), None, arr.copy())


# ------------------------------------------------------------ the LSPB axes
def _split_magnitude(value: npt.ArrayLike | None, name: str) -> tuple[float, float] | tuple[None, None]:
    """(linear, angular) from a scalar or a pair; (None, None) when not given."""
    if value is None:
        return None, None
    arr = finite(name, value)
    if arr.ndim == 0:
        arr = np.array([arr, arr])
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a scalar or a pair (linear, angular), got shape {arr.shape}")
    positive_array(name, arr, what="a magnitude")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True)
class _Axes:
    names: tuple[str, ...]
    start: FloatArray
    goal: FloatArray
    n_position: int
    length: float


def _orientation_axes(a: _Endpoint, b: _Endpoint, orientation: str) -> tuple[tuple[str, ...], FloatArray, FloatArray]:
    if a.rotation is None or b.rotation is None:
        return (), np.zeros(0), np.zeros(0)
    if orientation == "rpy":
        start = a.rotation.as_euler(_EULER)
        turn = b.rotation.as_euler(_EULER) - start
        goal = start + (turn + np.pi) % (2.0 * np.pi) - np.pi  # each angle within pi
        return _RPY_NAMES, start, goal
    angle = float(np.linalg.norm((a.rotation.inv() * b.rotation).as_rotvec()))
    return ("angle",), np.zeros(1), np.array([angle])


def _axes(a: _Endpoint, b: _Endpoint, orientation: str) -> _Axes:
    d = a.position.size
    names, r0, r1 = _orientation_axes(a, b, orientation)
    position_names = ("x", "y", "z")[:d]
    return _Axes(
        position_names + tuple(names),
        np.concatenate([a.position, r0]),
        np.concatenate([b.position, r1]),
        d,
        float(np.linalg.norm(b.position - a.position)),
    )


def _axis_magnitudes(axes: _Axes, value: npt.ArrayLike | None, name: str) -> FloatArray | None:
    """Per-axis magnitudes for lspb: the line's share on x, y, z (so every
    position axis blends for the same time), the angular value on the rest."""
    linear, angular = _split_magnitude(value, name)
    if linear is None or angular is None:
        return None
    d = axes.n_position
    out = np.empty(axes.start.size)
    out[:d] = linear * _shares(np.abs(axes.goal[:d] - axes.start[:d]), axes.length)
    turns = np.abs(axes.goal[d:] - axes.start[d:])
    out[d:] = angular * _shares(turns, float(turns.max(initial=0.0)))
    return out


def _shares(delta: FloatArray, whole: float) -> FloatArray:
    """Each axis's part ``delta / whole`` of a magnitude, so all blend for the
    same time; a still axis takes the whole (any positive value plans it)."""
    share: FloatArray = np.where(delta > 0, delta / max(whole, 1e-300), 1.0)
    return share


def _plan_axes(axes: _Axes, tf: float | None, acc: npt.ArrayLike | None, v_max: npt.ArrayLike | None) -> LSPBTrajectory:
    acc_axes = _axis_magnitudes(axes, acc, "acc")
    v_axes = _axis_magnitudes(axes, v_max, "v_max")
    try:
        return lspb(axes.start, axes.goal, tf=tf, acc=acc_axes, v_max=v_axes)
    except InfeasibleTrajectoryError as exc:
        raise _in_path_terms(exc, axes) from None


def _in_path_terms(exc: InfeasibleTrajectoryError, axes: _Axes) -> InfeasibleTrajectoryError:
    """The LSPB error of one axis restated for the line (or the orientation angle)."""
    j = exc.joint if exc.joint is not None else 0
    d = axes.n_position
    if j >= d:
        return _in_turn_terms(exc, axes, j)
    scale = axes.length / abs(axes.goal[j] - axes.start[j])  # axis share -> whole line
    asked, bound = exc.asked * scale, exc.bound * scale
    side = "below the minimum" if exc.kind == "minimum" else "above the maximum"
    unit = "m/s^2" if exc.quantity == "acceleration" else "m/s"
    asked_s, bound_s = format_pair(asked, bound)
    return InfeasibleTrajectoryError(
        f"linear {exc.quantity} {asked_s} {unit} is {side} {bound_s} {unit} for the "
        f"{axes.length:.6g} m straight line from {np.round(axes.start[:d], 6).tolist()} "
        f"to {np.round(axes.goal[:d], 6).tolist()}",
        quantity=exc.quantity,
        asked=asked,
        bound=bound,
        kind=exc.kind,
    )


def _in_turn_terms(exc: InfeasibleTrajectoryError, axes: _Axes, j: int) -> InfeasibleTrajectoryError:
    """The LSPB error of one orientation axis restated for the angle that turns most."""
    d = axes.n_position
    turns = np.abs(axes.goal[d:] - axes.start[d:])
    scale = float(turns.max()) / float(turns[j - d])  # axis share -> the largest turn
    asked, bound = exc.asked * scale, exc.bound * scale
    side = "below the minimum" if exc.kind == "minimum" else "above the maximum"
    unit = "rad/s^2" if exc.quantity == "acceleration" else "rad/s"
    asked_s, bound_s = format_pair(asked, bound)
    names = ", ".join(f"{name} {turn:.6g} rad" for name, turn in zip(axes.names[d:], turns, strict=True))
    return InfeasibleTrajectoryError(
        f"angular {exc.quantity} {asked_s} {unit} is {side} {bound_s} {unit} for the orientation's turn "
        f"({names}; the limit applies to the largest, the others get their share)",
        quantity=exc.quantity,
        asked=asked,
        bound=bound,
        kind=exc.kind,
    )


def _rpy_rates_to_omega(rpy: FloatArray, rates: FloatArray) -> FloatArray:
    """World angular velocity of R = Rz(yaw) Ry(pitch) Rx(roll) for angle rates."""
    _, pitch, yaw = rpy.T
    droll, dpitch, dyaw = rates.T
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    return np.stack([cy * cp * droll - sy * dpitch, sy * cp * droll + cy * dpitch, -sp * droll + dyaw], axis=1)


def _orientation_samples(
    a: _Endpoint, b: _Endpoint, axes: _Axes, s: Samples, orientation: str
) -> tuple[Rotation | None, FloatArray | None, FloatArray | None]:
    d = axes.n_position
    if a.rotation is None:
        return None, None, None
    if orientation == "rpy":
        rpy = s.q[:, d:]
        return Rotation.from_euler(_EULER, rpy), _rpy_rates_to_omega(rpy, s.qd[:, d:]), rpy.copy()
    total = float(axes.goal[d])
    n = s.t.size
    if total == 0.0:
        return Rotation.concatenate([a.rotation] * n), np.zeros((n, 3)), None
    fraction = np.clip(s.q[:, d] / total, 0.0, 1.0)
    turn = Slerp([0.0, 1.0], Rotation.concatenate([a.rotation, b.rotation]))(fraction)
    axis_world = a.rotation.apply((a.rotation.inv() * b.rotation).as_rotvec() / total)
    return turn, s.qd[:, d : d + 1] * axis_world, None


def _cartesian_samples(
    a: _Endpoint, b: _Endpoint, axes: _Axes, path: Trajectory, dt: float, orientation: str
) -> CartesianSamples:
    s = path.sample(dt)
    d = axes.n_position
    rot, omega, rpy = _orientation_samples(a, b, axes, s, orientation)
    return CartesianSamples(s.t, s.q[:, :d].copy(), s.qd[:, :d].copy(), s.qdd[:, :d].copy(), rot, omega, rpy)


# ----------------------------------------------------------------- IK, qd
@dataclass
class _Tracked:
    """The IK at every tick: configurations, reached flags, residuals, why a
    tick was missed (``IKStep.cause``; None when reached or not said), the
    joint at its limit, and the ticks a global solve moved to another
    configuration."""

    q: FloatArray
    reached: npt.NDArray[np.bool_]
    errors: list[Any]
    causes: list[str | None]
    joints: list[int | None]
    resolved: list[int]


def _global_solve(robot: _Robot, pose: FloatArray, seed: FloatArray, time: float) -> FloatArray | None:
    """The pose solved globally (the configuration nearest ``seed``), or None."""
    try:
        return np.asarray(robot.ik_endpoint(pose, q_seed=seed, what=f"the pose at t = {time:.4g} s"), dtype=float)
    except ValueError:  # WorkspaceError, IKError: no configuration within the limits
        return None


def _track(robot: _Robot, poses: FloatArray, q_start: FloatArray, t: FloatArray) -> _Tracked:
    """IK at every tick, each warm-started from the tick before.

    A tick the warm start cannot reach because a joint is pinned at its
    limit is solved globally; a configuration found that way carries the
    path on (a configuration change).
    """
    n = poses.shape[0]
    out = _Tracked(np.empty((n, robot.n_joints)), np.empty(n, dtype=bool), [], [], [], [])
    seed = q_start
    pinned_for = 0  # ticks in a row stopped by a joint limit
    for k in range(n):
        step = robot.ik_track(poses[k], seed)
        q, reached, cause = step.q, bool(step.reached), getattr(step, "cause", None)
        if not reached and cause == "joint_limit":
            if pinned_for % _RETRY_TICKS == 0:
                other = _global_solve(robot, poses[k], seed, float(t[k]))
                if other is not None:
                    q, reached = other, True
                    out.resolved.append(k)
            pinned_for = 0 if reached else pinned_for + 1
        else:
            pinned_for = 0
        out.q[k], out.reached[k] = q, reached
        out.errors.append(step.error)
        out.causes.append(cause)
        out.joints.append(getattr(step, "joint", None))
        seed = out.q[k]
    return out


def _joint_velocities(
    jacobians: FloatArray, twist: FloatArray, q: FloatArray, t: FloatArray, reached: npt.NDArray[np.bool_]
) -> FloatArray:
    """qd = J^+ [v; omega] where the arm reaches the path, finite differences elsewhere."""
    qd: FloatArray = np.einsum("kij,kj->ki", np.linalg.pinv(jacobians), twist)
    if not reached.all() and t.size > 1:
        qd[~reached] = np.gradient(q, t, axis=0)[~reached]
    return qd


def _manipulability(jacobians: FloatArray) -> FloatArray:
    gram = np.einsum("kij,klj->kil", jacobians, jacobians)
    w: FloatArray = np.sqrt(np.maximum(np.linalg.det(gram), 0.0))
    return w


def _hermite(t: FloatArray, q: FloatArray, qd: FloatArray) -> HermiteTrajectory:
    """Piecewise cubic through (q, qd) at every tick: position and velocity continuous."""
    tf = float(t[-1])
    if t.size == 1:  # a zero-length move
        coeffs = np.zeros((1, 4, q.shape[1]))
        coeffs[0, 0] = q[0]
        return HermiteTrajectory.construct_fast(np.array([0.0, 0.0]), coeffs, tf=tf, space="cartesian")
    T = np.diff(t)[:, None]
    coeffs = cubic_coefficients(q[:-1], q[1:], qd[:-1], qd[1:], T)
    return HermiteTrajectory.construct_fast(t.copy(), coeffs, tf=tf, space="cartesian")


def _joint_samples(trajectory: Trajectory, t: FloatArray, q: FloatArray, qd: FloatArray) -> Samples:
    return Samples(t, q, qd, trajectory.acceleration(t))


# ------------------------------------------------------------------ report
def _tool_positions(robot: _Robot, q: FloatArray) -> FloatArray:
    tool = np.asarray(robot.fk(q), dtype=float)
    return tool[..., :2] if robot.task == "planar" else tool[..., :3, 3]


def _distance_from_segment(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    ab = b - a
    length2 = float(ab @ ab)
    u = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    distance: FloatArray = np.linalg.norm(points - (a + u[:, None] * ab), axis=1)
    return distance


def _first_velocity_excess(
    speed: FloatArray, limits: FloatArray, t: FloatArray, valid: npt.NDArray[np.bool_]
) -> VelocityExcess | None:
    ratio = np.where(valid[:, None], speed / limits, 0.0)
    over = ratio > 1.0 + _LIMIT_RTOL
    if not over.any():
        return None
    k = int(np.argmax(over.any(axis=1)))
    j = int(np.argmax(ratio[k]))
    return VelocityExcess(k, float(t[k]), j, float(speed[k, j]), float(limits[j]))


def _out_of_reach(tracked: _Tracked) -> npt.NDArray[np.bool_]:
    """Ticks no configuration reaches (a robot that gives no cause: every tick missed)."""
    return np.array(
        [not r and c != "joint_limit" for r, c in zip(tracked.reached, tracked.causes, strict=True)], dtype=bool
    )


def _first_exit(tracked: _Tracked, t: FloatArray, positions: FloatArray) -> WorkspaceExit | None:
    outside = _out_of_reach(tracked)
    if not outside.any():
        return None
    k = int(np.argmax(outside))
    return WorkspaceExit(k, float(t[k]), tuple(positions[k].tolist()), tracked.errors[k], int(outside.sum()))


def _first_joint_limit(robot: _Robot, tracked: _Tracked, t: FloatArray) -> JointLimitHit | None:
    hits = [k for k, c in enumerate(tracked.causes) if c == "joint_limit"]
    if not hits:
        return None
    k = hits[0]
    j = tracked.joints[k]
    j = int(np.argmax(np.abs(tracked.q[k] - tracked.q[max(k - 1, 0)]))) if j is None else int(j)
    lo, hi = np.asarray(robot.joint_limits, dtype=float)[j]
    ref = tracked.q[k - 1, j] if k > 0 else tracked.q[k, j]
    limit = float(lo if abs(ref - lo) < abs(ref - hi) else hi)
    unreached = sum(1 for i in hits if not tracked.reached[i])
    return JointLimitHit(k, float(t[k]), j, limit, bool(tracked.resolved) and unreached == 0, unreached)


def _resolution_change(robot: _Robot, tracked: _Tracked, t: FloatArray) -> BranchChange | None:
    """The first configuration change made by a global solve, as a branch change."""
    if not tracked.resolved or tracked.resolved[0] == 0:
        return None
    k = tracked.resolved[0]
    label_of = getattr(robot, "branch", None)
    step = np.abs(tracked.q[k] - tracked.q[k - 1])
    j = int(np.argmax(step))
    before, after = (label_of(tracked.q[k - 1]), label_of(tracked.q[k])) if label_of else (None, None)
    return BranchChange(k, float(t[k]), before, after, j, float(step[j]))


def _first_branch_change(
    robot: _Robot, q: FloatArray, t: FloatArray, reached: npt.NDArray[np.bool_]
) -> BranchChange | None:
    label_of = getattr(robot, "branch", None)
    last_label = label_of(q[0]) if label_of else None
    for k in range(1, len(q)):
        step = np.abs(q[k] - q[k - 1])
        label = label_of(q[k]) if label_of else None
        both_reached = reached[k] and reached[k - 1]
        relabelled = label is not None and last_label is not None and label != last_label
        if both_reached and (relabelled or step.max() > BRANCH_JUMP):
            j = int(np.argmax(step))
            return BranchChange(k, float(t[k]), last_label, label, j, float(step[j]))
        last_label = label if label is not None else last_label
    return None


def _report(
    space: str,
    robot: _Robot,
    t: FloatArray,
    tracked: _Tracked,
    qd: FloatArray,
    jacobians: FloatArray,
    targets: FloatArray,
    a: _Endpoint,
    b: _Endpoint,
) -> PathReport:
    q, reached = tracked.q, tracked.reached
    speed = np.abs(qd)
    valid = reached if reached.any() else np.ones_like(reached)
    masked = np.where(valid[:, None], speed, -1.0)
    k, j = np.unravel_index(int(np.argmax(masked)), masked.shape)
    w = _manipulability(jacobians)
    kw = int(np.argmin(np.where(valid, w, np.inf)))
    deviation = _distance_from_segment(_tool_positions(robot, q), a.position, b.position)
    limits = np.asarray(robot.velocity_limits, dtype=float)
    return PathReport(
        space=space,
        duration=float(t[-1]),
        peak_speed=float(speed[k, j]),
        peak_speed_joint=int(j),
        peak_speed_time=float(t[k]),
        velocity_excess=_first_velocity_excess(speed, limits, t, valid),
        min_manipulability=float(w[kw]),
        min_manipulability_time=float(t[kw]),
        workspace_exit=_first_exit(tracked, t, targets),
        branch_change=_first_change(_first_branch_change(robot, q, t, reached), _resolution_change(robot, tracked, t)),
        max_line_deviation=float(deviation[valid].max()),
        joint_limit=_first_joint_limit(robot, tracked, t),
    )


def _first_change(*changes: BranchChange | None) -> BranchChange | None:
    found = [c for c in changes if c is not None]
    return min(found, key=lambda c: c.index) if found else None


# ---------------------------------------------------------------- planners
def cartesian_line(
    robot: _Robot,
    pose0: npt.ArrayLike,
    pose1: npt.ArrayLike,
    *,
    tf: float | None = None,
    acc: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    orientation: str = "rpy",
    dt: float = SERVO_PERIOD,
    elbow: str | None = None,
    q_seed: npt.ArrayLike | None = None,
    q_goal: npt.ArrayLike | None = None,
) -> CartesianPlan:
    """A straight line from ``pose0`` to ``pose1`` planned in Cartesian space.

    Parameters
    ----------
    robot
        Any object with the robot interface of :mod:`robotraj_gym.robots`
        (:class:`~robotraj_gym.robots.Planar2R`, a ``load_arm`` arm).
    pose0, pose1
        ``(x, y)`` for a planar robot, 4 x 4 transforms for a spatial one.
    tf, acc, v_max
        Exactly two, as for :func:`lspb`. ``acc``/``v_max`` are magnitudes
        along the line (m/s^2, m/s), used for the orientation angles too
        (rad/s^2, rad/s) unless given as a pair ``(linear, angular)``.
    orientation : {"rpy", "quaternion"}
        LSPB on roll, pitch, yaw (the chapter's way), or on the rotation
        angle with a slerp between the two orientations. Ignored by planar
        robots, whose orientation is not free.
    dt : float
        Servo period: IK is solved every ``dt`` seconds.
    elbow : {"up", "down"}, optional
        Start branch of the 2R; by default the seed's branch, else "up".
    q_seed : array_like, optional
        Start configuration guess for the IK of ``pose0`` (``robot.home``
        for URDF arms when omitted).
    q_goal : array_like, optional
        A configuration for ``pose1``, or a guess of one: the goal is solved
        from it (kept as it is when it already reaches ``pose1``) instead of
        from the start configuration. Either way the endpoints are solved
        globally when the local solve fails, keeping the solution nearest
        the seed.

    Returns
    -------
    CartesianPlan
        Its ``report`` flags the three hazards; when the path leaves the
        workspace the plan is still returned, with ``feasible`` False.

    Raises
    ------
    WorkspaceError, IKError
        When ``pose0`` or ``pose1`` cannot be reached within the joint
        limits, before any planning; the message names the endpoint.
    InfeasibleTrajectoryError
        When the LSPB parameters cannot produce the move.
    ValueError
        Malformed poses or parameters.
    """
    _check_robot(robot)
    if orientation not in _ORIENTATIONS:
        raise ValueError(f"orientation must be one of {_ORIENTATIONS}, got {orientation!r}")
    dt = positive("dt", dt)
    a, b = _endpoint(robot, pose0, "pose0"), _endpoint(robot, pose1, "pose1")
    q_start, _ = _endpoint_configurations(robot, a, b, q_seed, q_goal, elbow)  # unreachable ends fail here
    axes = _axes(a, b, orientation)
    path = _plan_axes(axes, tf, acc, v_max)
    cart = _cartesian_samples(a, b, axes, path, dt, orientation)
    tracked = _track(robot, cart.poses(), q_start, cart.t)
    q, reached = tracked.q, tracked.reached
    jacobians = np.asarray(robot.jacobian(q))
    qd = _joint_velocities(jacobians, cart.twist(), q, cart.t, reached)
    trajectory = _hermite(cart.t, q, qd)
    report = _report("cartesian", robot, cart.t, tracked, qd, jacobians, cart.position, a, b)
    joints = _joint_samples(trajectory, cart.t, q, qd)
    return CartesianPlan(robot, cart, joints, trajectory, report, path=path, axes=axes.names, reached=reached)


def _endpoint_configurations(
    robot: _Robot,
    a: _Endpoint,
    b: _Endpoint,
    q_seed: npt.ArrayLike | None,
    q_goal: npt.ArrayLike | None,
    elbow: str | None,
) -> tuple[FloatArray, FloatArray]:
    """The start and goal configurations, each solved globally and named in the errors."""
    q_start = np.asarray(robot.ik_endpoint(a.native, q_seed=q_seed, elbow=elbow, what="pose0 (the start)"))
    goal_seed = q_start if q_goal is None else q_goal
    q_end = np.asarray(robot.ik_endpoint(b.native, q_seed=goal_seed, what="pose1 (the goal)"))
    return q_start.astype(float), q_end.astype(float)


def _joint_lspb(q_start: FloatArray, q_end: FloatArray, tf: float, blend: float) -> LSPBTrajectory:
    """One LSPB per joint in ``tf`` with blends of ``blend`` seconds (the
    same timing shape as the Cartesian path it is compared with)."""
    dist = np.abs(q_end - q_start)
    cruise = np.where(dist > 0, dist / (tf - blend), 1.0)  # still joints: any speed
    return lspb(q_start, q_end, tf=tf, v_max=cruise)


def _fk_samples(robot: _Robot, s: Samples, jacobians: FloatArray) -> CartesianSamples:
    tool = np.asarray(robot.fk(s.q))
    twist = np.einsum("kij,kj->ki", jacobians, s.qd)
    grad = np.gradient(twist, s.t, axis=0) if s.t.size > 1 else np.zeros_like(twist)
    if robot.task == "planar":
        return CartesianSamples(s.t, tool[:, :2], twist, grad)
    rot = Rotation.from_matrix(tool[:, :3, :3])
    return CartesianSamples(s.t, tool[:, :3, 3], twist[:, :3], grad[:, :3], rot, twist[:, 3:])


def _joint_plan(
    robot: _Robot,
    q_start: FloatArray,
    q_end: FloatArray,
    tf: float,
    blend: float,
    dt: float,
    a: _Endpoint,
    b: _Endpoint,
) -> JointSpacePlan:
    # a zero-length move is a standstill
    trajectory = lspb(q_start, q_end, acc=1.0, v_max=1.0) if tf == 0.0 else _joint_lspb(q_start, q_end, tf, blend)
    s = trajectory.sample(dt)
    jacobians = np.asarray(robot.jacobian(s.q))
    cart = _fk_samples(robot, s, jacobians)
    n = s.t.size
    tracked = _Tracked(s.q, np.ones(n, dtype=bool), [None] * n, [None] * n, [None] * n, [])
    report = _report("joint", robot, s.t, tracked, s.qd, jacobians, cart.position, a, b)
    # Joint-space motion is continuous by construction: crossing from one
    # branch to the other (through the stretched arm) is no hazard here.
    return JointSpacePlan(robot, cart, s, trajectory, replace(report, branch_change=None))


def compare_joint_cartesian(
    robot: _Robot,
    pose0: npt.ArrayLike,
    pose1: npt.ArrayLike,
    *,
    tf: float | None = None,
    acc: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    orientation: str = "rpy",
    dt: float = SERVO_PERIOD,
    elbow: str | None = None,
    q_seed: npt.ArrayLike | None = None,
    q_goal: npt.ArrayLike | None = None,
) -> PlanComparison:
    """Plan the same move as a Cartesian straight line and in joint space.

    The Cartesian plan is :func:`cartesian_line` with these arguments. The
    joint-space plan converts both endpoints with IK (the start exactly as
    the Cartesian plan does; the goal from ``q_goal`` when given, else on
    the start's branch when the joint limits allow, angles nearest the start) and runs one LSPB per joint with
    the same duration and the same blend time as the Cartesian path, so the
    two differ only in the space they interpolate in.
    """
    cart = cartesian_line(
        robot,
        pose0,
        pose1,
        tf=tf,
        acc=acc,
        v_max=v_max,
        orientation=orientation,
        dt=dt,
        elbow=elbow,
        q_seed=q_seed,
        q_goal=q_goal,
    )
    a, b = _endpoint(robot, pose0, "pose0"), _endpoint(robot, pose1, "pose1")
    q_start = cart.joints.q[0]
    goal_seed = q_start if q_goal is None else q_goal
    q_end = np.asarray(robot.ik_endpoint(b.native, q_seed=goal_seed, what="pose1 (the goal)"), dtype=float)
    blend = float(np.max(cart.path.tb)) if cart.path is not None and cart.duration > 0 else 0.0
    joint = _joint_plan(robot, q_start, q_end, cart.duration, blend, dt, a, b)
    return PlanComparison(cart, joint)
