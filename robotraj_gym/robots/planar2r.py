"""The planar two-link (2R) arm of Example 7.1, with closed-form kinematics.

Joint 1 turns link 1 (length ``l1``) about the base; joint 2 turns link 2
(length ``l2``) about the end of link 1. Both axes are vertical (z), so the
arm moves in the horizontal x-y plane and gravity does not load the joints.

* Forward kinematics: ``x = l1 cos q1 + l2 cos(q1 + q2)``,
  ``y = l1 sin q1 + l2 sin(q1 + q2)``, tool orientation ``phi = q1 + q2``.
* Reachable set: the annulus ``|l1 - l2| <= r <= l1 + l2``. Its two circles
  are the singular configurations (arm stretched, ``q2 = 0``, or folded,
  ``q2 = pi``), where ``det J = l1 l2 sin q2`` vanishes.
* Inverse kinematics has two branches: **elbow "up"** is the solution with
  ``q2 <= 0`` (for a target to the right of the base the elbow lies above
  the line from base to tool), **elbow "down"** the one with ``q2 >= 0``.

A pose of this arm is its tool position ``(x, y)``: with two joints the tool
orientation is not free (it is ``q1 + q2`` of whichever branch reaches the
point), so planners plan positions only and :meth:`fk` reports ``phi``.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import choice, positive, positive_per_joint, stack_of
from ._protocol import IKStep
from .errors import WorkspaceError, warn_outside_limits

__all__ = ["Planar2R"]

_BRANCHES = ("up", "down")
# Points within this distance (relative to the arm's reach) outside the
# annulus count as on its boundary, so rounding never rejects a limit pose.
_BOUNDARY_RTOL = 1e-12
# |sin q2| below this: stretched or folded, neither branch.
_SINGULAR_SIN = 1e-12
_TWO_PI = 2.0 * math.pi

#: Cross-section (m) of the box-shaped links of the generated URDF.
LINK_WIDTH = 0.04


def _as_q(q: ArrayLike) -> NDArray[np.float64]:
    return stack_of("q", q, 2, hint="one value for each of the two joints")


def _as_xy(xy: ArrayLike, name: str = "xy") -> NDArray[np.float64]:
    return stack_of(
        name,
        xy,
        2,
        what="a planar position (x, y)",
        hint="the 2R arm's orientation is not free, so a pose is (x, y) only",
    )


def _check_elbow(elbow: object) -> None:
    choice("elbow", elbow, _BRANCHES)


def _limits_array(joint_limits: ArrayLike | None) -> NDArray[np.float64]:
    if joint_limits is None:
        return np.array([[-np.inf, np.inf], [-np.inf, np.inf]])
    arr = np.asarray(joint_limits, dtype=float)
    if arr.shape != (2, 2):
        raise ValueError(f"joint_limits must have shape (2, 2): (lower, upper) per joint, got shape {arr.shape}")
    if np.isnan(arr).any() or (arr[:, 0] >= arr[:, 1]).any():
        raise ValueError(f"joint_limits must be (lower, upper) with lower < upper, got {arr.tolist()!r}")
    return arr


def _positive_pair(value: ArrayLike, name: str) -> NDArray[np.float64]:
    pair: NDArray[np.float64] = positive_per_joint(name, value, 2).copy()
    return pair


class Planar2R:
    """Analytic planar 2R arm (the chapter's Example 7.1 robot).

    Parameters
    ----------
    l1, l2 : float
        Link lengths (m).
    joint_limits : array_like (2, 2), optional
        ``(lower, upper)`` per joint in rad; ``None`` means unlimited joints
        (continuous joints in the generated URDF).
    velocity_limits : float or (2,)
        Joint speed limits in rad/s (default 3 rad/s, about 170 deg/s).
    effort_limits : float or (2,)
        Joint torque limits in N m, written to the URDF for the simulator.
    link_masses : (2,)
        Link masses in kg. Each link of the URDF is a uniform box of length
        ``l_i`` and square cross-section :data:`LINK_WIDTH`, so its inertia
        about its centre (mid-link) is ``m (l^2 + w^2) / 12`` about y and z
        and ``m w^2 / 6`` about its own axis.

    Notes
    -----
    The common robot interface (see :mod:`robotraj_gym.robots`) is
    implemented with ``task = "planar"``: a pose is ``(x, y)``.
    """

    task = "planar"
    n_joints = 2
    joint_names = ("joint1", "joint2")
    ee_link_name = "tool"

    def __init__(
        self,
        l1: float = 1.0,
        l2: float = 1.0,
        joint_limits: ArrayLike | None = None,
        *,
        velocity_limits: ArrayLike = 3.0,
        effort_limits: ArrayLike = 20.0,
        link_masses: ArrayLike = (1.0, 1.0),
    ) -> None:
        for name, length in (("l1", l1), ("l2", l2)):
            positive(name, length, what="a link length")
        self.l1 = float(l1)
        self.l2 = float(l2)
        self.joint_limits = _limits_array(joint_limits)
        self.velocity_limits = _positive_pair(velocity_limits, "velocity_limits")
        self.effort_limits = _positive_pair(effort_limits, "effort_limits")
        self.link_masses = _positive_pair(link_masses, "link_masses")
        for arr in (self.joint_limits, self.velocity_limits, self.effort_limits, self.link_masses):
            arr.setflags(write=False)
        self._urdf_path: Path | None = None

    def __repr__(self) -> str:
        limits = "" if np.isinf(self.joint_limits).all() else f", joint_limits={self.joint_limits.tolist()}"
        return f"Planar2R(l1={self.l1:g}, l2={self.l2:g}{limits})"

    # ------------------------------------------------------------ workspace
    @property
    def inner_radius(self) -> float:
        """Radius of the hole of the reachable annulus, ``|l1 - l2|``."""
        return abs(self.l1 - self.l2)

    @property
    def outer_radius(self) -> float:
        """Reach of the arm, ``l1 + l2``."""
        return self.l1 + self.l2

    @property
    def home(self) -> NDArray[np.float64]:
        """A non-singular rest configuration (0, pi/2), moved inside the limits."""
        lo, hi = self.joint_limits.T
        q: NDArray[np.float64] = np.clip(np.array([0.0, 0.5 * math.pi]), lo, hi)
        return q

    def in_workspace(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """True where ``xy`` lies in the reachable annulus (joint limits ignored)."""
        r: NDArray[np.float64] = np.linalg.norm(_as_xy(xy), axis=-1)
        tol = _BOUNDARY_RTOL * self.outer_radius
        return (r >= self.inner_radius - tol) & (r <= self.outer_radius + tol)

    def _require_reachable(self, xy: NDArray[np.float64], what: str = "target") -> None:
        inside = np.reshape(self.in_workspace(xy), -1)
        if not inside.all():
            point = np.reshape(xy, (-1, 2))[int(np.argmin(inside))]
            raise WorkspaceError.outside(point, float(np.hypot(*point)), self.inner_radius, self.outer_radius, what)

    # ----------------------------------------------------------- kinematics
    def fk(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tool ``(x, y, phi)`` for configurations ``q`` of shape (2,) or (..., 2).

        ``phi = q1 + q2`` is not wrapped, so it is continuous along a motion.
        """
        q = _as_q(q)
        self._warn_outside_limits(q)
        q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
        x = self.l1 * np.cos(q1) + self.l2 * np.cos(q12)
        y = self.l1 * np.sin(q1) + self.l2 * np.sin(q12)
        return np.stack([x, y, q12], axis=-1)

    def _warn_outside_limits(self, q: NDArray[np.float64]) -> None:
        warn_outside_limits("Planar2R", q, self.joint_limits, ["joint 1", "joint 2"])

    def ik(self, xy: ArrayLike, elbow: str = "up") -> NDArray[np.float64]:
        """Joint angles that put the tool at ``xy`` on the chosen branch.

        Closed form: ``cos q2 = (r^2 - l1^2 - l2^2) / (2 l1 l2)`` with
        ``q2 <= 0`` for elbow "up" and ``q2 >= 0`` for "down", then
        ``q1 = atan2(y, x) - atan2(l2 sin q2, l1 + l2 cos q2)``. Angles come
        back in ``(-pi, pi]`` and joint limits are not applied (see
        :meth:`ik_endpoint` for a limit-aware choice). Vectorised over
        ``(..., 2)``; raises :class:`WorkspaceError` for a point outside the
        annulus.
        """
        _check_elbow(elbow)
        points = _as_xy(xy)
        self._require_reachable(points)
        return self._ik_branch(points, elbow)

    def _ik_branch(self, xy: NDArray[np.float64], elbow: str) -> NDArray[np.float64]:
        x, y = xy[..., 0], xy[..., 1]
        c2 = (x * x + y * y - self.l1**2 - self.l2**2) / (2.0 * self.l1 * self.l2)
        c2 = np.clip(c2, -1.0, 1.0)  # points on the boundary within rounding
        s2 = np.sqrt(1.0 - c2 * c2)
        if elbow == "up":
            s2 = -s2
        q2 = np.arctan2(s2, c2)
        q1 = np.arctan2(y, x) - np.arctan2(self.l2 * s2, self.l1 + self.l2 * c2)
        q1 = np.mod(q1 + math.pi, _TWO_PI) - math.pi
        q1 = np.where(q1 == -math.pi, math.pi, q1)
        return np.stack([q1, q2], axis=-1)

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """The 2 x 2 Jacobian d(x, y)/d(q1, q2), shape (2, 2) or (..., 2, 2)."""
        qs = _as_q(q)
        q1, q12 = qs[..., 0], qs[..., 0] + qs[..., 1]
        s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
        row_x = np.stack([-self.l1 * s1 - self.l2 * s12, -self.l2 * s12], axis=-1)
        row_y = np.stack([self.l1 * c1 + self.l2 * c12, self.l2 * c12], axis=-1)
        return np.stack([row_x, row_y], axis=-2)

    def manipulability(self, q: ArrayLike) -> NDArray[np.float64] | float:
        """``|det J| = l1 l2 |sin q2|``: zero when stretched or folded."""
        w = self.l1 * self.l2 * np.abs(np.sin(_as_q(q)[..., 1]))
        return float(w) if w.ndim == 0 else w

    def is_singular(self, q: ArrayLike, tol: float = 1e-6) -> bool | NDArray[np.bool_]:
        """True where ``|det J| <= tol``."""
        w = np.asarray(self.manipulability(q))
        out = w <= tol
        return bool(out) if out.ndim == 0 else out

    def branch(self, q: ArrayLike) -> str | None:
        """ "up" (sin q2 < 0), "down" (sin q2 > 0), or None on a singularity."""
        s2 = math.sin(float(_as_q(q)[1]))
        if abs(s2) <= _SINGULAR_SIN:
            return None
        return "up" if s2 < 0 else "down"

    # ---------------------------------------------- IK with limits and seeds
    def _shift_into_limits(
        self, q: NDArray[np.float64], seed: NDArray[np.float64] | None
    ) -> NDArray[np.float64] | None:
        """``q + 2 pi k`` per joint inside the limits and nearest the seed
        (nearest ``q`` itself without one); None when no shift fits."""
        out = np.empty(2)
        for j in range(2):
            lo, hi = self.joint_limits[j]
            target = q[j] if seed is None else seed[j]
            k = round((target - q[j]) / _TWO_PI)
            k_low = math.ceil((lo - q[j]) / _TWO_PI) if math.isfinite(lo) else -math.inf
            k_high = math.floor((hi - q[j]) / _TWO_PI) if math.isfinite(hi) else math.inf
            if k_low > k_high:
                return None
            out[j] = q[j] + _TWO_PI * min(max(k, k_low), k_high)
        return out

    def _candidates(
        self, xy: NDArray[np.float64], branches: Iterable[str], seed: NDArray[np.float64] | None
    ) -> list[tuple[str, NDArray[np.float64]]]:
        found: list[tuple[str, NDArray[np.float64]]] = []
        for elbow in branches:
            q = self._shift_into_limits(self._ik_branch(xy, elbow), seed)
            if q is not None:
                found.append((elbow, q))
        return found

    def ik_endpoint(
        self, pose: ArrayLike, *, q_seed: ArrayLike | None = None, elbow: str | None = None, what: str = "target"
    ) -> NDArray[np.float64]:
        """The configuration a plan starts or ends in, within the joint limits.

        ``elbow`` forces a branch. Without it the seed's branch is preferred
        (elbow "up" when there is no seed), and the other branch is used only
        when the preferred one violates the limits. Angles are shifted by
        multiples of 2 pi to lie nearest ``q_seed``. Raises
        :class:`WorkspaceError` outside the annulus or when no branch fits the
        joint limits.
        """
        xy = _as_xy(pose, "pose")
        if xy.shape != (2,):
            raise ValueError(f"pose must be one position (x, y), got shape {xy.shape}")
        seed = None if q_seed is None else _as_q(q_seed).reshape(2)
        self._require_reachable(xy, what)
        order: tuple[str, ...]
        if elbow is not None:
            _check_elbow(elbow)
            order = (elbow,)
        else:
            first = (seed is not None and self.branch(seed)) or "up"
            order = (first, "down" if first == "up" else "up")
        found = self._candidates(xy, order, seed)
        if not found:
            sols = {b: np.round(self._ik_branch(xy, b), 6).tolist() for b in order}
            r = float(np.hypot(*xy))
            raise WorkspaceError(
                f"{what} ({float(xy[0])!r}, {float(xy[1])!r}) is inside the annulus but no elbow "
                f"{' or '.join(order)} solution {sols} fits the joint limits {self.joint_limits.tolist()}",
                distance=r,
                inner_radius=self.inner_radius,
                outer_radius=self.outer_radius,
                target=xy,
            )
        return found[0][1]

    def ik_track(self, pose: ArrayLike, q_seed: ArrayLike) -> IKStep:
        """IK for one servo tick: the solution nearest ``q_seed`` (either branch).

        Never raises for a finite target. Outside the annulus the arm points
        at the target, stretched or folded (the least-squares best effort);
        ``reached`` is False, ``error`` is the distance still missing and
        ``cause`` is ``"workspace"``. Inside it, when no branch fits the
        joint limits, the arm stops at them: ``cause`` is ``"joint_limit"``
        and ``joint`` the joint the nearest solution takes furthest beyond
        its limits.
        """
        xy = _as_xy(pose, "pose")
        seed = _as_q(q_seed).reshape(2)
        inside = bool(self.in_workspace(xy))
        aim = xy if inside else self._project_on_annulus(xy, seed)
        found = self._candidates(aim, _BRANCHES, seed)
        if found:
            q = min((q for _, q in found), key=lambda q: float(np.sum((q - seed) ** 2)))
            error = float(np.linalg.norm(self.fk(q)[:2] - xy))
            return IKStep(q, inside, error, None if inside else "workspace")
        # no branch inside the joint limits: stop at the limits
        wanted = self._ik_branch(aim, self.branch(seed) or "up")
        q = np.clip(wanted, *self.joint_limits.T)
        error = float(np.linalg.norm(self.fk(q)[:2] - xy))
        if not inside:
            return IKStep(q, False, error, "workspace")
        return IKStep(q, False, error, "joint_limit", int(np.argmax(np.abs(wanted - q))))

    def _project_on_annulus(self, xy: NDArray[np.float64], seed: NDArray[np.float64]) -> NDArray[np.float64]:
        """The reachable point nearest ``xy`` (which lies outside the annulus)."""
        r = float(np.hypot(*xy))
        radius = min(max(r, self.inner_radius), self.outer_radius)
        if r > 0.0:
            direction = xy / r
        else:  # the centre of the hole: keep pointing where the tool points
            tip = self.fk(seed)[:2]
            direction = tip / max(float(np.hypot(*tip)), 1e-300)
        return direction * radius

    # ------------------------------------------------------------------ URDF
    def urdf_text(self) -> str:
        """The URDF of this arm (for the simulator), as a string."""
        return _urdf(self)

    def urdf(self, path: str | os.PathLike[str] | None = None) -> Path:
        """Write the URDF and return its path.

        Without ``path`` it is written once to a temporary directory owned by
        this object and the same path is returned on later calls.
        """
        if path is None:
            if self._urdf_path is None:
                folder = Path(tempfile.mkdtemp(prefix="robotraj_planar2r_"))
                self._urdf_path = folder / "planar2r.urdf"
                self._urdf_path.write_text(self.urdf_text())
            return self._urdf_path
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(self.urdf_text())
        return target

    @property
    def urdf_path(self) -> Path:
        return self.urdf()


def _box_link(name: str, length: float, mass: float, color: str) -> str:
    w = LINK_WIDTH
    i_axis = mass * (w * w + w * w) / 12.0
    i_side = mass * (length * length + w * w) / 12.0
    geometry = f'<origin xyz="{length / 2:.9g} 0 0"/><geometry><box size="{length:.9g} {w} {w}"/></geometry>'
    return f"""
  <link name="{name}">
    <inertial>
      <origin xyz="{length / 2:.9g} 0 0"/>
      <mass value="{mass:.9g}"/>
      <inertia ixx="{i_axis:.9g}" ixy="0" ixz="0" iyy="{i_side:.9g}" iyz="0" izz="{i_side:.9g}"/>
    </inertial>
    <visual>{geometry}<material name="{color}"><color rgba="{_COLORS[color]}"/></material></visual>
    <collision>{geometry}</collision>
  </link>"""


_COLORS = {"blue": "0.2 0.4 0.8 1", "orange": "0.9 0.5 0.1 1", "grey": "0.5 0.5 0.5 1"}


def _revolute(
    name: str, parent: str, child: str, x: float, lo: float, hi: float, effort: float, velocity: float
) -> str:
    if math.isinf(lo) and math.isinf(hi):
        kind, limit = "continuous", f'<limit effort="{effort:.9g}" velocity="{velocity:.9g}"/>'
    else:
        lo, hi = max(lo, -1e3), min(hi, 1e3)
        kind = "revolute"
        limit = f'<limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{effort:.9g}" velocity="{velocity:.9g}"/>'
    return f"""
  <joint name="{name}" type="{kind}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{x:.9g} 0 0"/><axis xyz="0 0 1"/>
    {limit}
    <dynamics damping="0" friction="0"/>
  </joint>"""


def _urdf(arm: Planar2R) -> str:
    (lo1, hi1), (lo2, hi2) = arm.joint_limits
    (e1, e2), (v1, v2) = arm.effort_limits, arm.velocity_limits
    (m1, m2) = arm.link_masses
    return f"""<?xml version="1.0"?>
<robot name="planar2r">
  <link name="base_link">
    <inertial><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><cylinder radius="{1.5 * LINK_WIDTH}" length="{LINK_WIDTH}"/></geometry>
      <material name="grey"><color rgba="{_COLORS["grey"]}"/></material></visual>
  </link>{_box_link("link1", arm.l1, m1, "blue")}{_box_link("link2", arm.l2, m2, "orange")}
  <link name="tool">
    <inertial><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>{_revolute("joint1", "base_link", "link1", 0.0, lo1, hi1, e1, v1)}\
{_revolute("joint2", "link1", "link2", arm.l1, lo2, hi2, e2, v2)}
  <joint name="tool_joint" type="fixed">
    <parent link="link2"/><child link="tool"/><origin xyz="{arm.l2:.9g} 0 0"/>
  </joint>
</robot>
"""
