"""Cubic and quintic segments through a sequence of points (chapter section 7.3).

Two planners, each returning a trajectory that passes through every point
at its time:

* :func:`cubic_via`: one cubic per segment (scheme 1 of section 7.3).
  Position and velocity are continuous, the acceleration jumps at the via
  points (Fig. 7.5) unless the velocities are those of the C2 cubic spline.
* :func:`quintic_via`: one quintic per segment (scheme 2), acceleration
  continuous as well.

The velocities at the points come from Craig's rule
(:func:`heuristic_velocities`), the clamped cubic spline
(:func:`spline_velocities`) or the caller. The equations are in
docs/reference.md, section "Cubic and quintic segments through via points"
(``#cubic-and-quintic-segments-through-via-points``).

Points are ``(p, n_joints)``: one row per point, one column per joint; a
flat list of ``p`` numbers is one joint.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.linalg import solve_banded

from ..validation import scalar_or_per_joint
from ._via_common import heuristic_rule, via_points
from .polynomial import cubic_coefficients, motion_scale, quintic_coefficients, representable, require_representable
from .results import QuinticViaTrajectory, ViaTrajectory
from .trajectory import FloatArray, owned

__all__ = ["cubic_via", "heuristic_velocities", "quintic_via", "spline_velocities"]

_VELOCITY_RULES = ("heuristic", "continuous")

# A velocity at the ends: zero, one for all joints, or one per joint.
_EndVelocity = float | FloatArray


# --------------------------------------------------------------------------- input
def _via_times(times: npt.ArrayLike, p: int) -> tuple[FloatArray, FloatArray]:
    """Times of the points (start at 0, strictly increasing) and the segment durations ``(p-1, 1)``."""
    t = owned("times", times)
    if t.shape != (p,):
        raise ValueError(f"times must have one entry per point, shape ({p},), got shape {t.shape}")
    if t[0] != 0.0:
        raise ValueError(
            f"times must start at 0 (a Trajectory's clock starts at the first point), got times[0] = {float(t[0])!r}; "
            f"subtract it from every entry"
        )
    steps = np.diff(t)
    if steps.min() <= 0.0:
        k = int(steps.argmin())
        raise ValueError(
            f"times must be strictly increasing, got times[{k + 1}] = {float(t[k + 1])!r} after times[{k}] = {float(t[k])!r}"
        )
    return t, steps[:, None]


def _per_point(value: npt.ArrayLike, p: int, n: int, name: str) -> FloatArray:
    """A value per point and joint ``(p, n)``; ``(p,)`` is accepted for one joint."""
    arr = owned(name, value)
    if arr.shape == (p,) and n == 1:
        arr = arr[:, None]
    if arr.shape != (p, n):
        raise ValueError(f"{name} must have shape ({p}, {n}), one row per point, got shape {arr.shape}")
    return arr


def _require_representable_segments(h: FloatArray, degree: int, *terms: tuple[FloatArray, int]) -> None:
    """Every segment's polynomial within double precision, else an error naming
    the first segment's duration (``times[k+1] - times[k]``) with its nearest
    feasible value (:func:`~robotraj_gym.planning.polynomial.representable`)."""
    ok = representable(h, degree, motion_scale(h, *terms))
    if ok.all():
        return
    k = int(np.argmin(ok))
    require_representable(
        f"times[{k + 1}] - times[{k}]",
        float(h[k, 0]),
        degree,
        tuple((v[k] if np.ndim(v) == 2 else v, power) for v, power in terms),
        what=f"the duration of segment {k}",
    )


def _end_velocity(value: npt.ArrayLike | None, n: int, name: str) -> _EndVelocity:
    return 0.0 if value is None else scalar_or_per_joint(name, value, n)


# ------------------------------------------------------------ via velocities
def _solve_tridiagonal(lower: FloatArray, diag: FloatArray, upper: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve ``A x = rhs`` for a tridiagonal A (``lower[i] = A[i, i-1]``, ``upper[i] = A[i, i+1]``).

    ``rhs`` has one column per joint; scipy's banded LU solves them all at once.
    """
    bands = np.zeros((3, diag.size))
    bands[0, 1:] = upper[:-1]
    bands[1] = diag
    bands[2, :-1] = lower[1:]
    solution: FloatArray = solve_banded((1, 1), bands, rhs, check_finite=False)
    return solution


def _spline(q: FloatArray, h: FloatArray, v0: _EndVelocity, vf: _EndVelocity) -> FloatArray:
    """Via velocities of the clamped C2 cubic spline.

    Equal accelerations at the end of segment i-1 and the start of segment i
    give, with h_- = h_{i-1}, h_+ = h_i and D = q_{i+1} - q_i,

        h_+ v_{i-1} + 2 (h_- + h_+) v_i + h_- v_{i+1} = 3 (h_+ D_{i-1} / h_- + h_- D_i / h_+),

    a tridiagonal system in the interior velocities (the end velocities are given).
    """
    v = np.empty_like(q)
    v[0] = v0
    v[-1] = vf
    if q.shape[0] == 2:
        return v
    slope = np.diff(q, axis=0) / h
    h_before, h_after = h[:-1, 0], h[1:, 0]
    rhs = 3.0 * (h_after[:, None] * slope[:-1] + h_before[:, None] * slope[1:])
    rhs[0] -= h_after[0] * v[0]
    rhs[-1] -= h_before[-1] * v[-1]
    v[1:-1] = _solve_tridiagonal(h_after, 2.0 * (h_before + h_after), h_before, rhs)
    return v


def _velocities_at_points(
    velocities: str | npt.ArrayLike,
    q: FloatArray,
    h: FloatArray,
    v0: npt.ArrayLike | None,
    vf: npt.ArrayLike | None,
) -> FloatArray:
    p, n = q.shape
    if isinstance(velocities, str):
        if velocities not in _VELOCITY_RULES:
            raise ValueError(f"velocities must be one of {_VELOCITY_RULES} or a ({p}, {n}) array, got {velocities!r}")
        rule = heuristic_rule if velocities == "heuristic" else _spline
        return rule(q, h, _end_velocity(v0, n, "v0"), _end_velocity(vf, n, "vf"))
    if v0 is not None or vf is not None:
        raise ValueError(
            "v0 and vf only apply to the 'heuristic' and 'continuous' rules; "
            "an explicit velocities array sets the end velocities itself"
        )
    return _per_point(velocities, p, n, "velocities")


def heuristic_velocities(
    points: npt.ArrayLike, times: npt.ArrayLike, v0: npt.ArrayLike = 0.0, vf: npt.ArrayLike = 0.0
) -> FloatArray:
    """Craig's via velocities ``(p, n_joints)`` for cubic segments through ``points``.

    At an interior point the velocity is the average of the slopes
    ``(q_{k+1} - q_k) / (t_{k+1} - t_k)`` of its two segments when they have
    the same sign, and zero when the slope changes sign or either is zero
    (the joint turns around there). ``v0`` and ``vf`` are the end velocities.
    """
    q = via_points(points)
    _, h = _via_times(times, q.shape[0])
    n = q.shape[1]
    return heuristic_rule(q, h, _end_velocity(v0, n, "v0"), _end_velocity(vf, n, "vf"))


def spline_velocities(
    points: npt.ArrayLike, times: npt.ArrayLike, v0: npt.ArrayLike = 0.0, vf: npt.ArrayLike = 0.0
) -> FloatArray:
    """Via velocities ``(p, n_joints)`` that make cubic segments a C2 (clamped) spline.

    The end velocities are ``v0`` and ``vf``; the interior ones solve the
    tridiagonal system of acceleration continuity (scipy ``solve_banded``).
    """
    q = via_points(points)
    _, h = _via_times(times, q.shape[0])
    n = q.shape[1]
    return _spline(q, h, _end_velocity(v0, n, "v0"), _end_velocity(vf, n, "vf"))


# ---------------------------------------------------------- cubic and quintic
def cubic_via(
    points: npt.ArrayLike,
    times: npt.ArrayLike,
    velocities: str | npt.ArrayLike = "heuristic",
    *,
    v0: npt.ArrayLike | None = None,
    vf: npt.ArrayLike | None = None,
) -> ViaTrajectory:
    """Cubic segments through every point (chapter section 7.3, scheme 1; Fig. 7.5).

    Parameters
    ----------
    points : array_like, shape (p, n_joints) or (p,)
        The points to pass through, in order.
    times : array_like, shape (p,)
        When to be at each point: ``times[0] = 0``, strictly increasing.
    velocities : {"heuristic", "continuous"} or array_like (p, n_joints)
        Velocity at every point:

        * ``"heuristic"`` (Craig's rule, :func:`heuristic_velocities`): the
          mean of the neighbouring segment slopes when they have the same
          sign, zero where the motion turns around. The acceleration jumps at
          every interior point.
        * ``"continuous"``: the velocities of the clamped cubic spline
          (:func:`spline_velocities`), so the acceleration is continuous too.
        * an explicit array, end velocities included.
    v0, vf : float or array_like (n_joints,), optional
        Start and end velocities for the two rules (zero by default, so the
        arm starts and ends at rest).

    Notes
    -----
    Each segment is the cubic (C1) from (q_k, v_k) to (q_{k+1}, v_{k+1}):
    docs/reference.md, sections "Cubic polynomials"
    (``#cubic-polynomials-section-73-scheme-1``) and "Cubic and quintic
    segments through via points"
    (``#cubic-and-quintic-segments-through-via-points``). The
    :class:`~robotraj_gym.planning.ViaTrajectory` has p-1 cubic pieces and
    the facts ``via_times`` (p,) and ``via_velocities`` (p, n_joints).
    """
    q = via_points(points)
    t, h = _via_times(times, q.shape[0])
    D = np.diff(q, axis=0)
    _require_representable_segments(h, 3, (D, 0))  # before the velocities divide by h
    v = _velocities_at_points(velocities, q, h, v0, vf)
    _require_representable_segments(h, 3, (D, 0), (v[:-1], 1), (v[1:], 1))
    coeffs = cubic_coefficients(q[:-1], q[1:], v[:-1], v[1:], h)
    return ViaTrajectory.construct_fast(t, coeffs, via_times=t.copy(), via_velocities=v)


def _jerk_continuous_accelerations(q: FloatArray, h: FloatArray, v: FloatArray) -> FloatArray:
    """Interior accelerations that make quintic segments jerk-continuous (ends at zero).

    With velocities fixed, a quintic on a segment of duration T, rise D, end
    velocities v_0, v_f and accelerations a_0, a_f has jerk
    (60 D - (36 v_0 + 24 v_f) T - (9 a_0 - 3 a_f) T^2) / T^3 at its start and
    (60 D - (24 v_0 + 36 v_f) T + (9 a_f - 3 a_0) T^2) / T^3 at its end.
    Equating them at every interior point gives the tridiagonal system
    -3 a_{i-1} / h_- + 9 (1/h_- + 1/h_+) a_i - 3 a_{i+1} / h_+ = J_+ - J_-,
    diagonally dominant, so it always has one solution.
    """
    a = np.zeros_like(q)
    if q.shape[0] == 2:
        return a
    D = np.diff(q, axis=0)
    T = h
    v_start, v_end = v[:-1], v[1:]
    # jerk terms without the accelerations, at the start and the end of each segment
    j_start = (60.0 * D - (36.0 * v_start + 24.0 * v_end) * T) / T**3
    j_end = (60.0 * D - (24.0 * v_start + 36.0 * v_end) * T) / T**3
    inv_before, inv_after = 1.0 / h[:-1, 0], 1.0 / h[1:, 0]
    rhs = j_start[1:] - j_end[:-1]
    a[1:-1] = _solve_tridiagonal(-3.0 * inv_before, 9.0 * (inv_before + inv_after), -3.0 * inv_after, rhs)
    return a


def _accelerations_at_points(
    accelerations: str | npt.ArrayLike | None, q: FloatArray, h: FloatArray, v: FloatArray
) -> FloatArray:
    p, n = q.shape
    if accelerations is None:
        return np.zeros((p, n))
    if isinstance(accelerations, str):
        if accelerations != "continuous":
            raise ValueError(f"accelerations must be None, 'continuous' or a ({p}, {n}) array, got {accelerations!r}")
        return _jerk_continuous_accelerations(q, h, v)
    return _per_point(accelerations, p, n, "accelerations")


def quintic_via(
    points: npt.ArrayLike,
    times: npt.ArrayLike,
    velocities: str | npt.ArrayLike = "heuristic",
    accelerations: str | npt.ArrayLike | None = None,
    *,
    v0: npt.ArrayLike | None = None,
    vf: npt.ArrayLike | None = None,
) -> QuinticViaTrajectory:
    """Quintic segments through every point (chapter section 7.3, scheme 2).

    ``points``, ``times``, ``velocities``, ``v0`` and ``vf`` are as in
    :func:`cubic_via` (``"continuous"`` velocities are the cubic spline's).
    Each segment is the quintic matching position, velocity and acceleration
    at both of its ends, so the acceleration is continuous everywhere.

    Parameters
    ----------
    accelerations : None, "continuous" or array_like (p, n_joints)
        Acceleration at every point:

        * ``None`` (default): zero at every point. The simplest choice, and
          the one that makes each segment independent of its neighbours;
          the jerk then jumps at the via points.
        * ``"continuous"``: zero at both ends, and at the interior points the
          values that make the jerk continuous too (one tridiagonal solve,
          from the jerk of a quintic at both ends of its segment,
          ``-3 a_{k-1} / h_- + 9 (1/h_- + 1/h_+) a_k - 3 a_{k+1} / h_+ = J_+ - J_-``).
        * an explicit array, end accelerations included.

    Notes
    -----
    The :class:`~robotraj_gym.planning.QuinticViaTrajectory` has p-1 quintic
    pieces (each (Q1) in docs/reference.md) and the facts ``via_times``,
    ``via_velocities`` and ``via_accelerations``.
    """
    q = via_points(points)
    t, h = _via_times(times, q.shape[0])
    D = np.diff(q, axis=0)
    _require_representable_segments(h, 5, (D, 0))  # before the velocities divide by h
    v = _velocities_at_points(velocities, q, h, v0, vf)
    a = _accelerations_at_points(accelerations, q, h, v)
    _require_representable_segments(h, 5, (D, 0), (v[:-1], 1), (v[1:], 1), (a[:-1], 2), (a[1:], 2))
    coeffs = quintic_coefficients(q[:-1], q[1:], v[:-1], v[1:], a[:-1], a[1:], h)
    return QuinticViaTrajectory.construct_fast(t, coeffs, via_times=t.copy(), via_velocities=v, via_accelerations=a)
