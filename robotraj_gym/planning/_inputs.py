"""The planners' input checks, with a fast path for the arrays a servo loop passes every time.

A planner called with float64 vectors of a few joints (the common case:
the arm's state and limits) spends more on numpy's reductions to check
them than on planning. For such vectors Python's own ``math.hypot`` and
``min`` over ``tolist()`` prove the same facts several times faster; any
other input, and any vector that fails the fast test, goes to the checks of
:mod:`robotraj_gym.validation`, which accept or reject it (naming the
argument and the entry), so both paths give the same results and errors.
"""

from __future__ import annotations

import math
from typing import TypeGuard

import numpy as np
import numpy.typing as npt

from ..validation import endpoints, positive_per_joint, scalar_or_per_joint

__all__ = ["SMALL", "boundary_values", "endpoint_vectors", "largest", "magnitudes", "norm", "spread"]

FloatArray = npt.NDArray[np.float64]

#: Up to this many entries, ``tolist()`` and Python's ``max``/``min`` beat numpy's reductions.
SMALL = 64

_FLOAT = np.dtype(np.float64)

# Both endpoints below this in size (by the root of their sums of squares)
# make every entry, and every difference qf - q0, finite.
_ENDPOINT_BOUND = 1e154


def _small_vector(value: object, n: int | None = None) -> TypeGuard[FloatArray]:
    """A float64 vector of 1 to SMALL entries (n of them, if given)."""
    return (
        type(value) is np.ndarray
        and value.ndim == 1
        and 0 < value.size <= SMALL
        and (n is None or value.size == n)
        and value.dtype == _FLOAT
    )


def endpoint_vectors(q0: object, qf: object) -> tuple[FloatArray, FloatArray]:
    """:func:`~robotraj_gym.validation.endpoints`: start and goal as finite joint vectors of one length.

    Small float64 vectors pass as they are when ``hypot`` of all their
    entries is below 1e154 (NaN and inf make it NaN or inf), which is what
    endpoints' own fast path proves with sums of squares.
    """
    if (
        _small_vector(q0)
        and _small_vector(qf)
        and q0.shape == qf.shape
        and math.hypot(*q0.tolist(), *qf.tolist()) < _ENDPOINT_BOUND
    ):
        return q0, qf
    return endpoints(q0, qf)


def magnitudes(name: str, value: object, n: int) -> FloatArray:
    """:func:`~robotraj_gym.validation.positive_per_joint`: ``(n,)`` finite entries > 0.

    A small float64 vector of n entries passes as it is when its ``hypot``
    is finite (no NaN, no inf) and its smallest entry is above 0 (``min`` is
    exact once no NaN is present).
    """
    if _small_vector(value, n):
        entries = value.tolist()
        if math.hypot(*entries) < math.inf and min(entries) > 0.0:
            return value
    return positive_per_joint(name, value, n)


def boundary_values(name: str, value: object, n: int) -> float | FloatArray:
    """:func:`~robotraj_gym.validation.scalar_or_per_joint`: a finite float, or ``(n,)`` finite entries.

    A float or a small float64 vector of n entries passes as it is when it
    is finite (for a vector: its ``hypot``).
    """
    if type(value) is float:
        if math.isfinite(value):
            return value
    elif _small_vector(value, n) and math.hypot(*value.tolist()) < math.inf:
        return value
    checked: float | FloatArray = scalar_or_per_joint(name, value, n)
    return checked


def norm(values: FloatArray) -> float:
    """The Euclidean norm of an array's entries: NaN or inf when one is; may underflow to 0 for a large array."""
    if values.size <= SMALL:
        return math.hypot(*values.tolist())
    return math.sqrt(np.vdot(values, values))  # vdot: no overflow warning


def largest(values: FloatArray) -> float:
    """The largest entry of a 1-D array that holds no NaN."""
    if values.size <= SMALL:
        top: float = max(values.tolist())
        return top
    return float(np.maximum.reduce(values))


def spread(values: FloatArray) -> float:
    """Largest minus smallest entry of a 1-D array that holds no NaN."""
    if values.size <= SMALL:
        entries = values.tolist()
        width: float = max(entries) - min(entries)
        return width
    return float(np.maximum.reduce(values) - np.minimum.reduce(values))
