"""Input validation for every layer: planning, robots, sim and envs.

Pure Python and numpy, and it imports nothing of the package, so any module
can use it without pulling gymnasium, PyBullet, matplotlib or scipy.

Every check returns the value in the form the caller works with (a float,
an int, a float array) or raises :class:`InvalidArgumentError`, a
``ValueError`` that names the argument and carries the numbers. Messages
have one shape::

    <name> must be <rule>, got <asked>[; the nearest feasible value is <v>][ (<hint>)]
    <name> is <what> and must be <rule>, got <asked>...

For an array the ``got`` part names the first offending entry
(``acc[1] = -1.0``), so a bad value in a long vector is found at once. Two
close numbers are printed with the digits that tell them apart
(:func:`format_pair`).

Planners' feasibility errors (:class:`~robotraj_gym.planning.InfeasibleTrajectoryError`)
and the robots' workspace and IK errors are ``ValueError`` subclasses too, but
they are not raised here: they say that valid input asks for the impossible.
"""

from __future__ import annotations

import difflib
import math
import numbers

import numpy as np

__all__ = [
    "ArgumentTypeError",
    "InvalidArgumentError",
    "choice",
    "count_range",
    "endpoints",
    "finite",
    "format_pair",
    "in_range",
    "integer",
    "joint_vector",
    "number",
    "per_joint",
    "positive",
    "positive_array",
    "positive_per_joint",
    "rigid_transform",
    "scalar_or_per_joint",
    "stack_of",
    "vector",
]


class InvalidArgumentError(ValueError):
    """An argument that is malformed or out of its allowed range.

    Attributes
    ----------
    argument : str
        The argument's name as the caller wrote it (``"tf"``, ``"acc"``).
    asked
        The value given (the offending entry for an array), or None.
    bound
        The bound it violates, or None (NaN, a shape, an unknown choice).
    nearest_feasible
        The allowed value closest to ``asked`` where there is one (a closed
        bound, a clamped integer, a close choice), else None.
    """

    def __init__(self, message: str, *, argument: str, asked=None, bound=None, nearest_feasible=None):
        super().__init__(message)
        self.argument = argument
        self.asked = asked
        self.bound = bound
        self.nearest_feasible = nearest_feasible


class ArgumentTypeError(InvalidArgumentError, TypeError):
    """An argument of the wrong kind: None, a bool or a string where a number
    (or an array of numbers) is expected.

    Both a :class:`TypeError` (what Python raises for the wrong type) and an
    :class:`InvalidArgumentError` (so code that catches ``ValueError`` or
    the argument errors keeps working), with the same attributes.
    """


def format_pair(asked: float, bound: float) -> tuple[str, str]:
    """Format two numbers with the fewest digits (>= 4) that tell them apart.

    An error that says "142.2 is below the minimum 142.2" helps nobody, so
    precision grows until the two printed values differ.
    """
    for digits in range(4, 17):
        a, b = f"{asked:.{digits}g}", f"{bound:.{digits}g}"
        if a != b:
            return a, b
    return f"{asked!r}", f"{bound!r}"


# ------------------------------------------------------------------ messages
def _fail(
    name: str,
    rule: str,
    got: str,
    *,
    verb="be",
    what=None,
    hint=None,
    asked=None,
    bound=None,
    nearest=None,
    shown=None,
    kind=InvalidArgumentError,
):
    """The one message style; returns the exception (``kind``) for the caller to raise."""
    subject = f"{name} is {what} and must {verb}" if what else f"{name} must {verb}"
    message = f"{subject} {rule}, got {got}"
    if isinstance(nearest, str):
        message += f"; did you mean {nearest!r}?"
    elif nearest is not None:
        message += f"; the nearest feasible value is {nearest if shown is None else shown}"
    if hint:
        message += f" ({hint})"
    return kind(message, argument=name, asked=asked, bound=bound, nearest_feasible=nearest)


def _shape_error(name: str, rule: str, shape, **kw):
    return _fail(name, rule, f"shape {tuple(shape)}", **kw)


def _entry(name: str, arr: np.ndarray, bad: np.ndarray):
    """``(text, value)`` of the first True entry of ``bad``: ``"acc[1] = -1.0"``."""
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    value = float(arr[index])
    if not index:
        return f"{value!r}", value
    return f"{name}[{', '.join(map(str, index))}] = {value!r}", value


def _is_text_or_bool(value) -> bool:
    return isinstance(value, (str, bytes, bool, np.bool_))


def _not_a_number(name: str, value, *, rule="a number", what=None, hint=None):
    """The error for None, a bool, a string or another non-number: a TypeError."""
    return _fail(name, rule, repr(value), what=what, hint=hint, asked=value, kind=ArgumentTypeError)


# ------------------------------------------------------------------- scalars
def _to_float(name: str, value, *, what=None, hint=None) -> float:
    if _is_text_or_bool(value):
        raise _not_a_number(name, value, what=what, hint=hint)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise _not_a_number(name, value, what=what, hint=hint) from None


def number(name: str, value, *, what=None, hint=None) -> float:
    """A finite real number, as a Python float."""
    x = _to_float(name, value, what=what, hint=hint)
    if not math.isfinite(x):
        raise _fail(name, "finite", repr(x), what=what, hint=hint, asked=x)
    return x


def positive(name: str, value, *, what=None, hint=None) -> float:
    """A finite number > 0 (a duration, a period, a length, a gain), as a float."""
    if type(value) is float and 0.0 < value < math.inf:  # the common case, one comparison
        return value
    x = _to_float(name, value, what=what, hint=hint)
    if not 0.0 < x < math.inf:
        raise _fail(name, "finite and > 0", repr(x), what=what, hint=hint, asked=x, bound=0.0)
    return x


def in_range(
    name: str, value, low: float, high: float, *, low_open=False, high_open=False, what=None, hint=None
) -> float:
    """A finite number in ``[low, high]`` (either end open on request), as a float.

    The message writes the interval with its brackets and, when a closed end
    is violated, the nearest feasible value (that end).
    """
    x = _to_float(name, value, what=what, hint=hint)
    rule = f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if math.isnan(x):
        raise _fail(name, rule, repr(x), what=what, hint=hint, asked=x)
    below = x <= low if low_open else x < low
    above = x >= high if high_open else x > high
    if below or above:
        bound, is_open = (low, low_open) if below else (high, high_open)
        nearest = None if is_open else float(bound)
        got, shown = format_pair(x, bound)
        raise _fail(name, rule, got, what=what, hint=hint, asked=x, bound=float(bound), nearest=nearest, shown=shown)
    return x


def integer(name: str, value, *, low=None, high=None, what=None, hint=None) -> int:
    """A whole number (an int, a numpy integer or a float like ``3.0``; not a bool) in ``low..high``."""
    if (isinstance(value, numbers.Integral) and not _is_text_or_bool(value)) or (
        isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer()
    ):
        k = int(value)
    else:
        rule = "an integer" + ("" if low is None and high is None else f" {_int_bounds(low, high)}")
        kind = (
            InvalidArgumentError
            if isinstance(value, (numbers.Real, np.ndarray)) and not _is_text_or_bool(value)
            else ArgumentTypeError
        )
        raise _fail(name, rule, repr(value), what=what, hint=hint, asked=value, kind=kind)
    if (low is not None and k < low) or (high is not None and k > high):
        bound = low if low is not None and k < low else high
        raise _fail(
            name,
            f"an integer {_int_bounds(low, high)}",
            repr(k),
            what=what,
            hint=hint,
            asked=k,
            bound=bound,
            nearest=bound,
        )
    return k


def _int_bounds(low, high) -> str:
    if low is not None and high is not None:
        return f"in {low}..{high}"
    return f">= {low}" if low is not None else f"<= {high}"


def choice(name: str, value, allowed, *, none_ok: bool = False, what=None, hint=None):
    """``value`` if it is one of ``allowed`` (or None with ``none_ok``).

    The message lists the choices and, for a near miss of a string choice,
    the closest one ("did you mean").
    """
    if (none_ok and value is None) or value in allowed:
        return value
    listed = ", ".join(map(repr, allowed)) + (" or None" if none_ok else "")
    nearest = None
    if isinstance(value, str) and value:
        names = [a for a in allowed if isinstance(a, str)]
        close = [a for a in names if a.lower().startswith(value.lower())] or difflib.get_close_matches(
            value, names, n=1
        )
        nearest = close[0] if close else None
    raise _fail(name, f"one of {listed}", repr(value), what=what, hint=hint, asked=value, nearest=nearest)


def count_range(name: str, value, low: int, high: int) -> tuple[int, int]:
    """A count or a ``(min, max)`` range of counts within ``low..high``, as ``(min, max)``."""
    rule = f"a count or a (min, max) range within {low}..{high}"
    pair = value if np.ndim(value) else (value, value)
    if len(pair) != 2 or not all(_whole(v) for v in pair):
        raise _fail(name, rule, repr(value), asked=value)
    lo, hi = int(pair[0]), int(pair[1])
    if not low <= lo <= hi <= high:
        a, b = min(max(lo, low), high), min(max(hi, low), high)
        nearest = None if a > b else (a if np.ndim(value) == 0 else (a, b))
        bound = low if lo < low else high if hi > high else None
        raise _fail(name, rule, repr(value), asked=value, bound=bound, nearest=nearest)
    return lo, hi


def _whole(v) -> bool:
    if isinstance(v, numbers.Integral) and not _is_text_or_bool(v):
        return True
    return isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer()


# -------------------------------------------------------------------- arrays
# dtype kinds that hold numbers: float, signed and unsigned integers
_NUMERIC_KINDS = frozenset("fiu")
_FLOAT = np.dtype(float)


def _floats(name: str, value, *, what=None, hint=None) -> np.ndarray:
    """``value`` as a float array; None, bools and strings (alone or inside) are a TypeError.

    ``np.asarray(x, dtype=float)`` alone would turn None into NaN, True into
    1.0 and "1.5" into 1.5, so the dtype numpy infers is looked at first.
    """
    if isinstance(value, np.ndarray):
        arr = value
    elif type(value) is float or (isinstance(value, numbers.Real) and not _is_text_or_bool(value)):
        return np.asarray(value, dtype=float)
    elif value is None or _is_text_or_bool(value):
        raise _not_a_number(name, value, rule="numeric", what=what, hint=hint)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as exc:  # ragged nesting
            raise _fail(name, "numeric", repr(value), what=what, hint=hint, asked=value) from exc
    if arr.dtype.kind not in _NUMERIC_KINDS and not _numbers_only(arr):
        raise _not_a_number(name, value, rule="numeric", what=what, hint=hint)
    try:
        return np.asarray(arr, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _fail(name, "numeric", repr(value), what=what, hint=hint, asked=value) from exc


def _numbers_only(arr: np.ndarray) -> bool:
    """An object array of real numbers (Fractions, Decimals), none of them a bool."""
    return arr.dtype.kind == "O" and all(
        isinstance(x, numbers.Real) and not _is_text_or_bool(x) for x in arr.reshape(-1).tolist()
    )


def finite(name: str, value, *, what=None, hint=None) -> np.ndarray:
    """``value`` as a float array (any shape); every entry finite."""
    arr = _floats(name, value, what=what, hint=hint)
    # A finite sum proves every entry finite (one cheap reduction); only when
    # it is not (NaN, inf, or an overflow of huge values) look entry by entry.
    if not math.isfinite(np.add.reduce(arr, axis=None)):
        bad = ~np.isfinite(arr)
        if bad.any():
            got, asked = _entry(name, arr, bad)
            raise _fail(name, "finite", got, what=what, hint=hint, asked=asked)
    return arr


def positive_array(name: str, value, *, what=None, hint=None) -> np.ndarray:
    """``value`` as a float array (any shape); every entry finite and > 0."""
    arr = _floats(name, value, what=what, hint=hint)
    # min() is NaN when any entry is (and NaN > 0 is False); max() catches inf
    if arr.size and not (np.minimum.reduce(arr, axis=None) > 0.0 and np.maximum.reduce(arr, axis=None) < math.inf):
        got, asked = _entry(name, arr, ~((arr > 0.0) & (arr < math.inf)))
        raise _fail(name, "finite and > 0", got, what=what, hint=hint, asked=asked, bound=0.0)
    return arr


def joint_vector(name: str, value) -> np.ndarray:
    """One finite value per joint as a 1-D array; a scalar is one joint."""
    arr = finite(name, value)
    if arr.ndim == 0:
        return arr.reshape(1)
    if arr.ndim != 1:
        raise _shape_error(name, "a scalar or a 1-D array of joint values", arr.shape)
    if arr.size == 0:
        raise _fail(name, "at least one joint value", "an empty array", verb="hold")
    return arr


def endpoints(q0, qf) -> tuple[np.ndarray, np.ndarray]:
    """Start ``q0`` and goal ``qf`` of a move: finite joint vectors of the same length."""
    if (
        type(q0) is np.ndarray
        and type(qf) is np.ndarray
        and q0.dtype == _FLOAT
        and qf.dtype == _FLOAT
        and q0.ndim == 1
        and q0.shape == qf.shape
        and q0.size
        # the common case in two dot products: a finite sum of squares puts every entry
        # below sqrt(max float) = 1.3e154, so each is finite and so is every qf - q0
        and math.isfinite(np.vdot(q0, q0) + np.vdot(qf, qf))  # vdot: no overflow warning
    ):
        return q0, qf
    q0 = joint_vector("q0", q0)
    qf = joint_vector("qf", qf)
    if q0.shape != qf.shape:
        sizes = (q0.shape[0], qf.shape[0])
        raise _fail("q0 and qf", "the same number of joints", f"{sizes[0]} and {sizes[1]}", verb="have", asked=sizes)
    # each is finite, but is the distance? (|q0| + |qf| bounds it, without numpy's overflow warning)
    if not math.isfinite(float(np.maximum.reduce(np.abs(q0))) + float(np.maximum.reduce(np.abs(qf)))):
        _require_finite_rise(q0, qf)
    return q0, qf


def _require_finite_rise(q0: np.ndarray, qf: np.ndarray) -> None:
    with np.errstate(over="ignore"):
        rise = qf - q0
    bad = ~np.isfinite(rise)
    if bad.any():
        j = int(np.argmax(bad))
        raise _fail(
            "qf - q0",
            "finite (a distance double precision can hold)",
            f"qf[{j}] - q0[{j}] = {float(qf[j])!r} - {float(q0[j])!r} = {float(rise[j])!r}",
            asked=float(rise[j]),
        )


def per_joint(name: str, value, n_joints: int) -> np.ndarray:
    """A finite scalar or ``(n_joints,)`` vector (or a 1-vector) broadcast to ``(n_joints,)``."""
    arr = finite(name, value)
    if arr.shape == (n_joints,):
        return arr
    if arr.ndim == 0 or arr.shape == (1,):
        return np.full(n_joints, float(arr.reshape(())))
    raise _shape_error(name, f"a scalar or have shape ({n_joints},) to match the joints", arr.shape)


def positive_per_joint(name: str, value, n_joints: int, *, what="a magnitude") -> np.ndarray:
    """Like :func:`per_joint`, and every entry finite and > 0 (a limit, a magnitude)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not 0.0 < value < math.inf:
            raise _fail(name, "finite and > 0", repr(value), what=what, asked=value, bound=0.0)
        return np.full(n_joints, float(value))
    if type(value) is np.ndarray and value.dtype == _FLOAT and value.shape == (n_joints,):
        arr = value  # already the float vector asked for: spare _floats its type checks
    else:
        arr = _floats(name, value, what=what)
    if arr.shape != (n_joints,):
        arr = per_joint(name, arr, n_joints)
    # min() is NaN when any entry is (and NaN > 0 is False); max() catches inf
    if not (np.minimum.reduce(arr) > 0.0 and np.maximum.reduce(arr) < math.inf):
        positive_array(name, arr, what=what)  # raises, naming the entry
    return arr


def scalar_or_per_joint(name: str, value, n_joints: int):
    """A finite Python float for a scalar (it broadcasts over the joints for
    free), else a finite ``(n_joints,)`` array (a boundary velocity, say)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(value):
            raise _fail(name, "finite", repr(value), asked=value)
        return float(value)
    if (
        type(value) is np.ndarray
        and value.dtype == _FLOAT
        and value.shape == (n_joints,)
        and math.isfinite(np.add.reduce(value))  # a finite sum: every entry finite
    ):
        return value
    arr = finite(name, value)
    if arr.ndim == 0:
        return float(arr)
    return per_joint(name, arr, n_joints)


def vector(name: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    """``size`` finite numbers (entries > 0 with ``positive``) as a flat array.

    Lenient about nesting: any array of ``size`` entries is flattened, and a
    single number is repeated ``size`` times (a position, a colour, gains).
    """
    arr = finite(name, value).reshape(-1)
    if arr.size == 1 and size > 1:
        arr = np.repeat(arr, size)
    if arr.shape != (size,):
        raise _fail(name, f"{size} numbers", f"{arr.size}: {np.asarray(value).tolist()!r}", asked=value)
    return positive_array(name, arr) if positive else arr


def stack_of(name: str, value, size: int, *, what=None, hint=None) -> np.ndarray:
    """A finite ``(size,)`` array or a stack ``(..., size)`` of them (joint
    configurations, planar points)."""
    arr = _floats(name, value, what=what, hint=hint)
    if arr.shape[-1:] != (size,):
        raise _shape_error(name, f"shape ({size},) or (..., {size})", arr.shape, verb="have", what=what, hint=hint)
    return finite(name, arr)


def rigid_transform(name: str, value) -> np.ndarray:
    """A finite 4 x 4 homogeneous transform whose rotation is proper and orthonormal."""
    T = finite(name, value)
    if T.shape != (4, 4):
        raise _shape_error(name, "a 4 x 4 homogeneous transform", T.shape)
    R = T[:3, :3]
    off = float(np.abs(R.T @ R - np.eye(3)).max())
    if off > 1e-6 or np.linalg.det(R) <= 0 or np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-12:
        raise _fail(
            name,
            "a rigid transform",
            f"a rotation part off orthonormal by {off:.3g} and last row {T[3].tolist()}",
            asked=off,
        )
    return T
