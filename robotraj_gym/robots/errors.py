"""Typed errors of the robot models: they carry the numbers that explain them."""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..validation import format_pair

__all__ = ["IKError", "JointLimitWarning", "WorkspaceError"]


class WorkspaceError(ValueError):
    """A target the arm cannot reach at all.

    For the planar 2R the reachable set is the annulus
    ``inner_radius <= |p| <= outer_radius`` around the base; for a URDF arm
    ``inner_radius`` is 0 and ``outer_radius`` is an upper bound on its reach
    (the sum of the distances between consecutive joint origins).

    Attributes
    ----------
    distance : float
        Distance of the target from the centre of the workspace.
    inner_radius, outer_radius : float
        The radii of the reachable annulus (or sphere).
    target : numpy.ndarray
        The target position that failed.
    """

    def __init__(
        self,
        message: str,
        *,
        distance: float,
        inner_radius: float,
        outer_radius: float,
        target: ArrayLike | None = None,
    ) -> None:
        super().__init__(message)
        self.distance = float(distance)
        self.inner_radius = float(inner_radius)
        self.outer_radius = float(outer_radius)
        self.target: NDArray[np.float64] | None = None if target is None else np.array(target, dtype=float)

    @classmethod
    def outside(
        cls, target: ArrayLike, distance: float, inner: float, outer: float, what: str = "target"
    ) -> WorkspaceError:
        """The standard message for a point outside ``inner <= r <= outer``.

        The distance and the radius it violates are printed with the digits
        that tell them apart (2.0000001 beyond the reach 2), the coordinates
        in full (the shortest repr that round-trips).
        """
        radius = inner if distance < inner else outer
        shown, bound = format_pair(distance, radius)
        side = f"inside the inner radius {bound}" if distance < inner else f"beyond the reach {bound}"
        coords = ", ".join(repr(float(x)) for x in np.ravel(target))
        return cls(
            f"{what} ({coords}) is at distance {shown} from the base, {side}: "
            f"the reachable workspace is {inner:.6g} <= r <= {outer:.6g}",
            distance=distance,
            inner_radius=inner,
            outer_radius=outer,
            target=target,
        )


class JointLimitWarning(UserWarning):
    """Forward kinematics was asked for a configuration outside the joint limits."""


#: How far past a joint limit (rad) a configuration may be before fk warns: rounding, not a violation.
LIMIT_TOL = 1e-9


def warn_outside_limits(robot: str, q: NDArray[np.float64], limits: NDArray[np.float64], names: list[str]) -> None:
    """Warn (:class:`JointLimitWarning`) about the first joint of ``q`` (``(..., n)``) outside ``limits`` (``(n, 2)``).

    ``names[j]`` is how the message calls joint j (counted from 1 in the text).
    """
    lo, hi = limits.T
    outside = (q < lo - LIMIT_TOL) | (q > hi + LIMIT_TOL)
    if outside.any():
        index = tuple(int(i) for i in np.argwhere(outside)[0])
        j = index[-1]
        warnings.warn(
            f"{robot}: fk of a configuration outside the joint limits: {names[j]} at "
            f"{float(q[index]):.6g} rad, limits [{lo[j]:.6g}, {hi[j]:.6g}]",
            JointLimitWarning,
            stacklevel=4,
        )


class IKError(ValueError):
    """Inverse kinematics did not converge to the requested tolerance.

    Attributes
    ----------
    position_error : float
        Remaining distance between the reached and the requested position (m).
    orientation_error : float
        Remaining rotation angle between the two orientations (rad).
    q : numpy.ndarray
        The best configuration found (the last iterate), for callers that
        want a best effort.
    joint : int or None
        When the pose is reachable only beyond the joint limits: the joint
        (index from 0) that would have to pass its limit, where the best
        effort is pinned; None otherwise.
    limit : float or None
        That joint's limit (rad).
    q_unlimited : numpy.ndarray or None
        A configuration that reaches the pose once the limits are ignored.
    what : str
        The pose that failed, as the caller named it ("pose1 (the goal)").
    """

    def __init__(
        self,
        message: str,
        *,
        position_error: float,
        orientation_error: float,
        q: ArrayLike | None = None,
        joint: int | None = None,
        limit: float | None = None,
        q_unlimited: ArrayLike | None = None,
        what: str = "pose",
    ) -> None:
        super().__init__(message)
        self.position_error = float(position_error)
        self.orientation_error = float(orientation_error)
        self.q: NDArray[np.float64] | None = None if q is None else np.array(q, dtype=float)
        self.joint = joint
        self.limit = None if limit is None else float(limit)
        self.q_unlimited: NDArray[np.float64] | None = (
            None if q_unlimited is None else np.array(q_unlimited, dtype=float)
        )
        self.what = what

    @property
    def residual(self) -> tuple[float, float]:
        """(position error in m, orientation error in rad)."""
        return self.position_error, self.orientation_error
