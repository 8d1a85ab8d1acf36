"""Cubic and quintic point-to-point trajectories (chapter section 7.3, schemes 1 and 2).

The coefficient functions work on whole arrays of segments and joints at
once, so the via-point planners reuse them for every segment in one call.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..validation import endpoints, positive, scalar_or_per_joint
from .results import PolynomialTrajectory
from .trajectory import FloatArray

__all__ = ["cubic", "cubic_coefficients", "quintic", "quintic_coefficients"]


def _operand(value: npt.ArrayLike) -> float | FloatArray:
    """A number stays a Python float (numpy arithmetic on 0-d arrays costs far more), anything else an array."""
    return float(value) if isinstance(value, (int, float)) else np.asarray(value, dtype=float)


def cubic_coefficients(
    q0: npt.ArrayLike, qf: npt.ArrayLike, v0: npt.ArrayLike, vf: npt.ArrayLike, T: npt.ArrayLike
) -> FloatArray:
    """Coefficients ``a_0 .. a_3`` of cubics from (q0, v0) to (qf, vf) in time T.

    (C1) in docs/reference.md, section "Cubic polynomials"
    (``#cubic-polynomials-section-73-scheme-1``; Craig's textbook numbers it
    eq. 7.11): a_2 = 3 D / T^2 - 2 v0 / T - vf / T,
    a_3 = -2 D / T^3 + (vf + v0) / T^2, with D = qf - q0. Inputs broadcast
    (``q0`` and ``qf`` at least 1-D, joints last); the result stacks the
    coefficients on axis -2, giving ``(..., 4, n_joints)``.
    """
    q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    v0, vf, T = _operand(v0), _operand(vf), _operand(T)
    D = qf - q0
    out = np.empty((*D.shape[:-1], 4, D.shape[-1]))
    out[..., 0, :] = q0
    out[..., 1, :] = v0
    out[..., 2, :] = 3.0 * D / T**2 - (2.0 * v0 + vf) / T
    out[..., 3, :] = -2.0 * D / T**3 + (vf + v0) / T**2
    return out


def quintic_coefficients(
    q0: npt.ArrayLike,
    qf: npt.ArrayLike,
    v0: npt.ArrayLike,
    vf: npt.ArrayLike,
    a0: npt.ArrayLike,
    af: npt.ArrayLike,
    T: npt.ArrayLike,
) -> FloatArray:
    """Coefficients ``a_0 .. a_5`` of quintics matching position, velocity
    and acceleration at both ends of a segment of duration T (shapes as in
    :func:`cubic_coefficients`).

    Solving the six boundary conditions gives
    a_3 = (20 D - (8 vf + 12 v0) T - (3 a0 - af) T^2) / (2 T^3),
    a_4 = (-30 D + (14 vf + 16 v0) T + (3 a0 - 2 af) T^2) / (2 T^4),
    a_5 = (12 D - 6 (vf + v0) T + (af - a0) T^2) / (2 T^5)
    ((Q1) in docs/reference.md, section "Quintic polynomials").
    """
    q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    v0, vf, a0, af, T = _operand(v0), _operand(vf), _operand(a0), _operand(af), _operand(T)
    D = qf - q0
    out = np.empty((*D.shape[:-1], 6, D.shape[-1]))
    T2 = T * T
    out[..., 0, :] = q0
    out[..., 1, :] = v0
    out[..., 2, :] = 0.5 * a0
    out[..., 3, :] = (20.0 * D - (8.0 * vf + 12.0 * v0) * T - (3.0 * a0 - af) * T2) / (2.0 * T2 * T)
    out[..., 4, :] = (-30.0 * D + (14.0 * vf + 16.0 * v0) * T + (3.0 * a0 - 2.0 * af) * T2) / (2.0 * T2 * T2)
    out[..., 5, :] = (12.0 * D - 6.0 * (vf + v0) * T + (af - a0) * T2) / (2.0 * T2 * T2 * T)
    return out


def cubic(
    q0: npt.ArrayLike, qf: npt.ArrayLike, tf: float, v0: npt.ArrayLike = 0.0, vf: npt.ArrayLike = 0.0
) -> PolynomialTrajectory:
    """Third-order polynomial from ``q0`` to ``qf`` in ``tf`` seconds.

    Position and velocity are met at both ends (rest to rest by default);
    the acceleration is linear in time and jumps at the ends. Each joint is a
    column; a scalar is one joint. The result's ``tf`` is the duration.
    """
    q0, qf = endpoints(q0, qf)
    n = q0.size
    tf = positive("tf", tf)
    coeffs = cubic_coefficients(q0, qf, scalar_or_per_joint("v0", v0, n), scalar_or_per_joint("vf", vf, n), tf)
    return PolynomialTrajectory.construct_fast(np.array([0.0, tf]), coeffs[None], tf=tf)


def quintic(
    q0: npt.ArrayLike,
    qf: npt.ArrayLike,
    tf: float,
    v0: npt.ArrayLike = 0.0,
    vf: npt.ArrayLike = 0.0,
    a0: npt.ArrayLike = 0.0,
    af: npt.ArrayLike = 0.0,
) -> PolynomialTrajectory:
    """Fifth-order polynomial from ``q0`` to ``qf`` in ``tf`` seconds.

    Position, velocity and acceleration are met at both ends, so a
    trajectory built from quintics can have continuous acceleration.
    """
    q0, qf = endpoints(q0, qf)
    n = q0.size
    tf = positive("tf", tf)
    v0, vf = scalar_or_per_joint("v0", v0, n), scalar_or_per_joint("vf", vf, n)
    a0, af = scalar_or_per_joint("a0", a0, n), scalar_or_per_joint("af", af, n)
    coeffs = quintic_coefficients(q0, qf, v0, vf, a0, af, tf)
    return PolynomialTrajectory.construct_fast(np.array([0.0, tf]), coeffs[None], tf=tf)
