"""Typed errors of the robot models: they carry the numbers that explain them."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["IKError", "WorkspaceError"]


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
        """The standard message for a point outside ``inner <= r <= outer``."""
        side = f"inside the inner radius {inner:.6g}" if distance < inner else f"beyond the reach {outer:.6g}"
        coords = ", ".join(f"{x:.6g}" for x in np.ravel(target))
        return cls(
            f"{what} ({coords}) is at distance {distance:.6g} from the base, {side}: "
            f"the reachable workspace is {inner:.6g} <= r <= {outer:.6g}",
            distance=distance,
            inner_radius=inner,
            outer_radius=outer,
            target=target,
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
    """

    def __init__(
        self, message: str, *, position_error: float, orientation_error: float, q: ArrayLike | None = None
    ) -> None:
        super().__init__(message)
        self.position_error = float(position_error)
        self.orientation_error = float(orientation_error)
        self.q: NDArray[np.float64] | None = None if q is None else np.array(q, dtype=float)

    @property
    def residual(self) -> tuple[float, float]:
        """(position error in m, orientation error in rad)."""
        return self.position_error, self.orientation_error
