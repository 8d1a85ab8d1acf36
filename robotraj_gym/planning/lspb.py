"""Linear segments with parabolic blends for one segment (chapter eqs. 7.1-7.9).

Each joint accelerates at a constant rate for ``tb`` seconds (eq. 7.7),
cruises at ``v_max = acc * tb`` (eq. 7.8, eq. 7.3), and decelerates for the
last ``tb`` seconds (eq. 7.9); the profile is symmetric about ``t_h = tf/2``
(eqs. 7.1-7.2). Accelerations and velocities are given as magnitudes; the
sign follows the direction of motion, as the chapter's ``|acc|`` in eq. 7.6.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..validation import positive
from ._inputs import endpoint_vectors, largest, magnitudes, spread
from ._pieces import table_layout, table_of
from .errors import InfeasibleTrajectoryError, format_pair
from .results import LSPBTrajectory
from .trajectory import FloatArray, prime_joint_table

__all__ = ["blend_time", "lspb", "minimum_time"]

# Feasibility bounds are met "with equality" up to this relative rounding.
_BOUND_RTOL = 1e-12
# Blend times closer than this (relative to tf) are the same instant.
_SAME_INSTANT = 1e-12
# Below this x = 4 dist / (acc tf^2), eq. 7.6's tb = x tf / (2 (1 + sqrt(1 - x)))
# is below tf / 2 by far more than rounding: no clipping needed.
_NEAR_MINIMUM = 1.0 - 1e-6


def _raise_acc_too_small(acc: float, dist: float, tf: float, joint: int, segment: int | None = None) -> None:
    bound = 4.0 * dist / tf / tf
    asked_s, bound_s = format_pair(acc, bound)
    where = f"joint {joint}" if segment is None else f"joint {joint} in segment {segment}"
    raise InfeasibleTrajectoryError(
        f"acceleration {asked_s} is below the minimum 4*|{dist:.6g}|/{tf:.6g}^2 = {bound_s} for {where}: "
        f"it cannot move {dist:.6g} in {tf:.6g} s (with acceleration {asked_s} it needs "
        f"tf >= {2.0 * np.sqrt(dist / acc):.6g} s)",
        quantity="acceleration",
        asked=acc,
        bound=bound,
        kind="minimum",
        joint=joint,
        segment=segment,
    )


def _eq76_rows(delta: FloatArray, dist: FloatArray, tf: float, acc: FloatArray, check: bool, out: FloatArray) -> None:
    """Signed cruise velocity sign(delta) acc tb and blend time tb of eq. 7.6, per joint, into ``out`` ``(2, n)``.

    With r = dist / acc, x = 4 r / tf^2 and h = (1 + sqrt(1 - x)) / 2:
    tb = (r / tf) / h and acc tb = (dist / tf) / h. Dividing before
    multiplying keeps both finite wherever they are representable (acc near
    the float maximum, tf tiny), and the speed never goes through tb, so a tb
    too small to represent still gives the right cruise line. Both rows are
    worked on at once, ``[delta, r] / tf / h``, and the clipping that
    rounding near x = 1 needs is skipped when no x is near 1.
    """
    np.divide(dist, acc, out=out[1])
    out[0] = delta
    out /= tf
    x = np.divide(out[1], 0.25 * tf)  # 4 (r / tf) / tf: scaling by 4 is exact
    top = largest(x)  # no NaN: dist is finite, acc finite and > 0
    if top > 1.0:
        if check and top > 1.0 + _BOUND_RTOL:
            j = int(np.argmax(x > 1.0 + _BOUND_RTOL))
            _raise_acc_too_small(float(acc[j]), float(dist[j]), tf, j)
        np.minimum(x, 1.0, out=x)
    half_root = np.subtract(1.0, x, out=x)  # (1 + sqrt(1 - x)) / 2, in [1/2, 1]
    np.sqrt(half_root, out=half_root)
    half_root += 1.0
    half_root *= 0.5
    out /= half_root
    if top > _NEAR_MINIMUM:  # at the minimum acc, rounding must not make the blends overlap
        np.minimum(out[1], 0.5 * tf, out=out[1])


def _eq76(dist: FloatArray, tf: float, acc: FloatArray, check: bool) -> tuple[FloatArray, FloatArray]:
    """Blend time tb of eq. 7.6 and the cruise speed acc * tb it gives, per joint (:func:`_eq76_rows`)."""
    out = np.empty((2, dist.size))
    _eq76_rows(dist, dist, tf, acc, check, out)
    return out[1], out[0]


def blend_time(dist: npt.ArrayLike, tf: float, acc: npt.ArrayLike, *, check: bool = True) -> FloatArray:
    """Blend time ``tb`` of eq. 7.6 for distances ``abs(qf - qi)`` and magnitudes ``abs(acc)``, per joint.

    tb = tf/2 - sqrt(acc^2 tf^2 - 4 acc dist) / (2 acc), computed in the
    equivalent form 2 (dist / acc) / (tf (1 + sqrt(1 - x))), x = 4 dist / (acc tf^2),
    which has no cancellation for short moves, gives 0 for no move and does
    not overflow for accelerations near the float maximum.
    Raises :class:`InfeasibleTrajectoryError` when acc < 4 dist / tf^2
    (``check=False`` is for callers whose tf is feasible by construction and
    only rounding can put x above 1).
    """
    tb, _ = _eq76(np.asarray(dist, dtype=float), tf, np.asarray(acc, dtype=float), check)
    return tb


def _raise_speed_out_of_range(dist: float, tf: float, speed: float, joint: int, kind: str) -> None:
    bound = dist / tf if kind == "minimum" else 2.0 * dist / tf
    asked_s, bound_s = format_pair(speed, bound)
    if kind == "minimum":
        why = f"must be above |D|/tf = {bound_s}, or the joint never covers the distance in time"
    else:
        why = f"can be at most 2*|D|/tf = {bound_s}, or the two blends would overlap"
    raise InfeasibleTrajectoryError(
        f"velocity {asked_s} for joint {joint} moving {dist:.6g} in tf = {tf:.6g} s: the cruise velocity {why}",
        quantity="velocity",
        asked=speed,
        bound=bound,
        kind=kind,
        joint=joint,
    )


def _blend_from_speed(dist: FloatArray, tf: float, speed: FloatArray) -> tuple[FloatArray, bool | None]:
    """tb = tf - dist / V for a cruise speed V: (S1) and (S2) in docs/reference.md,
    section "Cruise speed to blend time" (``#cruise-speed-to-blend-time``).

    Feasible for dist / tf < V <= 2 dist / tf, i.e. tf/2 <= dist/V < tf; a
    joint that does not move stays still whatever V is. Also returns whether
    all joints blend for the same time (None: not known), which spares the
    caller a check.
    """
    cruise_time = dist / speed  # how long the move takes at V without blends
    longest, shortest = np.maximum.reduce(cruise_time), np.minimum.reduce(cruise_time)
    if longest >= tf:
        j = int(np.argmax(cruise_time >= tf))
        _raise_speed_out_of_range(float(dist[j]), tf, float(speed[j]), j, "minimum")
    half = 0.5 * tf * (1.0 - _BOUND_RTOL)
    tb = np.subtract(tf, cruise_time)
    np.minimum(tb, 0.5 * tf, out=tb)
    if shortest >= half:  # every joint moves, none too fast
        return tb, bool(longest - shortest <= _SAME_INSTANT * max(tf, 1.0))
    too_fast = (cruise_time < half) & (dist > 0)
    if too_fast.any():
        j = int(np.argmax(too_fast))
        _raise_speed_out_of_range(float(dist[j]), tf, float(speed[j]), j, "maximum")
    tb[dist == 0] = 0.0
    return tb, None


def minimum_time(dist: npt.ArrayLike, acc: npt.ArrayLike, speed: npt.ArrayLike) -> FloatArray:
    """Shortest duration per joint under ``abs(qd) <= speed`` and ``abs(qdd) <= acc``.

    Trapezoidal when dist >= speed^2 / acc (tf = dist/speed + speed/acc),
    otherwise triangular (tf = 2 sqrt(dist / acc)).
    """
    dist, acc, speed = (np.asarray(x, dtype=float) for x in (dist, acc, speed))
    reaches_speed = dist >= speed * speed / acc
    trapezoid = dist / speed + speed / acc
    triangle = 2.0 * np.sqrt(dist / acc)
    durations: FloatArray = np.where(reaches_speed, trapezoid, triangle)
    return durations


# The planner's numbers, one row each per joint, from which one matrix
# product gives every piece: [theta_i, theta_f, a, a*tb, tb, a*tb^2, tf]
# (signed acceleration and cruise velocity, eq. 7.3).
_Q0, _QF, _ACC, _CRUISE, _TB, _CRUISE_TB, _TF = range(7)
_N_ROWS = 7

# The derivatives sample() evaluates, for which the table is made with the pieces.
_SAMPLE_ORDERS = (0, 1, 2)


def _piece_matrix() -> FloatArray:
    """``(rows, 7, 3)``: the :class:`~robotraj_gym.planning._pieces.JointTable` rows of the three
    pieces (end and start time, then the coefficient rows sample() needs) as combinations of the
    planner rows. The last piece "ends" at 2 tf, past every time it is evaluated at.

    Pieces (local time from the piece start): eq. 7.7, theta_i + a t^2 / 2
    from 0; eq. 7.8, the line theta_i + a tb^2 / 2 (eq. 7.4) + a tb t from
    tb; eq. 7.9, theta_f - a tb^2 / 2 + a tb t - a t^2 / 2 from tf - tb.
    """
    coeffs = np.zeros((3, 3, _N_ROWS))  # (piece, power, planner row)
    coeffs[0, 0, _Q0] = 1.0
    coeffs[0, 2, _ACC] = 0.5
    coeffs[1, 0, _Q0], coeffs[1, 0, _CRUISE_TB] = 1.0, 0.5
    coeffs[1, 1, _CRUISE] = 1.0
    coeffs[2, 0, _QF], coeffs[2, 0, _CRUISE_TB] = 1.0, -0.5
    coeffs[2, 1, _CRUISE] = 1.0
    coeffs[2, 2, _ACC] = -0.5
    op, _ = table_layout(3, _SAMPLE_ORDERS)
    table = np.zeros((2 + op.shape[0], _N_ROWS, 3))
    table[0, _TB, 0] = 1.0  # ends: tb, tf - tb, 2 tf
    table[0, _TF, 1], table[0, _TB, 1] = 1.0, -1.0
    table[0, _TF, 2] = 2.0
    table[1] = np.roll(table[0], 1, axis=1)  # starts: 0, tb, tf - tb
    table[1, :, 0] = 0.0
    table[2:] = np.matmul(op, coeffs).transpose(1, 2, 0)
    return _readonly(table)


def _readonly(arr: FloatArray) -> FloatArray:
    arr.setflags(write=False)
    return arr


_PIECES = _piece_matrix()
_TABLE_ROWS = table_layout(3, _SAMPLE_ORDERS)[1]
# Rows 2-4 of the table (1-3 of the gathered ones) are the coefficients c_0, c_1, c_2 themselves.
assert _TABLE_ROWS[0] == (1, 2, 3)


def lspb(
    q0: npt.ArrayLike,
    qf: npt.ArrayLike,
    *,
    tf: float | None = None,
    acc: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
) -> LSPBTrajectory:
    """Linear segment with parabolic blends from ``q0`` to ``qf``.

    Give exactly two of ``tf``, ``acc``, ``v_max``:

    * ``tf`` and ``acc``: eq. 7.6 for every joint with the shared ``tf``
      (Example 7.1). Needs ``acc >= 4 |qf - q0| / tf^2``.
    * ``tf`` and ``v_max``: the cruise velocity is ``v_max`` and
      ``tb = tf - |qf - q0| / v_max``; needs
      ``|qf - q0| / tf < v_max <= 2 |qf - q0| / tf``.
    * ``acc`` and ``v_max``: the minimum-time profile under both limits
      (triangular where ``v_max`` is not reached). The slowest joint sets
      ``tf``; the others are re-planned with eq. 7.6 for that ``tf`` at their
      own ``acc``, so all joints start and stop together and none exceeds
      its limits.

    ``acc`` and ``v_max`` are magnitudes, scalar or per joint. A joint that
    does not move stays still (``tb = v_max = acc = 0``).

    The returned :class:`~robotraj_gym.planning.LSPBTrajectory` carries
    ``tb`` (blend time per joint), ``v_max`` (signed cruise velocity),
    ``acc`` (signed acceleration of the first blend), ``tf``, and
    ``blend_intervals`` (``(2, 2, n)``: start and end of both blends of every
    joint, which plots shade).

    Raises
    ------
    InfeasibleTrajectoryError
        When the limits cannot produce the move, with the bound in numbers.
    ValueError
        For non-finite input, ``tf <= 0``, magnitudes <= 0, shape mismatch,
        or not exactly two of the three parameters.
    """
    q0, qf = endpoint_vectors(q0, qf)
    if (tf is None) + (acc is None) + (v_max is None) != 1:
        given = [name for name, val in (("tf", tf), ("acc", acc), ("v_max", v_max)) if val is not None]
        raise ValueError(f"lspb needs exactly two of tf, acc, v_max; got {given or 'none'}")
    n = q0.size
    rows = np.empty((_N_ROWS, n))
    shared = None  # whether all joints blend for the same time, when known
    delta = qf - q0
    dist = np.abs(delta)
    if tf is not None:
        tf = positive("tf", tf)
        if acc is not None:
            acc_mag = magnitudes("acc", acc, n)
            _eq76_rows(delta, dist, tf, acc_mag, True, rows[_CRUISE : _TB + 1])
            np.multiply(np.sign(delta), acc_mag, out=rows[_ACC])
        else:
            speed = magnitudes("v_max", v_max, n)
            tb, shared = _blend_from_speed(dist, tf, speed)
            # still joints (shared is None) have tb = 0 and no acceleration
            acc_mag = speed / tb if shared is not None else speed / np.where(tb > 0, tb, np.inf)
            rows[_ACC] = acc_mag
            rows[_CRUISE] = speed
            rows[_ACC : _CRUISE + 1] *= np.sign(delta)
            rows[_TB] = tb
    else:
        acc_mag = magnitudes("acc", acc, n)
        speed = magnitudes("v_max", v_max, n)
        tf = largest(minimum_time(dist, acc_mag, speed))
        if tf == 0.0:
            return _standstill(q0)
        _eq76_rows(delta, dist, tf, acc_mag, False, rows[_CRUISE : _TB + 1])  # tf >= every joint's own minimum
        np.multiply(np.sign(delta), acc_mag, out=rows[_ACC])
    return _trajectory(rows, q0, qf, tf, shared)


def _trajectory(rows: FloatArray, q0: FloatArray, qf: FloatArray, tf: float, shared: bool | None) -> LSPBTrajectory:
    """The plan of eqs. 7.7-7.9 from the signed accelerations, cruise velocities and blend times in ``rows``.

    One matrix product makes the per-joint table the evaluator gathers
    from; the coefficients are a view of it. Finite, since a feasible tf
    keeps dist / tf below acc tf / 4.
    """
    n = q0.size
    rows[_Q0] = q0
    rows[_QF] = qf
    np.multiply(rows[_CRUISE], rows[_TB], out=rows[_CRUISE_TB])
    rows[_TF] = tf
    table = np.matmul(rows.T, _PIECES)  # (table rows, n, 3)
    rows.setflags(write=False)  # the facts below are views of it, read-only from the start
    tb = rows[_TB]
    breaks = np.empty((4, n))
    breaks[:3] = table[1].T
    breaks[3] = tf
    breaks.setflags(write=False)
    if shared is None:
        shared = n == 1 or spread(tb) <= _SAME_INSTANT * max(tf, 1.0)
    if shared:
        shared_breaks = breaks[:, 0].copy()
        shared_breaks.setflags(write=False)
    traj = LSPBTrajectory._planned(
        shared_breaks if shared else breaks,
        _readonly(table[2:5].transpose(2, 0, 1)),  # (piece, power, joint)
        (tb, rows[_CRUISE], rows[_ACC], tf, _blends(breaks)),
    )
    return traj if shared else prime_joint_table(traj, _SAMPLE_ORDERS, table_of(table, _TABLE_ROWS))


def _blends(breaks: FloatArray) -> FloatArray:
    """(2, 2, n): [start, end] of the two blends of every joint, for plots.

    The per-joint breakpoints are [0, tb, tf - tb, tf], so this is a view.
    """
    return breaks.reshape(2, 2, -1)


def _standstill(q0: FloatArray) -> LSPBTrajectory:
    """Zero-duration plan for a move of zero length."""
    n = q0.size
    zero = np.zeros(n)
    coeffs = np.stack([q0, zero, zero])[None]
    return LSPBTrajectory.construct_fast(
        np.array([0.0, 0.0]), coeffs, tb=zero, v_max=zero, acc=zero, tf=0.0, blend_intervals=np.zeros((2, 2, n))
    )
