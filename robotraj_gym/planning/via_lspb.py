"""Craig's linear segments with parabolic blends through via points (chapter section 7.4, Fig. 7.11).

:func:`lspb_via` plans a trajectory through a sequence of points: a straight
line for every segment and a parabolic blend at every point. The blends are
centred on the via times, so the path passes near, not through, the interior
points unless ``pass_through=True`` (Craig's pseudo via points). The
equations are in docs/reference.md, sections "LSPB through via points"
(``#lspb-through-via-points-section-74``) and "Where the blends sit, and the
via error" (``#where-the-blends-sit-and-the-via-error``).

Points are ``(p, n_joints)``: one row per point, one column per joint; a
flat list of ``p`` numbers is one joint.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ..validation import finite, positive, positive_array, positive_per_joint
from ._inputs import SMALL
from ._pieces import table_layout, table_of
from ._via_common import heuristic_rule, via_points
from .errors import InfeasibleTrajectoryError, format_pair
from .lspb import minimum_time
from .results import LSPBViaTrajectory
from .trajectory import FloatArray, owned, prime_joint_table

__all__ = ["lspb_via"]

# Feasibility bounds are met "with equality" up to this relative rounding
# (the same tolerance as the single-segment LSPB).
_BOUND_RTOL = 1e-12

# pass_through: each segment lends this fraction of its duration to the
# straight line through the via point at either of its ends.
_PSEUDO_FRACTION = 0.25


# --------------------------------------------------------------------------- input
def _segment_durations(durations: npt.ArrayLike, p: int) -> FloatArray:
    if type(durations) is np.ndarray and durations.shape == (p - 1,) and durations.dtype == np.float64 and p <= SMALL:
        entries = durations.tolist()
        if math.hypot(*entries) < math.inf and min(entries) > 0.0:  # finite (no NaN), then every entry > 0
            copied: FloatArray = durations.copy()
            return copied
    t_d = owned("durations", durations)
    if t_d.shape != (p - 1,):
        raise ValueError(f"durations must have one entry per segment, shape ({p - 1},), got shape {t_d.shape}")
    return positive_array("durations", t_d)


def _acceleration_magnitudes(acc: npt.ArrayLike, p: int, n: int) -> FloatArray:
    """``acc`` as magnitudes per point and joint ``(p, n)``: scalar, per joint ``(n,)`` or ``(p, n)``."""
    if isinstance(acc, (int, float)) and not isinstance(acc, bool):
        out = np.empty((p, n))
        out.fill(positive("acc", acc, what="a magnitude"))
        return out
    arr = finite("acc", acc)
    if arr.ndim == 0 or arr.shape == (n,):
        out = np.empty((p, n))
        out[...] = arr
        arr = out
    elif arr.shape != (p, n):
        raise ValueError(
            f"acc must be a scalar, one value per joint ({n},) or one per point and joint ({p}, {n}), got shape {arr.shape}"
        )
    return positive_array("acc", arr, what="a magnitude")


# ---------------------------------------------------------------- Craig's LSPB
class _Plan(NamedTuple):
    """Craig's quantities for points (P, n) and segment durations (P-1,): views of one buffer
    (:func:`_layout`), in which :func:`_pieces` adds what the evaluation table needs."""

    v: FloatArray  # (P-1, n) linear-segment velocities
    dv: FloatArray  # (P, n) velocity change across every blend
    tb: FloatArray  # (P, n) blend durations
    t_linear: FloatArray  # (P-1, n) linear durations, negative where blends overlap
    reach: FloatArray  # (P-1, n) segments that start or end at rest: 2 D / (a t_d^2), must be <= 1; zero elsewhere
    padded: FloatArray  # (P+1, n) v with the rest before and after the motion: v is padded[1:-1]
    buffer: FloatArray  # (_layout(P).rows, n): all of the above and the table's sources


# The segments that start or end at rest.
_END_SEGMENTS = np.array([0, -1])
# The largest reach ratio that counts as feasible.
_REACH = 1.0 + _BOUND_RTOL

# The derivatives sample() evaluates, for which the table is made with the pieces,
# and the rows of that table the evaluator reads for them.
_SAMPLE_ORDERS = (0, 1, 2)
_TABLE_ROWS = table_layout(3, _SAMPLE_ORDERS)[1]


def _cruise_speed(dist_per_t: FloatArray, reach: FloatArray) -> FloatArray:
    """The speed a t_b of eq. 7.6 in a form that needs no a: 2 D / (t_d (1 + sqrt(1 - x))), from D / t_d.

    ``lspb.blend_time`` writes eq. 7.6 as t_b = 2 D / (a t_f (1 + sqrt(1 - x)))
    with the reach ratio x = 4 D / (a t_f^2); times a, the speed. Dividing D
    by t_d first (the caller's ``dist_per_t``) keeps it finite for the tiny
    segments that v_max timing gives tiny moves; it is then divided by
    (1 + sqrt(1 - x)) / 2, which is the same. Where x > 1 the move is infeasible: the root is
    clipped so the numbers stay finite, and the caller reports the joint.
    """
    root = np.subtract(1.0, reach)
    np.maximum(root, 0.0, out=root)
    np.sqrt(root, out=root)
    root += 1.0
    root *= 0.5
    speed: FloatArray = np.divide(dist_per_t, root, out=root)
    return speed


def _single_segment_speed(
    dist_per_t: FloatArray, t_d: FloatArray, acc_start: FloatArray, acc_end: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Cruise speed of a two-point plan whose blends may use different accelerations, from ``D / t_d``.

    Rising from rest at a_0 and stopping at a_1 covers D = V t_d - V^2 / a_h
    with a_h = 2 a_0 a_1 / (a_0 + a_1): a single LSPB with acceleration a_h,
    so eq. 7.6 again, with reach ratio 4 D / (a_h t_d^2) <= 1.
    """
    acc = 2.0 * acc_start * acc_end / (acc_start + acc_end)
    reach = 4.0 * dist_per_t / (acc * t_d)
    return _cruise_speed(dist_per_t, reach), reach


def _ends(segments: int) -> slice:
    """The first and last of ``segments`` rows as a slice (a view, no copy); the only one for one segment."""
    return slice(0, None, segments - 1) if segments > 1 else slice(0, 1)


def _linear_velocities(
    q: FloatArray, t_d: FloatArray, acc: FloatArray, padded: FloatArray | None = None, reach: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Velocities of the linear segments, padded with the rest at both ends ``(P+1, n)``, and the
    end segments' reach ratios ``(P-1, n)``.

    Interior segments: v_jk = (q_k - q_j) / t_djk. The first and last
    segments also contain a whole blend, so they move faster
    (docs/reference.md, ``#first-and-last-segments``): v = (D / t_d) / h
    with h = (1 + sqrt(1 - x)) / 2 (:func:`_cruise_speed`). Row k + 1 of the
    padded array is segment k; rows 0 and P are the zero velocity before
    and after the motion, so the velocity change at every blend is one
    difference (:func:`_blend_durations`). Given ``padded`` and ``reach``
    (views of a plan's buffer) are written in place: ``padded``'s first and
    last rows must hold zeros already, ``reach`` zeros between its first
    and last row.
    """
    segments = q.shape[0] - 1
    if padded is None or reach is None:
        padded, reach = np.zeros((segments + 2, q.shape[1])), np.zeros((segments, q.shape[1]))
    ends = _ends(segments)
    v = padded[1:-1]
    D = np.subtract(q[1:], q[:-1], out=v)
    if min(t_d.tolist()) > 0.0:
        v /= t_d[:, None]
        t_end = t_d[ends, None]
    else:  # only the v_max timing yields zero-length segments, and only where nothing moves (D = 0 stays)
        moving = t_d > 0.0
        np.divide(D, t_d[:, None], out=v, where=moving[:, None])
        t_end = np.where(moving[ends], t_d[ends], 1.0)[:, None]  # any stand-in for a length that moves nothing
    if segments == 1:
        speed, reach[0] = _single_segment_speed(np.abs(v[0]), t_end[0], acc[0], acc[1])  # |D / t_d|
        np.copysign(speed, v[0], out=v[0])
        return padded, reach
    # first and last segment: the halves of an LSPB (:func:`_end_speeds`), in place on v = D / t_d
    end_v, end_reach = v[ends], reach[ends]
    _end_speeds(end_v, end_reach, acc[_ends(segments + 1)], t_end)
    return padded, reach


def _end_speeds(v: FloatArray, reach: FloatArray, acc: FloatArray, t_d: FloatArray) -> None:
    """Cruise velocities of Craig's first and last segments, in place, and their reach ratios.

    The first segment accelerates from rest for t_1 and then follows the line
    that reaches the next point at t_d: t_1 = t_d - sqrt(t_d^2 - 2 D / a).
    That is the first half of a single LSPB moving 2 D in 2 t_d, so eq. 7.6
    gives it, with reach ratio x = 2 D / (a t_d^2) <= 1; the last segment
    mirrors it. ``v`` ``(2, n)`` holds D / t_d and becomes (D / t_d) / h,
    h = (1 + sqrt(1 - x)) / 2 (:func:`_cruise_speed`); x goes into ``reach``.
    ``acc`` is ``(2, n)``, ``t_d`` ``(2, 1)``.
    """
    np.multiply(acc, 0.5 * t_d, out=reach)
    np.divide(np.abs(v), reach, out=reach)
    root = np.subtract(1.0, reach)
    np.maximum(root, 0.0, out=root)  # infeasible where x > 1: kept finite, the caller reports it
    np.sqrt(root, out=root)
    root += 1.0
    v /= root
    v *= 2.0  # dividing by h = (1 + root) / 2


def _blend_durations(
    padded: FloatArray,
    acc: FloatArray,
    dv: FloatArray | None = None,
    tb: FloatArray | None = None,
    abs_dv: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Velocity change (P, n) at every blend and its duration t_k = abs(v_kl - v_jk) / abs(a_k).

    The arm starts and ends at rest, so the first blend goes from 0 and the
    last one to 0: the same rule covers Craig's t_1 and t_n, one difference
    of the padded velocities (:func:`_linear_velocities`). Into ``dv`` and
    ``tb`` when given, and abs(dv) into ``abs_dv`` (else into ``tb``).
    """
    dv = np.subtract(padded[1:], padded[:-1], out=dv)
    speed_change = np.abs(dv, out=abs_dv if abs_dv is not None else tb)
    tb = np.divide(speed_change, acc, out=tb)
    return dv, tb


@functools.lru_cache(maxsize=64)
def _halves(points: int) -> FloatArray:
    """``(P, 1)``: 1/2 of every blend counts towards each of its segments, the whole first and last blend."""
    weights = np.full((points, 1), 0.5)
    weights[[0, -1]] = 1.0
    weights.setflags(write=False)
    return weights


def _time_in_blends(tb: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """How long each segment spends blending (P-1, n): t_j/2 + t_k/2, whole blends at the ends.

    ``out``, when given, is ``(P, n)`` scratch whose first P-1 rows get the result.
    """
    part = np.multiply(tb, _halves(tb.shape[0]), out=out)
    taken: FloatArray = np.add(part[:-1], part[1:], out=part[:-1])
    return taken


def _linear_durations(t_d: FloatArray, tb: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """t_jk = t_djk - t_j / 2 - t_k / 2, with whole blends in the first and last segments (``out`` as
    in :func:`_time_in_blends`)."""
    taken = _time_in_blends(tb, out)
    t_linear: FloatArray = np.subtract(t_d[:, None], taken, out=taken)
    return t_linear


class _Layout(NamedTuple):
    """Row ranges of a plan's buffer ``(rows, n)``: Craig's quantities, then the sources that
    :func:`_pieces` gathers the evaluation table from."""

    padded: slice  # P+1 rows: the padded linear velocities, rest at both ends (c_1 of every piece)
    inf: int  # a row of inf (the end of every joint's last piece), right after padded
    dv: slice  # P rows
    abs_dv: slice  # P rows: abs(dv), for the via error
    tb: slice  # P rows
    t_linear: slice  # P rows: P-1 of t_linear and a row of scratch
    reach: slice  # P-1 rows
    acc: slice  # P rows: signed blend accelerations (2 c_2 of the blends)
    half_acc: slice  # P rows: c_2 of the blends
    c0: slice  # 2P rows: where every blend starts, q_k - v_in t_k / 2, then every line, q_k + v_out t_k / 2
    breaks: slice  # 2P rows: every blend's start and end, point by point
    rows: int


@functools.lru_cache(maxsize=64)
def _layout(P: int) -> _Layout:
    """The rows of a plan's buffer for P points, block after block in :class:`_Layout` order."""
    edges = list(itertools.accumulate((0, P + 1, 1, P, P, P, P, P - 1, P, P, 2 * P, 2 * P)))
    blocks = [slice(lo, hi) for lo, hi in itertools.pairwise(edges)]
    padded, _, dv, abs_dv, tb, t_linear, reach, acc, half_acc, c0, breaks = blocks
    return _Layout(padded, edges[1], dv, abs_dv, tb, t_linear, reach, acc, half_acc, c0, breaks, rows=edges[-1])


def _craig_plan(q: FloatArray, t_d: FloatArray, acc: FloatArray) -> _Plan:
    P, n = q.shape
    rows = _layout(P)
    buffer = np.zeros((rows.rows, n))  # padded's first and last rows, and reach between the end segments
    buffer[rows.inf] = np.inf
    padded, reach = _linear_velocities(q, t_d, acc, buffer[rows.padded], buffer[rows.reach])
    dv, tb = _blend_durations(padded, acc, buffer[rows.dv], buffer[rows.tb], buffer[rows.abs_dv])
    t_linear = _linear_durations(t_d, tb, buffer[rows.t_linear])
    return _Plan(padded[1:-1], dv, tb, t_linear, reach, padded, buffer)


def _shortest_line(plan: _Plan) -> float:
    """The shortest linear duration when every end segment can be covered, else -inf: at least 0
    means no :func:`_violations` and nothing to clip (NaN fails that too, so it takes the full check)."""
    if not np.maximum.reduce(plan.reach, axis=None) <= _REACH:
        return -math.inf
    shortest: float = np.minimum.reduce(plan.t_linear, axis=None)
    return shortest


def _violations(plan: _Plan, t_d: FloatArray) -> npt.NDArray[np.bool_]:
    """(P-1, n): True where a segment cannot hold its blends or cannot be covered at all."""
    # written so that a NaN (from absurdly short segments) counts as a violation
    fits = plan.t_linear >= -_BOUND_RTOL * t_d[:, None]
    return ~fits | (plan.reach > 1.0 + _BOUND_RTOL)


def _is_feasible(q: FloatArray, t_d: FloatArray, acc: FloatArray) -> bool:
    plan = _craig_plan(q, t_d, acc)
    return not _violations(plan, t_d).any()


def _smallest_scale(works: Callable[[float], bool], limit: int = 1100) -> float:
    """Smallest s > 1 with ``works(s)``, for a ``works`` that is False at 1 and True from some s on.

    Doubling brackets it, bisection narrows it; the returned s always works.
    ``inf`` when no float scale does (segments too short to compute with).
    """
    lo, hi = 1.0, 2.0
    for _ in range(limit):
        if works(hi):
            break
        lo, hi = hi, 2.0 * hi
    else:
        return math.inf
    for _ in range(80):
        if hi - lo <= 1e-13 * hi:
            break
        mid = 0.5 * (lo + hi)
        if works(mid):
            hi = mid
        else:
            lo = mid
    return hi


# ------------------------------------------------------------- timing by v_max
def _end_segment_time(dist: FloatArray, speed: FloatArray, acc: FloatArray) -> FloatArray:
    """Shortest first/last segment that keeps ``abs(v) <= speed``: D/V + V/(2a), or sqrt(2D/a) if V is out of reach."""
    reaches_speed = 2.0 * acc * dist >= speed * speed
    return np.where(reaches_speed, dist / speed + speed / (2.0 * acc), np.sqrt(2.0 * dist / acc))


def _durations_for_speed(q: FloatArray, speed: FloatArray, acc: FloatArray) -> FloatArray:
    """Segment durations from per-joint speed limits, each set by its slowest joint.

    First each segment gets the time its slowest joint needs at ``speed``
    (first and last segments include their accelerating blend; a two-point
    plan is the single-segment minimum time). Lengthening a segment only
    lowers ``abs(v)``, so the blend at a point can never last longer than
    ``max(abs(v_in), abs(v_out), abs(v_out - v_in)) / abs(a)`` with the velocities of that
    first guess; every segment is then lengthened, if needed, until half of
    each neighbouring bound (the whole one at the ends) fits. The result is
    always feasible and no joint exceeds ``speed``.
    """
    dist = np.abs(q[1:] - q[:-1])
    if dist.shape[0] == 1:
        harmonic = 2.0 * acc[0] * acc[1] / (acc[0] + acc[1])
        return np.array([minimum_time(dist[0], harmonic, speed).max()])
    needed = dist / speed
    needed[_END_SEGMENTS] = _end_segment_time(dist[_END_SEGMENTS], speed, acc[_END_SEGMENTS])
    t_d = needed.max(axis=1)
    padded, _ = _linear_velocities(q, t_d, acc)
    dv, _ = _blend_durations(padded, acc)
    v = padded[1:-1]
    longest_blend = np.abs(dv)  # |v_out - v_in|, then the larger of it, |v_in| and |v_out|
    speeds = np.abs(v)
    np.maximum(longest_blend[1:], speeds, out=longest_blend[1:])
    np.maximum(longest_blend[:-1], speeds, out=longest_blend[:-1])
    longest_blend /= acc
    durations: FloatArray = np.maximum(t_d, _time_in_blends(longest_blend).max(axis=1))
    return durations


# ------------------------------------------------------- pass through (pseudo)
class _Expanded(NamedTuple):
    q: FloatArray  # (P, n) points the equations are applied to
    t_d: FloatArray  # (P-1,)
    acc: FloatArray  # (P, n)
    real: npt.NDArray[np.intp]  # indices of the user's points among them


def _with_pseudo_points(q: FloatArray, t_d: FloatArray, acc: FloatArray) -> _Expanded:
    """Craig's pseudo via points: the path crosses every interior point exactly.

    Around each interior point q_k (time T_k) two pseudo points go on the
    straight line through (T_k, q_k) whose slope m_k is Craig's heuristic via
    velocity (:func:`~robotraj_gym.planning.heuristic_velocities`; zero where the motion turns
    around, so the arm passes q_k at rest): one at T_k - t_d(k-1)/4, one at
    T_k + t_d(k)/4, i.e. every segment lends a quarter of its time to each
    end. The point q_k itself stays in the list between them. Both of its
    neighbouring segments then have velocity m_k, its blend has zero length,
    and Craig's equations, unchanged, put the trajectory on q_k at T_k;
    feasible exactly when the pseudo points' blends end before T_k.
    """
    p, n = q.shape
    slope = heuristic_rule(q, t_d[:, None], 0.0, 0.0)[1:-1]
    lead_in = _PSEUDO_FRACTION * t_d[:-1]  # time before T_k on the line
    lead_out = _PSEUDO_FRACTION * t_d[1:]  # time after T_k
    inner = np.empty((p - 2, 3, n))
    inner[:, 0] = q[1:-1] - slope * lead_in[:, None]
    inner[:, 1] = q[1:-1]
    inner[:, 2] = q[1:-1] + slope * lead_out[:, None]
    points = np.concatenate([q[:1], inner.reshape(-1, n), q[-1:]])
    durations = np.empty(3 * p - 5)
    durations[0::3] = t_d * (1.0 - 2.0 * _PSEUDO_FRACTION)
    durations[0] = t_d[0] * (1.0 - _PSEUDO_FRACTION)
    durations[-1] = t_d[-1] * (1.0 - _PSEUDO_FRACTION)
    durations[1::3] = lead_in
    durations[2::3] = lead_out
    accs = np.concatenate([acc[:1], np.repeat(acc[1:-1], 3, axis=0), acc[-1:]])
    real = np.concatenate([[0], 3 * np.arange(1, p - 1) - 1, [3 * p - 5]])
    return _Expanded(points, durations, accs, real)


# ----------------------------------------------------------------- the pieces
@functools.lru_cache(maxsize=64)
def _gather_index(P: int, n: int) -> npt.NDArray[np.intp]:
    """``(6, n, 2P-1)``: for every entry of the evaluation table, its place in the flat plan buffer.

    Table rows (:func:`~robotraj_gym.planning._pieces.table_of`): piece ends, starts, c_0, c_1,
    c_2 and 2 c_2, joint by joint, pieces blend 0, line 0, blend 1, ..., blend P-1. A line has
    no acceleration: its c_2 comes from the zero row in front of the velocities.
    """
    rows = _layout(P)
    m = 2 * P - 1
    blend, line = np.arange(P), np.arange(P - 1)
    zero = rows.padded.start
    index = np.empty((6, m), dtype=np.intp)
    index[0, :-1] = rows.breaks.start + np.arange(1, m)
    index[0, -1] = rows.inf
    index[1] = rows.breaks.start + np.arange(m)
    index[2, 0::2], index[2, 1::2] = rows.c0.start + blend, rows.c0.start + P + line
    index[3, 0::2], index[3, 1::2] = rows.padded.start + blend, rows.padded.start + line + 1
    index[4, 0::2], index[4, 1::2] = rows.half_acc.start + blend, zero
    index[5, 0::2], index[5, 1::2] = rows.acc.start + blend, zero
    flat: npt.NDArray[np.intp] = index[:, None, :] * n + np.arange(n)[None, :, None]
    flat.setflags(write=False)
    return flat


@functools.lru_cache(maxsize=64)
def _blend_reach(P: int) -> FloatArray:
    """``(P, 2, 1)``: each blend's start and end as multiples of t_k from its point's time.

    Interior blends are centred on their point (-1/2, 1/2); the first
    starts at 0 (0, 1), the last ends at the total time (-1, 0).
    """
    reach = np.empty((P, 2, 1))
    reach[:, 0], reach[:, 1] = -0.5, 0.5
    reach[0] = ((0.0,), (1.0,))
    reach[-1] = ((-1.0,), (0.0,))
    reach.setflags(write=False)
    return reach


# Blend starts step back from q_k by v_in t_k / 2, lines step on by v_out t_k / 2.
_HALF_STEPS = np.array([-0.5, 0.5]).reshape(2, 1, 1)
_HALF_STEPS.setflags(write=False)


# Lines at least this long (relative to the duration) keep the blends in order by far more than
# the rounding of their ends (a few units in the last place of the duration).
_SPACED = 1e-12


def _pieces(
    q: FloatArray, times: FloatArray, plan: _Plan, acc: FloatArray, *, spaced: bool = False
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per-joint breakpoints (P, 2, n), the evaluation table of the pieces (blend, line, blend, ...,
    blend) and the signed blend accelerations (P, n).

    ``breaks[k]`` is the [start, end] of the blend at point k; read row by
    row it is every joint's breakpoints. Interior blends are centred on
    their point's time; the first starts at 0 and the last ends at the total
    time. A blend at q_k starts on the incoming line at q_k - v_in t_k / 2
    and leaves on the outgoing one at q_k + v_out t_k / 2 (for the first and
    last blends too, since they start and end at rest).

    The table ``(6, n, 2P-1)`` is what :func:`~robotraj_gym.planning._pieces.joint_table`
    makes for position, velocity and acceleration (every piece's end and
    start, c_0, c_1, c_2, 2 c_2): every quantity is computed once per point,
    on whole ``(P, n)`` blocks of the plan's buffer, and one gather with a
    cached index lays them out as the table. The coefficients ``(2P-1, 3, n)``
    are a view of it. ``spaced``: every line lasts at least ``_SPACED`` of the
    duration, so the breakpoints are in order as computed.
    """
    P, n = q.shape
    rows = _layout(P)
    buffer = plan.buffer
    signed_acc = np.sign(plan.dv, out=buffer[rows.acc])
    signed_acc *= acc
    np.multiply(signed_acc, 0.5, out=buffer[rows.half_acc])
    # v_in and v_out of every blend (the last v_out is the rest after the motion): rows k and k+1 of padded
    step = buffer[rows.c0].reshape(2, P, n)
    np.multiply(plan.padded[:-1], plan.tb, out=step[0])
    np.multiply(plan.padded[1:], plan.tb, out=step[1])
    step *= _HALF_STEPS
    step += q
    breaks = buffer[rows.breaks].reshape(P, 2, n)
    np.multiply(plan.tb[:, None, :], _blend_reach(P), out=breaks)
    breaks += times[:, None, None]
    if not spaced:  # rounding must not reorder touching pieces, nor put one past the end
        flat = buffer[rows.breaks]
        np.maximum.accumulate(flat, axis=0, out=flat)
        np.minimum(flat, times[-1], out=flat)
    table: FloatArray = buffer.reshape(-1).take(_gather_index(P, n))
    return breaks, table, signed_acc


# ------------------------------------------------------------------- messages
def _segment_label(e: int, expanded: _Expanded | None) -> tuple[int, str]:
    """The user's segment index for segment ``e`` of the planned points, and words for it."""
    if expanded is None:
        return e, f"segment {e} (points {e} -> {e + 1})"
    segment = (e + 1) // 3
    if e % 3 == 0:
        return segment, f"segment {segment} (between the pseudo via points around points {segment} and {segment + 1})"
    via = segment + (e % 3 == 1)
    side = "before" if e % 3 == 1 else "after"
    return segment, f"segment {segment}, on the line through via point {via} ({side} it, pass_through)"


def _user_point(i: int, expanded: _Expanded | None) -> int:
    """The user's point a planned point belongs to (pseudo points belong to their via point)."""
    return i if expanded is None else (i + 2) // 3


def _raise_infeasible(
    q: FloatArray,
    t_d: FloatArray,
    acc: FloatArray,
    plan: _Plan,
    bad: npt.NDArray[np.bool_],
    expanded: _Expanded | None,
) -> None:
    """Name the first bad segment and joint, and the smallest acceleration that works for that joint.

    That acceleration comes from scaling all of the joint's blend
    accelerations together (bisection on Craig's equations), so it is a
    value that really works, not just the bound of the one failing check.
    """
    e, j = (int(i) for i in np.argwhere(bad)[0])
    segment, where = _segment_label(e, expanded)
    column, acc_j = q[:, j : j + 1], acc[:, j : j + 1]
    scale = _smallest_scale(lambda s: _is_feasible(column, t_d, acc_j * s))
    point = e if plan.tb[e, j] >= plan.tb[e + 1, j] else e + 1  # the end with the longer blend
    asked = float(acc[point, j])
    bound = asked * scale
    asked_s, bound_s = format_pair(asked, bound)
    if plan.reach[e, j] > 1.0 + _BOUND_RTOL:
        dist = abs(float(q[e + 1, j] - q[e, j]))
        # Craig's first/last segment needs 2 D / t_d^2; a lone segment, with a blend at each end, 4 D / t_d^2
        factor, mean = (4, " (harmonic mean of the two ends)") if len(t_d) == 1 else (2, "")
        why = (
            f"starting or ending at rest it cannot even cover {dist:.6g} in {t_d[e]:.6g} s (that alone needs "
            f"|acc|{mean} >= {factor}*{dist:.6g}/{t_d[e]:.6g}^2 = {factor * dist / t_d[e] ** 2:.6g})"
        )
    else:
        need = t_d[e] - plan.t_linear[e, j]
        why = f"its blends take {need:.6g} s but the segment lasts {t_d[e]:.6g} s"
    if np.all(acc[:, j] == acc[0, j]):
        fix = f"acceleration {asked_s} is too small: joint {j} needs |acc| >= {bound_s} (or longer segments)"
    else:
        user_point = _user_point(point, expanded)
        fix = (
            f"its accelerations are too small: scaled together they must grow by a factor {scale:.6g} "
            f"({asked_s} -> {bound_s} at point {user_point}), or the segments be longer"
        )
    raise InfeasibleTrajectoryError(
        f"lspb_via: joint {j}, {where}: {why}; {fix}",
        quantity="acceleration",
        asked=asked,
        bound=bound,
        kind="minimum",
        joint=j,
        segment=segment,
    )


# ------------------------------------------------------------------- lspb_via
def lspb_via(
    points: npt.ArrayLike,
    *,
    durations: npt.ArrayLike | None = None,
    v_max: npt.ArrayLike | None = None,
    acc: npt.ArrayLike,
    pass_through: bool = False,
) -> LSPBViaTrajectory:
    """Craig's linear segments with parabolic blends through via points (section 7.4, Fig. 7.11).

    Parameters
    ----------
    points : array_like, shape (p, n_joints) or (p,)
        Start, via points, goal. The arm starts and ends at rest.
    durations : array_like, shape (p-1,), optional
        Nominal time of every segment, shared by all joints (Craig's t_djk).
    v_max : float or array_like (n_joints,), optional
        Speed limit per joint, instead of ``durations``: every segment takes
        the time its slowest joint needs at that speed (as rtb
        ``mstraj(qdmax=...)``; the first and last segments include their
        blend from or to rest), and is lengthened where its blends would not
        fit, bounding each blend by the largest velocity change the
        lengthening could leave. Never infeasible, and no joint exceeds
        ``v_max``.
    acc : float, array_like (n_joints,) or (p, n_joints)
        Blend acceleration magnitude ``abs(a_k)``: one for all, one per joint,
        or one per point and joint. Signs follow the motion
        (docs/reference.md, ``#lspb-through-via-points-section-74``).
    pass_through : bool
        Pass exactly through every interior point at its via time, with
        Craig's pseudo via points. Around each via point q_k two pseudo
        points go on the straight line through (T_k, q_k) with Craig's
        heuristic via velocity as slope (the mean of the neighbouring
        slopes, zero where the motion turns around, so the arm passes a
        turning point at rest), a quarter of the neighbouring segment's
        duration before and after T_k. q_k stays between them, so both of
        its segments have that slope, its blend has zero length and the
        unchanged equations put the trajectory on q_k. With ``v_max`` the
        whole plan is then slowed down uniformly, if needed, until it fits
        and keeps to the speed. No effect with two points.

    The equations (Craig, Introduction to Robotics, sec. 7.3; in
    docs/reference.md, ``#lspb-through-via-points-section-74``): interior
    linear velocities v_jk = (q_k - q_j)/t_djk; blends
    t_k = abs(v_kl - v_jk) / abs(a_k) centred on the nominal via times, with
    a_k = sign(v_kl - v_jk) abs(a_k); the first segment starts with a blend
    from rest, t_1 = t_d12 - sqrt(t_d12^2 - 2 (q_2 - q_1)/a_1), and the last
    mirrors it; linear durations t_jk = t_djk - t_j/2 - t_k/2 (whole blends in
    the first and last segments). With two points the plan is the
    single-segment LSPB of eq. 7.6 (blends of different accelerations use
    their harmonic mean there).

    Returns
    -------
    LSPBViaTrajectory
        2P-1 pieces per joint (blend, line, ..., blend), merged onto one time
        axis, with the facts:

        * ``tb`` (P, n): blend durations; ``t_linear`` (P-1, n): linear
          durations; ``v`` (P-1, n): linear velocities; ``acc`` (P, n): signed
          blend accelerations;
        * ``durations`` (p-1,), ``via_times`` (p,): nominal times T_k;
        * ``via_error``: max ``abs(q(T_k) - q_k)`` over interior points and
          joints (``= abs(a_k) t_k^2 / 8``: the blends cut the corners);
        * ``points`` (P, n) and ``point_times`` (P,): the points the
          equations were applied to;
        * ``blend_intervals`` (P, 2, n): start and end of every blend.

        P = p, except with ``pass_through`` where P = 3p - 4 (each interior
        point with its two pseudo points; its own blend has zero length).

    Raises
    ------
    InfeasibleTrajectoryError
        When a segment cannot hold its blends (t_jk < 0) or the first or last
        segment cannot be covered from rest: names the segment and the joint,
        and gives the smallest acceleration that works for that joint.
    ValueError
        For non-finite input, shape mismatches, non-positive durations or
        accelerations, or not exactly one of ``durations`` and ``v_max``.
    """
    q = via_points(points)
    p, n = q.shape
    acc_mag = _acceleration_magnitudes(acc, p, n)
    if (durations is None) == (v_max is None):
        raise ValueError("lspb_via needs exactly one of durations and v_max")
    if durations is not None:
        t_d = _segment_durations(durations, p)
    else:
        speed = positive_per_joint("v_max", v_max, n)
        t_d = _durations_for_speed(q, speed, acc_mag)
        if pass_through and p > 2:
            t_d = _stretch_for_pseudo_points(q, t_d, acc_mag, speed)
    expanded = _with_pseudo_points(q, t_d, acc_mag) if pass_through and p > 2 else None
    plan_q, plan_t_d, plan_acc = (q, t_d, acc_mag) if expanded is None else expanded[:3]
    plan = _craig_plan(plan_q, plan_t_d, plan_acc)
    shortest = _shortest_line(plan)
    if not shortest >= 0.0:
        bad = _violations(plan, plan_t_d)
        if bad.any():
            _raise_infeasible(plan_q, plan_t_d, plan_acc, plan, bad, expanded)
        np.maximum(plan.t_linear, 0.0, out=plan.t_linear)  # within rounding of 0: 0
        shortest = 0.0
    times = np.empty(plan_q.shape[0])
    times[0] = 0.0
    np.add.accumulate(plan_t_d, out=times[1:])
    breaks, table, signed_acc = _pieces(plan_q, times, plan, plan_acc, spaced=shortest > _SPACED * times[-1])
    corners: slice | npt.NDArray[np.intp]
    if expanded is None:
        via_times, corners = times, slice(1, -1)
    else:
        via_times, corners = np.concatenate([[0.0], np.cumsum(t_d)]), expanded.real[1:-1]
    # at T_k an interior blend is at its middle, off the point by abs(a_k) t_k^2 / 8
    abs_dv = plan.buffer[_layout(plan_q.shape[0]).abs_dv]
    via_error = float(np.maximum.reduce(abs_dv[corners] * plan.tb[corners], axis=None)) / 8.0 if p > 2 else 0.0
    # joints blend for their own times: each keeps its own breakpoints (one joint: shared ones)
    for arr in (breaks, table, plan.tb, plan.t_linear, plan.v, signed_acc, t_d, via_times, plan_q, times):
        arr.setflags(write=False)  # the facts, and the views made of them below, are read-only
    joint_breaks = breaks.reshape(-1, n)
    if n == 1:
        joint_breaks = joint_breaks[:, 0].copy()
        joint_breaks.setflags(write=False)
    coeffs = table[2:5].transpose(2, 0, 1)  # (piece, power, joint)
    facts = (plan.tb, plan.t_linear, plan.v, signed_acc, t_d, via_times, via_error, plan_q, times, breaks)
    traj = LSPBViaTrajectory._planned(joint_breaks, coeffs, facts)
    return traj if n == 1 else prime_joint_table(traj, _SAMPLE_ORDERS, table_of(table, _TABLE_ROWS))


def _stretch_for_pseudo_points(q: FloatArray, t_d: FloatArray, acc: FloatArray, speed: FloatArray) -> FloatArray:
    """Durations for ``v_max`` with ``pass_through``: slow the whole plan down until it works.

    The pseudo points shorten the segments between them, so the v_max
    durations may no longer hold the blends or respect the speed. Stretching
    time by s keeps the pseudo points where they are (slopes scale by 1/s,
    lead times by s), divides every velocity by about s and is the same as
    multiplying the accelerations by s^2, so a large enough s always works;
    the smallest one is found by bisection.
    """

    def works(scale: float) -> bool:
        expanded = _with_pseudo_points(q, t_d * scale, acc)
        plan = _craig_plan(*expanded[:3])
        fast = np.abs(plan.v).max(axis=0) > speed * (1.0 + 1e-9)
        return not (fast.any() or _violations(plan, expanded.t_d).any())

    if works(1.0):
        return t_d
    scale = _smallest_scale(works)
    if not math.isfinite(scale):  # pragma: no cover - stretching always works for finite input
        raise InfeasibleTrajectoryError(
            "lspb_via: no slower timing fits the pseudo via points",
            quantity="duration",
            asked=1.0,
            bound=scale,
            kind="minimum",
        )
    return t_d * scale
