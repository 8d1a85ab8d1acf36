"""Cubic and quintic point-to-point trajectories (chapter section 7.3, schemes 1 and 2).

The coefficient functions work on whole arrays of segments and joints at
once, so the via-point planners reuse them for every segment in one call.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt

from ..validation import InvalidArgumentError, in_range, positive
from ._inputs import SMALL, boundary_values, endpoint_vectors, norm
from .results import PolynomialTrajectory
from .trajectory import FloatArray

__all__ = ["cubic", "cubic_coefficients", "quintic", "quintic_coefficients"]

# Double precision, in decimal exponents: the smallest normal number, the
# smallest subnormal one (the absolute precision near zero), the largest
# number, the unit roundoff.
_LOG_TINY = math.log10(sys.float_info.min)
_LOG_ULP_ZERO = math.log10(5e-324)
_LOG_HUGE = math.log10(sys.float_info.max)
_LOG_EPS = math.log10(sys.float_info.epsilon)
# Head room for the constants of the coefficients (20, 30, ...) times the
# factorials of the derivatives (jerk of a quintic: 60 a_5).
_LOG_MARGIN = 4.0
# Digits a long segment may lose to rounding its tiny coefficients: 16 bits
# beyond the boundary values' own resolution, so at least 36 of the 52 bits
# (about 11 digits) survive and values stay right to ~1e-11 of the motion.
_LOG_SLACK = 16 * math.log10(2.0)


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


# ------------------------------------------------- double-precision range
def motion_scale(T: FloatArray, *terms: tuple[npt.ArrayLike, int]) -> FloatArray:
    """Size of the motion on each segment of duration ``T`` ``(m, 1)``: the
    largest ``|value| T^power`` over the joints and the boundary values
    (the rise D with power 0, velocities 1, accelerations 2), shape ``(m,)``."""
    with np.errstate(over="ignore", invalid="ignore"):
        parts = [np.max(np.abs(np.asarray(v, dtype=float)) * T**k, axis=-1) for v, k in terms]
    out: FloatArray = np.max(np.broadcast_arrays(*parts), axis=0)
    return out


def representable(T: FloatArray, degree: int, scale: FloatArray) -> npt.NDArray[np.bool_]:
    """Per segment: do the coefficients ``a_k ~ scale / T^k`` and the
    evaluator's powers ``T^k`` stay within double precision: no overflow, and
    no digits that matter lost below the smallest normal number? ``T`` is
    ``(m, 1)``, ``scale`` ``(m,)`` (:func:`motion_scale`)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        log_t = np.log10(T[:, 0])
        log_s = np.log10(scale)
    top = degree * log_t  # log10 of T^degree
    no_overflow = log_s - np.minimum(top, log_t) <= _LOG_HUGE - _LOG_MARGIN  # the largest |a_k|
    # a coefficient a_k ~ scale / T^k is held to the absolute precision 5e-324 of numbers
    # near zero, which puts 5e-324 T^k into the position at t = T: that must stay within
    # 2^16 times the resolution the boundary values have themselves, max(eps scale, 5e-324)
    # (a rise of a few subnormal quanta is not blamed for digits it never had)
    precise = _LOG_ULP_ZERO + np.maximum(top, log_t) <= _LOG_SLACK + np.maximum(log_s + _LOG_EPS, _LOG_ULP_ZERO)
    # the evaluator's powers tau^k of local time: finite, and normal (a subnormal
    # power has lost digits, and 0 / T^k of a still joint is NaN once T^k underflows)
    powers = (top <= _LOG_HUGE - _LOG_MARGIN) & (top >= _LOG_TINY)
    still = scale == 0.0  # every coefficient but a_0 is zero
    ok: npt.NDArray[np.bool_] = powers & (still | (no_overflow & precise))
    return ok


# The ordinary range, where representable() provably holds, so cubic() and
# quintic() skip it: 1e-10 <= T <= 1e10, the rise 1e-150 <= max|D| <= 1e150
# and every velocity and acceleration at most 1e150 in size. Then, for degree
# <= 5: |log10 T^5| <= 50, so the powers are normal (the bounds are -307.6 and
# 304.2); the scale lies in [1e-150, 1e150 T^2] within [1e-150, 1e170], so the
# largest coefficient is at most 1e170 / 1e-50 = 1e220 (no overflow); and the
# rounding term 5e-324 T^5 <= 5e-274 is far below eps x 1e-150 = 2e-166 (no
# digits lost). The coefficient matrices of _ordinary_cubic/_quintic then hold
# entries of at most 30 / T^5 <= 3e51, whose products stay finite too.
_ORDINARY_T = (1e-10, 1e10)
_ORDINARY_SIZE = 1e150  # max|x| <= |x| <= sqrt(n) max|x| bounds max|x| by the Euclidean norm


def _ordinary(T: float, D: FloatArray, others: tuple[float | FloatArray, ...]) -> tuple[float | FloatArray, ...] | None:
    """``others`` (the boundary values, an all-zero vector as the float 0.0, which
    broadcasts the same and costs nothing) when ``T``, the rise ``D`` and they are
    in the ordinary range (above); None when they are not."""
    if not _ORDINARY_T[0] <= T <= _ORDINARY_T[1]:
        return None
    if not math.sqrt(D.size) / _ORDINARY_SIZE <= norm(D) <= _ORDINARY_SIZE:
        return None
    values = list(others)
    for i, v in enumerate(others):
        if isinstance(v, float):  # a Python float: boundary_values gives no numpy scalars
            if abs(v) > _ORDINARY_SIZE:
                return None
            continue
        size = norm(v)
        if not size <= _ORDINARY_SIZE:
            return None
        if size == 0.0 and (v.size <= SMALL or not np.count_nonzero(v)):  # squares can underflow in vdot
            values[i] = 0.0
    return tuple(values)


def _add_terms(
    high: FloatArray, D: FloatArray, rise: tuple[float, ...], terms: list[tuple[float | FloatArray, tuple[float, ...]]]
) -> None:
    """``high[i] = rise[i] D + sum of column[i] v`` over ``terms`` (value v, column): the
    top coefficients, a linear map of the boundary values. Scalar values add up in
    Python and are added once; zero ones cost nothing. Rest to rest is one product
    of D with the column of weights; vectors as well make one matrix product."""
    vectors, weights = [D], [rise]
    constant = [0.0] * len(rise)
    for value, column in terms:
        if type(value) is float:
            if value != 0.0:
                constant = [c + w * value for c, w in zip(constant, column, strict=True)]
        else:
            vectors.append(cast(FloatArray, value))  # not a Python float: a vector (boundary_values)
            weights.append(column)
    if len(vectors) == 1:
        np.multiply(np.array(rise).reshape(-1, 1), D, out=high)
    else:
        np.matmul(np.array(weights).T, np.array(vectors), out=high)
    if any(constant):
        high += np.array(constant).reshape(-1, 1)


def _ordinary_cubic(
    q0: FloatArray, D: FloatArray, v0: float | FloatArray, vf: float | FloatArray, T: float
) -> FloatArray:
    """(C1) written as multiples of D, v0 and vf, ``(4, n)``; only in the ordinary range."""
    i1 = 1.0 / T
    i2 = i1 * i1
    out = np.empty((4, D.size))
    out[0] = q0
    out[1] = v0
    _add_terms(out[2:], D, (3.0 * i2, -2.0 * i2 * i1), [(v0, (-2.0 * i1, i2)), (vf, (-i1, i2))])
    return out


def _ordinary_quintic(q0: FloatArray, D: FloatArray, values: tuple[float | FloatArray, ...], T: float) -> FloatArray:
    """(Q1) written as multiples of D, v0, vf, a0 and af, ``(6, n)``; only in the ordinary range."""
    v0, vf, a0, af = values
    i1 = 1.0 / T
    i2 = i1 * i1
    i3 = i2 * i1
    i4 = i2 * i2
    out = np.empty((6, D.size))
    out[0] = q0
    out[1] = v0
    out[2] = 0.5 * a0
    _add_terms(
        out[3:],
        D,
        (10.0 * i3, -15.0 * i4, 6.0 * i4 * i1),
        [
            (v0, (-6.0 * i2, 8.0 * i3, -3.0 * i4)),
            (vf, (-4.0 * i2, 7.0 * i3, -3.0 * i4)),
            (a0, (-1.5 * i1, 1.5 * i2, -0.5 * i3)),
            (af, (0.5 * i1, -i2, 0.5 * i3)),
        ],
    )
    return out


def _largest(value: npt.ArrayLike) -> float:
    if isinstance(value, float):
        return abs(value)
    return float(np.maximum.reduce(np.abs(value), axis=None))  # the ufunc's reduce: a fraction of np.max's cost


def _one_segment_works(T: float, degree: int, scale: float) -> bool:
    """:func:`representable` for one segment, in plain floats (the hot path of cubic and quintic)."""
    if not math.isfinite(scale):
        return False
    log_t = math.log10(T)
    top = degree * log_t
    if not _LOG_TINY <= top <= _LOG_HUGE - _LOG_MARGIN:
        return False
    if scale == 0.0:
        return True
    log_s = math.log10(scale)
    return log_s - min(top, log_t) <= _LOG_HUGE - _LOG_MARGIN and _LOG_ULP_ZERO + max(top, log_t) <= _LOG_SLACK + max(
        log_s + _LOG_EPS, _LOG_ULP_ZERO
    )


def require_representable(
    name: str, T: float, degree: int, terms: tuple[tuple[npt.ArrayLike, int], ...], *, what: str = "the duration"
) -> None:
    """Raise ``InvalidArgumentError`` naming ``name`` when a polynomial of
    ``degree`` over ``T`` seconds cannot be held in double precision
    (:func:`representable`). ``terms`` are the boundary values with their
    powers of T, as for :func:`motion_scale`; the message gives the nearest
    duration that works."""
    sizes = [(_largest(v), k) for v, k in terms]

    def works(t: float) -> bool:
        try:
            scale = max(size * t**k if size else 0.0 for size, k in sizes)
        except OverflowError:  # t**k beyond double precision
            return False
        return _one_segment_works(t, degree, scale)

    if works(T):
        return
    hint = (
        f"the coefficients of a degree-{degree} polynomial over T seconds scale as 1/T^k up to k = {degree}; "
        "beyond this bound they over- or underflow double precision"
    )
    good = next((c for c in _towards_one(T) if works(c)), None)
    if good is None:
        raise InvalidArgumentError(
            f"{name} is {what}; no duration gives this move finite coefficients in double precision, "
            f"got {T!r} (the boundary values are too large)",
            argument=name,
            asked=T,
        )
    bound = _boundary(works, T, good)
    if good > T:
        in_range(name, T, bound, math.inf, what=what, hint=hint)
    in_range(name, T, 0.0, bound, low_open=True, what=what, hint=hint)


def _towards_one(T: float) -> list[float]:
    """Durations a decade apart from ``T`` towards 1 s and on past it."""
    step = -1 if T > 1.0 else 1
    exponent = math.floor(math.log10(T))
    return [10.0 ** (exponent + step * k) for k in range(1, 640) if abs(exponent + step * k) < 308]


def _boundary(works: Callable[[float], bool], bad: float, good: float) -> float:
    """The value nearest ``bad`` that works, between ``bad`` (fails) and
    ``good`` (works), by bisection on the logarithm; the answer works."""
    lo, hi = math.log(bad), math.log(good)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        if works(math.exp(mid)):
            hi = mid
        else:
            lo = mid
    return math.exp(hi)


def cubic(
    q0: npt.ArrayLike, qf: npt.ArrayLike, tf: float, v0: npt.ArrayLike = 0.0, vf: npt.ArrayLike = 0.0
) -> PolynomialTrajectory:
    """Third-order polynomial from ``q0`` to ``qf`` in ``tf`` seconds.

    Position and velocity are met at both ends (rest to rest by default);
    the acceleration is linear in time and jumps at the ends. Each joint is a
    column; a scalar is one joint. The result's ``tf`` is the duration.
    """
    q0, qf = endpoint_vectors(q0, qf)
    n = q0.size
    tf = positive("tf", tf)
    ends: tuple[float | FloatArray, ...] = (boundary_values("v0", v0, n), boundary_values("vf", vf, n))
    v0, vf = ends
    D = qf - q0
    ordinary = _ordinary(tf, D, ends)
    if ordinary is not None:
        coeffs = _ordinary_cubic(q0, D, ordinary[0], ordinary[1], tf)
    else:
        require_representable("tf", tf, 3, ((D, 0), (v0, 1), (vf, 1)))
        coeffs = cubic_coefficients(q0, qf, v0, vf, tf)
    return _one_piece(tf, coeffs)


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
    q0, qf = endpoint_vectors(q0, qf)
    n = q0.size
    tf = positive("tf", tf)
    ends: tuple[float | FloatArray, ...] = tuple(
        boundary_values(name, value, n) for name, value in (("v0", v0), ("vf", vf), ("a0", a0), ("af", af))
    )
    v0, vf, a0, af = ends
    D = qf - q0
    ordinary = _ordinary(tf, D, ends)
    if ordinary is not None:
        coeffs = _ordinary_quintic(q0, D, ordinary, tf)
    else:
        require_representable("tf", tf, 5, ((D, 0), (v0, 1), (vf, 1), (a0, 2), (af, 2)))
        coeffs = quintic_coefficients(q0, qf, v0, vf, a0, af, tf)
    return _one_piece(tf, coeffs)


def _one_piece(tf: float, coeffs: FloatArray) -> PolynomialTrajectory:
    breaks = np.array([0.0, tf])
    breaks.setflags(write=False)
    coeffs.setflags(write=False)
    return PolynomialTrajectory._planned(breaks, coeffs[None], (tf,))
