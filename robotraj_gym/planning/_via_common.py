"""What the two families of via-point planners share: reading the points, and Craig's via velocity rule.

:mod:`~robotraj_gym.planning.via_polynomial` uses the rule for its velocities at
the points, :mod:`~robotraj_gym.planning.via_lspb` for the slope of the line
through a via point that ``pass_through`` puts its pseudo via points on.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ._inputs import SMALL
from .trajectory import FloatArray, owned

__all__ = ["heuristic_rule", "via_points"]


def via_points(points: npt.ArrayLike) -> FloatArray:
    """``points`` as ``(p, n_joints)`` floats with p >= 2, our own copy; a 1-D list is one joint."""
    if (
        type(points) is np.ndarray
        and points.ndim == 2
        and points.shape[0] >= 2
        and 0 < points.size <= SMALL
        and points.dtype == np.float64
        and math.hypot(*points.ravel().tolist()) < math.inf  # every entry finite
    ):
        copied: FloatArray = points.copy()
        return copied
    arr = owned("points", points)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 1:
        raise ValueError(
            f"points must have shape (p, n_joints) with at least 2 points (or be a list of p numbers "
            f"for one joint), got shape {np.shape(points)}"
        )
    return arr


def heuristic_rule(q: FloatArray, h: FloatArray, v0: float | FloatArray, vf: float | FloatArray) -> FloatArray:
    """Craig's via velocities ``(p, n)`` for points ``q`` and segment durations ``h`` ``(p-1, 1)``.

    The mean of the two neighbouring slopes where they have the same sign,
    zero where the motion turns around; ``v0`` and ``vf`` at the ends.
    """
    # zero-length segments (v_max timing of repeated points) have no slope
    slope = np.divide(np.diff(q, axis=0), h, out=np.zeros((q.shape[0] - 1, q.shape[1])), where=h > 0.0)
    before, after = slope[:-1], slope[1:]
    v = np.empty_like(q)
    v[0] = v0
    v[-1] = vf
    same_sign = np.sign(before) * np.sign(after) > 0.0
    v[1:-1] = np.where(same_sign, 0.5 * (before + after), 0.0)
    return v
