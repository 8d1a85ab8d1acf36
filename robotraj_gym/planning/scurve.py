"""Jerk-limited rest-to-rest moves: the seven-phase double-S ("S-curve") profile.

Not in the chapter: LSPB (eqs. 7.1-7.9) switches the acceleration on and off
at once, an infinite jerk that excites real arms. Here the jerk is bounded
too, so the acceleration ramps up and down. Each joint runs seven phases
(jerk +J, 0, -J, 0 (cruise), -J, 0, +J, signed like the motion) of
durations

    [T_j, T_c, T_j, T_v, T_j, T_c, T_j]

where T_j is the jerk time, T_c the time at constant acceleration and T_v
the cruise time. The equations (J1)-(J9) are in docs/reference.md, section
"Jerk-limited S-curves" (``#jerk-limited-s-curves``).

Without ``tf`` the move takes the least time the limits allow (J1)-(J4); the
slowest joint sets the duration and every other joint is re-planned to that
duration (J5)-(J8), as Ruckig's time synchronisation does. For a rest-to-rest
move every duration above a joint's minimum is reachable, so no duration is
blocked and the synchronised duration is the largest minimum.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..validation import InvalidArgumentError, endpoints, positive, positive_per_joint
from ._via_common import via_points
from .errors import InfeasibleTrajectoryError, format_pair
from .trajectory import FloatArray, Trajectory, owned

__all__ = ["SCurveTrajectory", "SCurveViaTrajectory", "scurve", "scurve_minimum_time", "scurve_via"]

# A duration within this relative distance of the minimum is the minimum.
_BOUND_RTOL = 1e-12

_SQRT3 = math.sqrt(3.0)


class SCurveTrajectory(Trajectory):
    """Seven-phase jerk-limited profile: what :func:`scurve` returns (docs/reference.md,
    section "Jerk-limited S-curves").

    Per-joint facts have shape ``(n_joints,)``, the phase durations
    ``(7, n_joints)``; a joint that does not move has zero peaks.
    """

    _FACTS = ("tf", "phase_durations", "v_peak", "a_peak", "j_peak")
    _tf: float
    _phase_durations: FloatArray
    _v_peak: FloatArray
    _a_peak: FloatArray
    _j_peak: FloatArray

    def __init__(
        self,
        breakpoints: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        *,
        tf: float,
        phase_durations: npt.ArrayLike,
        v_peak: npt.ArrayLike,
        a_peak: npt.ArrayLike,
        j_peak: npt.ArrayLike,
    ) -> None:
        super().__init__(breakpoints, coefficients)
        self._set_facts(
            {
                "tf": float(tf),
                "phase_durations": owned("phase_durations", phase_durations),
                "v_peak": owned("v_peak", v_peak),
                "a_peak": owned("a_peak", a_peak),
                "j_peak": owned("j_peak", j_peak),
            }
        )

    @property
    def tf(self) -> float:
        """Duration of the move (s), equal to :attr:`duration`; every joint ends at it."""
        return self._tf

    @property
    def phase_durations(self) -> FloatArray:
        """``(7, n_joints)``: ``[T_j, T_c, T_j, T_v, T_j, T_c, T_j]`` of every joint (s)."""
        return self._phase_durations

    @property
    def v_peak(self) -> FloatArray:
        """Cruise (largest) velocity of every joint, signed like the motion."""
        return self._v_peak

    @property
    def a_peak(self) -> FloatArray:
        """Largest acceleration of every joint (that of phase 2), signed like the motion."""
        return self._a_peak

    @property
    def j_peak(self) -> FloatArray:
        """Jerk of the first phase of every joint: the limit, signed like the motion (0 for a still joint)."""
        return self._j_peak


def _min_time_phases(dist: float, v: float, a: float, j: float) -> tuple[float, float, float]:
    """Jerk, constant-acceleration and cruise times (T_j, T_c, T_v) of one joint's fastest move, (J1)-(J3).

    Scalar code: a plan has a handful of joints, and Python floats cost a
    fraction of numpy's per-call overhead on arrays that small.
    """
    if v * j >= a * a:  # (J1): the velocity limit is reached, and the acceleration limit
        t_j = a / j
        t_c = v / a - t_j
    else:  # (J1): the velocity limit is reached before the acceleration limit
        t_j = math.sqrt(v / j)
        t_c = 0.0
    t_v = dist / v - (2.0 * t_j + t_c)
    if t_v >= 0.0:
        return t_j, t_c, t_v
    aj = a / j
    if dist >= 2.0 * a * aj * aj:  # (J2): v is not reached, a is
        return aj, max(0.5 * (math.sqrt(aj * aj + 4.0 * dist / a) - 3.0 * aj), 0.0), 0.0
    return (0.5 * dist / j) ** (1.0 / 3.0), 0.0, 0.0  # (J3): neither is reached (math.cbrt is 3.11+)


def _stretched_phases(dist: float, tf: float, a: float, j: float) -> tuple[float, float]:
    """(T_j, T_c) of the profile of one joint that takes exactly ``tf`` with full jerk, (J5)-(J8).

    The caller guarantees ``tf`` at least the joint's minimum. The cruise
    velocity is lowered until the move takes ``tf``: with the acceleration
    limit reached (J6) while that velocity is at least a^2/j, else with
    T_c = 0 from the cubic (J7)-(J8).
    """
    aj = a / j
    # (J5): the acceleration limit is reachable, and tf at most the duration at which it just is
    if dist >= 2.0 * a * aj * aj and tf <= dist / (a * aj) + 2.0 * aj:
        # (J6): v^2 / a - (tf - a/j) v + dist = 0, the smaller root in the stable form
        rest = tf - aj
        v = 2.0 * dist / (rest + math.sqrt(max(rest * rest - 4.0 * dist / a, 0.0)))
        return aj, max(v / a - aj, 0.0)
    # (J7)-(J8): 2 T_j^3 - tf T_j^2 + dist / j = 0, the root in [0, tf/4], trigonometric form
    ratio = min(27.0 * (dist / j) / tf / tf / tf, 1.0)
    phi = (2.0 / 3.0) * math.asin(math.sqrt(ratio))
    half = math.sin(0.5 * phi)
    return (tf / 6.0) * (2.0 * half * half + _SQRT3 * math.sin(phi)), 0.0


def scurve_minimum_time(
    dist: npt.ArrayLike, v_max: npt.ArrayLike, acc: npt.ArrayLike, jerk: npt.ArrayLike
) -> FloatArray:
    """Shortest rest-to-rest duration per joint for distances ``abs(qf - q0)`` under the three limits, (J1)-(J4)."""
    columns = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (dist, v_max, acc, jerk)))
    rows = zip(*(np.ravel(c).tolist() for c in columns), strict=True)
    durations = [_duration(*_min_time_phases(*row)) for row in rows]
    return np.array(durations).reshape(columns[0].shape)


def _duration(t_j: float, t_c: float, t_v: float) -> float:
    """(J4): T = 4 T_j + 2 T_c + T_v."""
    return 4.0 * t_j + 2.0 * t_c + t_v


def _raise_too_short(tf: float, minimum: list[float], dist: list[float], limits: list[list[float]]) -> None:
    joint = max(range(len(minimum)), key=minimum.__getitem__)
    bound = minimum[joint]
    asked_s, bound_s = format_pair(tf, bound)
    v, a, j = (column[joint] for column in limits)
    raise InfeasibleTrajectoryError(
        f"tf = {asked_s} s is below the minimum duration {bound_s} s of joint {joint}: moving "
        f"{dist[joint]:.6g} under v_max = {v:.6g}, acc = {a:.6g}, jerk = {j:.6g} takes at least that long",
        quantity="duration",
        asked=tf,
        bound=bound,
        kind="minimum",
        joint=joint,
    )


def _check_representable(minimum: list[float], dist: list[float], limits: list[list[float]]) -> None:
    """A move whose minimum duration underflows to 0 or overflows float64 cannot be planned: say which joint."""
    for joint, (duration, d) in enumerate(zip(minimum, dist, strict=True)):
        # a computed duration, not an input: it underflowed to 0, overflowed to inf, or is NaN (inf - inf)
        if d > 0.0 and (not duration > 0.0 or math.isinf(duration)):
            v, a, j = (column[joint] for column in limits)
            raise InvalidArgumentError(
                f"qf - q0 of joint {joint} ({d:.6g}) under v_max = {v:.6g}, acc = {a:.6g}, jerk = {j:.6g} "
                f"takes {duration:.6g} s, which a float64 trajectory cannot represent (rescale the units)",
                argument="qf",
                asked=d,
            )


def _joint_pieces(q0: float, qf: float, jerk: float, t_j: float, t_c: float, tf: float) -> list[float]:
    """One joint's breakpoints (8), cubic coefficients (7 x 4) and jerk, in one row, (J9).

    The first three phases integrate the jerk forward from rest at q0; the
    cruise is linear and absorbs the rounding (T_v = tf - 4 T_j - 2 T_c), so
    the joint ends exactly at tf; the last three phases are the mirror image
    of the first three about the middle of the move (q(tf - s) = q0 + qf -
    q(s), same velocity, opposite acceleration), so it ends at qf exactly.
    """
    ramp = min(2.0 * t_j + t_c, 0.5 * tf)
    a = jerk * t_j  # the peak acceleration
    v2 = 0.5 * a * t_j  # velocity and displacement at the start of phases 2, 3, 4
    d2 = a * t_j * t_j / 6.0
    v3 = v2 + a * t_c
    d3 = d2 + (v2 + 0.5 * a * t_c) * t_c
    v4 = v3 + v2  # the third phase gains what the first did
    d4 = d3 + v3 * t_j + a * t_j * t_j / 3.0
    j6 = jerk / 6.0
    half_a = 0.5 * a
    return [
        0.0, t_j, t_j + t_c, ramp, tf - ramp, tf - t_j - t_c, tf - t_j, tf,
        q0, 0.0, 0.0, j6,
        q0 + d2, v2, half_a, 0.0,
        q0 + d3, v3, half_a, -j6,
        q0 + d4, v4, 0.0, 0.0,
        qf - d4, v4, 0.0, -j6,
        qf - d3, v3, -half_a, 0.0,
        qf - d2, v2, -half_a, j6,
        jerk,
    ]  # fmt: skip


def scurve(
    q0: npt.ArrayLike,
    qf: npt.ArrayLike,
    *,
    v_max: npt.ArrayLike,
    acc: npt.ArrayLike,
    jerk: npt.ArrayLike,
    tf: float | None = None,
) -> SCurveTrajectory:
    """Jerk-limited rest-to-rest move from ``q0`` to ``qf`` (seven-phase double-S profile).

    ``v_max``, ``acc`` and ``jerk`` are magnitudes, scalar or per joint. Every
    joint starts and ends at rest with zero acceleration and keeps
    ``|qd| <= v_max``, ``|qdd| <= acc`` and ``|qddd| <= jerk`` throughout.

    * Without ``tf``: the shortest move. Each joint's minimum time is
      (J1)-(J4) of docs/reference.md; the slowest joint sets the duration
      and the others are re-planned to it with their cruise velocity lowered
      (J5)-(J8), so all joints finish together (Ruckig's time
      synchronisation gives the same duration and the same profiles).
    * With ``tf``: every joint is re-planned to take exactly ``tf``, which
      must be at least the minimum duration.

    The result is a piecewise cubic :class:`SCurveTrajectory` with the facts
    ``tf``, ``phase_durations`` ``(7, n)``, ``v_peak``, ``a_peak`` and
    ``j_peak`` (signed like the motion). A move of zero length without ``tf``
    has duration 0.

    Raises
    ------
    InfeasibleTrajectoryError
        When ``tf`` is below the minimum duration; its ``bound`` is that
        minimum and ``joint`` the slowest joint.
    ValueError
        For non-finite input, limits or ``tf`` that are not > 0, or limits
        whose shape does not match the joints.
    """
    starts, goals = _endpoint_lists(q0, qf)
    n = len(starts)
    limits = [_limit_list(name, value, n) for name, value in (("v_max", v_max), ("acc", acc), ("jerk", jerk))]
    dist = [abs(g - s) for s, g in zip(starts, goals, strict=True)]
    fastest = [_min_time_phases(d, v, a, j) for d, v, a, j in zip(dist, *limits, strict=True)]
    minimum = [_duration(*phases) for phases in fastest]
    longest = max(minimum)
    _check_representable(minimum, dist, limits)
    if tf is None:
        if longest == 0.0:
            return _standstill(np.array(starts))
        duration = longest
    else:
        duration = positive("tf", tf)
        if duration < longest * (1.0 - _BOUND_RTOL):
            _raise_too_short(duration, minimum, dist, limits)
    floor = duration * (1.0 - _BOUND_RTOL)
    rows = []
    for k, (s, g, d, a, j) in enumerate(zip(starts, goals, dist, limits[1], limits[2], strict=True)):
        # a joint at its own minimum keeps the fastest profile; the others slow down
        t_j, t_c = fastest[k][:2] if minimum[k] >= floor else _stretched_phases(d, duration, a, j)
        rows.append(_joint_pieces(s, g, math.copysign(j, g - s) if d > 0.0 else 0.0, t_j, t_c, duration))
    return _assemble(rows, duration)


def _floats_of(value: object, n: int | None) -> list[float] | None:
    """``value`` as a list of floats when it is a float array (of ``n`` entries), a list of floats or
    a number, else None: the common forms, converted without the validators' numpy calls."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == 1:
        values: list[float] = value.tolist()
    elif type(value) is list and all(type(x) is float for x in value):
        values = value
    elif type(value) is float or type(value) is int:
        return [float(value)] * (1 if n is None else n)
    else:
        return None
    return values if values and (n is None or len(values) == n) else None


def _endpoint_lists(q0: npt.ArrayLike, qf: npt.ArrayLike) -> tuple[list[float], list[float]]:
    """Start and goal as lists of floats; anything unusual or invalid goes through :func:`endpoints`,
    which converts it or raises the package's error naming the argument."""
    starts, goals = _floats_of(q0, None), _floats_of(qf, None)
    if (
        starts is None
        or goals is None
        or len(starts) != len(goals)
        or not math.isfinite(sum(map(abs, starts)) + sum(map(abs, goals)))
    ):
        q0_arr, qf_arr = endpoints(q0, qf)
        return q0_arr.tolist(), qf_arr.tolist()
    return starts, goals


def _limit_list(name: str, value: npt.ArrayLike, n: int) -> list[float]:
    """A limit per joint as a list of floats > 0 (:func:`positive_per_joint` checks it and names the argument)."""
    checked: list[float] = positive_per_joint(name, value, n).tolist()
    return checked


def _assemble(rows: list[list[float]], tf: float) -> SCurveTrajectory:
    """One trajectory from the joints' rows of :func:`_joint_pieces`, kept per joint (every joint is
    evaluated on its own breakpoints, none merged)."""
    n = len(rows)
    table = np.ascontiguousarray(np.array(rows).T)  # (37, n): one conversion for everything
    breaks = table[:8]
    coeffs = table[8:36].reshape(7, 4, n)
    return SCurveTrajectory.construct_fast(
        breaks,
        coeffs,
        tf=tf,
        phase_durations=np.diff(breaks, axis=0),
        v_peak=coeffs[3, 1],
        a_peak=2.0 * coeffs[1, 2],
        j_peak=table[36],
    )


def _standstill(q0: FloatArray) -> SCurveTrajectory:
    """Zero-duration plan for a move of zero length."""
    n = q0.size
    coeffs = np.zeros((1, 4, n))
    coeffs[0, 0] = q0
    still = np.zeros((4, n))
    return SCurveTrajectory.construct_fast(
        np.array([0.0, 0.0]),
        coeffs,
        tf=0.0,
        phase_durations=np.zeros((7, n)),
        v_peak=still[0],
        a_peak=still[1],
        j_peak=still[2],
    )


class SCurveViaTrajectory(Trajectory):
    """S-curves through via points, at rest at every point: what :func:`scurve_via` returns.

    ``via_times`` ``(P,)`` are the times the points are reached (0 first,
    the duration last) and ``durations`` ``(P-1,)`` the segments' lengths.
    The path passes exactly through every point, so its ``via_error`` is 0.
    """

    _FACTS = ("via_times", "durations", "via_error")
    _via_times: FloatArray
    _durations: FloatArray
    _via_error: float

    @property
    def via_times(self) -> FloatArray:
        """``(P,)``: when each point is reached, at rest (s)."""
        return self._via_times

    @property
    def durations(self) -> FloatArray:
        """``(P-1,)``: the duration of each segment (s)."""
        return self._durations

    @property
    def via_error(self) -> float:
        """Largest distance between an interior point and the path at its time: 0, the path stops on it."""
        return self._via_error


def scurve_via(
    points: npt.ArrayLike,
    *,
    v_max: npt.ArrayLike,
    acc: npt.ArrayLike,
    jerk: npt.ArrayLike,
    durations: npt.ArrayLike | None = None,
) -> SCurveViaTrajectory:
    """Jerk-limited moves through ``points`` ``(P, n_joints)``, stopping at each one.

    Each segment is one :func:`scurve` from rest to rest: the shortest the
    limits allow (all joints synchronised within the segment), or exactly
    ``durations[k]`` when given (a segment shorter than its minimum raises
    :class:`InfeasibleTrajectoryError` naming the segment). Unlike
    :func:`lspb_via`, which rounds the corners and so passes near the
    interior points, the path goes through every point and halts there;
    the jerk stays bounded everywhere, including at the stops.
    """
    q = via_points(points)
    n_segments = len(q) - 1
    planned = None if durations is None else positive_per_joint("durations", durations, n_segments)
    segments = [
        _segment(q, k, v_max, acc, jerk, None if planned is None else float(planned[k])) for k in range(n_segments)
    ]
    chain: Trajectory = segments[0]
    for segment in segments[1:]:
        chain = chain.then(segment)
    lengths = np.array([segment.duration for segment in segments])
    breaks = np.ascontiguousarray(chain.joint_breakpoints)
    return SCurveViaTrajectory.construct_fast(
        breaks,
        np.ascontiguousarray(chain.joint_coefficients),
        via_times=np.concatenate([[0.0], np.cumsum(lengths)]),
        durations=lengths,
        via_error=0.0,
    )


def _segment(
    q: FloatArray, k: int, v_max: npt.ArrayLike, acc: npt.ArrayLike, jerk: npt.ArrayLike, tf: float | None
) -> Trajectory:
    try:
        return scurve(q[k], q[k + 1], v_max=v_max, acc=acc, jerk=jerk, tf=tf)
    except InfeasibleTrajectoryError as exc:
        raise InfeasibleTrajectoryError(
            f"segment {k} (point {k} to {k + 1}): {exc}",
            quantity=exc.quantity,
            asked=exc.asked,
            bound=exc.bound,
            kind=exc.kind,
            joint=exc.joint,
            segment=k,
        ) from exc
