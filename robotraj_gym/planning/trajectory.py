"""The trajectory type every planner returns: a piecewise polynomial in time.

A :class:`Trajectory` holds breakpoints ``t[0] = 0 < t[1] < ... < t[m]`` and
coefficients of shape ``(m, k, n_joints)``. On piece ``i`` the position of
every joint is

    q(t) = sum_j  c[i, j, :] * (t - t[i]) ** j,      t[i] <= t <= t[i+1]

so ``c[i, 0]`` is the position at the start of the piece, ``c[i, 1]`` its
velocity, ``2 * c[i, 2]`` its acceleration (ascending powers, the chapter's
``a_0 + a_1 t + a_2 t^2 + ...``). A cubic is one piece of degree 3, a single
LSPB three pieces of degree 2, Craig's via-point LSPB 2p-1 pieces.

When the joints' pieces start at different times (LSPB whose joints blend
for different times, Example 7.1), the breakpoints are per joint instead:
``t[i, j]`` of shape ``(m+1, n_joints)``, every column starting at 0 and
all ending at the same time, and joint ``j`` follows its own pieces. The
trajectory keeps that form and evaluates each joint on its own breakpoints;
:attr:`Trajectory.breakpoints` and :attr:`Trajectory.coefficients` give
the same curve on one shared set of breakpoints (their union), computed
when first asked for.

Evaluation is one vectorised routine (``searchsorted`` to find the piece,
then the powers of local time times the coefficient matrix, for all times
and joints at once); differentiation shifts coefficients. Planners only
build coefficients.

Each planner returns a subclass of :class:`Trajectory` that adds its
results as read-only typed properties (``lspb(...).tb``, see
:mod:`robotraj_gym.planning.results`); a plain :class:`Trajectory` has none.

Shapes: time runs along axis 0 and joints along the last axis, always. A
scalar time gives ``(n_joints,)``, an array of N times ``(N, n_joints)``; a
one-joint trajectory keeps its joint axis (``(N, 1)``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt

from ..validation import finite, positive
from ._pieces import JointTable, evaluate_joint_pieces, joint_table, merge_joint_pieces

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

__all__ = ["SERVO_PERIOD", "FloatArray", "Samples", "Trajectory"]

#: An array of float64, the type of every array a trajectory holds or returns.
FloatArray = npt.NDArray[np.float64]

#: The chapter's servo period (section 7.5): setpoints every 5 ms.
SERVO_PERIOD = 0.005

# Relative tolerance for "the same instant" when times are compared.
_TIME_EPS = 1e-9

# sample(): a last step shorter than this fraction of dt is merged into the one before.
_MIN_LAST_STEP = 1e-6


class Samples(NamedTuple):
    """Setpoints on a time grid: what a servo loop consumes.

    ``t`` has shape ``(N,)``; ``q``, ``qd``, ``qdd`` have shape
    ``(N, n_joints)``.
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray


_Array = TypeVar("_Array", bound=np.ndarray)


def _readonly(arr: _Array) -> _Array:
    arr.setflags(write=False)
    return arr


def owned(name: str, value: npt.ArrayLike) -> FloatArray:
    """``value`` as finite floats in an array of our own, never sharing the caller's memory.

    Inputs end up as breakpoints and facts, which a trajectory makes
    read-only; that must never freeze (or alias) the caller's array. A
    conversion that made a new array (from a list, or another dtype) is
    kept; the caller's own array, or a view of anyone's, is copied.
    """
    arr = finite(name, value)
    return arr.copy() if arr is value or arr.base is not None else arr


# The evaluator loops over runs of times in one piece (one matrix product
# each) when there are at least this many times per piece on average;
# otherwise gathering coefficients per time wins (one product per run costs
# about as much as gathering for a dozen times).
_TIMES_PER_RUN = 12


@functools.cache
def _derivative_operator(k: int, orders: tuple[int, ...]) -> FloatArray:
    """Matrix ``(k * len(orders), k)`` mapping coefficients to those of derivatives.

    ``d/dt sum_j c_j tau^j = sum_j (j+1) c_{j+1} tau^j``: differentiating
    ``d`` times moves coefficient ``j + d`` to slot ``j`` scaled by the
    falling factorial ``(j+d)!/j!``; the top ``d`` slots become zero, so every
    derivative keeps the layout and one matrix of powers serves them all.
    Row ``j * len(orders) + i`` gives slot ``j`` of derivative ``orders[i]``,
    so the product reshapes to ``(k, len(orders) * n)`` without a copy.
    """
    n_orders = len(orders)
    op = np.zeros((k, n_orders, k))
    for slot, order in enumerate(orders):
        for j in range(k - order):
            op[j, slot, j + order] = math.perm(j + order, order)
    return _readonly(op.reshape(k * n_orders, k))


def derivative_coefficients(coeffs: FloatArray, orders: tuple[int, ...]) -> FloatArray:
    """Coefficients of the time derivatives ``orders`` side by side: ``(m, k, len(orders) * n)``.

    Column block ``i`` holds derivative ``orders[i]``, so one matrix product
    with the powers of tau evaluates all of them at once.
    """
    m, k, n = coeffs.shape
    product: FloatArray = np.matmul(_derivative_operator(k, tuple(orders)), coeffs)
    return product.reshape(m, k, len(orders) * n)


def _power_rows(tau: FloatArray, k: int) -> FloatArray:
    """The rows ``1, tau, tau^2, ..., tau^(k-1)``, shape ``(k, N)``.

    Row by row: writing contiguous rows is several times cheaper than
    strided columns, and ``np.vander`` alone costs more than a whole
    evaluation at servo sizes.
    """
    rows = np.empty((k, tau.size))
    rows[0] = 1.0
    if k > 1:
        rows[1] = tau
        for j in range(2, k):
            np.multiply(rows[j - 1], tau, out=rows[j])
    return rows


def _powers(tau: FloatArray, k: int) -> FloatArray:
    """The matrix ``[1, tau, tau^2, ..., tau^(k-1)]`` of shape ``(N, k)``, C order
    (np.dot with out= needs contiguous operands to avoid copies)."""
    return np.ascontiguousarray(_power_rows(tau, k).T)


def _derivative_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    return int(order)


def _checked_curve(breakpoints: npt.ArrayLike, coefficients: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Breakpoints and coefficients as finite float arrays of the documented shapes, else ``ValueError``.

    Per-joint breakpoints ``(m+1, n)`` must all end at the same time up to
    rounding (``_TIME_EPS`` of the duration); the returned copy makes the
    last row exactly equal.
    """
    breaks = finite("breakpoints", breakpoints)
    coeffs = finite("coefficients", coefficients)
    if breaks.ndim not in (1, 2) or breaks.shape[0] < 2:
        raise ValueError(f"breakpoints must have shape (m+1,) or (m+1, n_joints) with m >= 1, got shape {breaks.shape}")
    if coeffs.ndim != 3 or coeffs.shape[0] != breaks.shape[0] - 1 or coeffs.shape[1] < 1 or coeffs.shape[2] < 1:
        raise ValueError(
            f"coefficients must have shape (m, k, n_joints) with m = len(breakpoints) - 1 = {breaks.shape[0] - 1}, "
            f"got shape {coeffs.shape}"
        )
    if breaks.ndim == 2 and breaks.shape[1] != coeffs.shape[2]:
        raise ValueError(
            f"per-joint breakpoints need one column per joint: shape {breaks.shape} for {coeffs.shape[2]} joints"
        )
    if (breaks[0] != 0.0).any():
        raise ValueError(f"breakpoints must start at 0, got {breaks[0].tolist()!r}")
    if (np.diff(breaks, axis=0) < 0).any():
        raise ValueError(f"breakpoints must be non-decreasing, got {breaks.tolist()!r}")
    if breaks.ndim == 2:
        ends = breaks[-1]
        if ends.max() - ends.min() > _TIME_EPS * max(ends.max(), 1.0):
            raise ValueError(f"per-joint breakpoints must all end at the same time, got ends {ends.tolist()!r}")
        breaks = breaks.copy()
        breaks[-1] = ends.max()
    return breaks, coeffs


_T = TypeVar("_T", bound="Trajectory")


class Trajectory:
    """A piecewise polynomial in time for ``n_joints`` joints.

    Parameters
    ----------
    breakpoints : array_like, shape (m+1,) or (m+1, n_joints)
        Piece boundaries, starting at 0, non-decreasing: shared by all
        joints, or one column per joint (all ending at the same time).
    coefficients : array_like, shape (m, k, n_joints)
        Ascending-power coefficients in the local time of each piece (see the
        module docstring).

    Notes
    -----
    Both are checked and copied; :meth:`construct_fast` skips that for
    arrays known to be valid, :meth:`from_ppoly` converts a scipy ``PPoly``.

    Outside ``[0, duration]`` the trajectory holds its end state: position
    stays at the boundary value and velocity, acceleration and jerk are zero
    (the arm waits at rest).

    The planners return subclasses (:class:`~robotraj_gym.planning.LSPBTrajectory`,
    ...) whose read-only properties hold the planner's results. Every method
    here that builds a new trajectory (:meth:`then`, :meth:`derivative`)
    returns a plain :class:`Trajectory`: a planner's facts describe the
    curve it planned, not a derivative or a concatenation of it.
    """

    # Names of the planner facts a subclass carries: each is a read-only
    # property backed by the attribute "_" + name.
    _FACTS: ClassVar[tuple[str, ...]] = ()
    # The same names as a set, made once per class for construct_fast's check.
    _FACT_SET: ClassVar[frozenset[str]] = frozenset()
    _FACT_ATTRS: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._FACT_SET = frozenset(cls._FACTS)
        cls._FACT_ATTRS = tuple("_" + name for name in cls._FACTS)

    # The curve as built: breakpoints (m+1,) shared or (m+1, n) per joint.
    _breaks: FloatArray
    _coeffs: FloatArray
    _per_joint: bool
    _duration: float
    # evaluation tables by derivative orders, and the merged form once asked for
    _eval_cache: dict[tuple[int, ...], FloatArray]
    _tables: dict[tuple[int, ...], JointTable]
    _merged: tuple[FloatArray, FloatArray] | None

    def __init__(self, breakpoints: npt.ArrayLike, coefficients: npt.ArrayLike) -> None:
        breaks, coeffs = _checked_curve(breakpoints, coefficients)
        self._set_curve(breaks.copy(), coeffs.copy())

    @classmethod
    def construct_fast(cls: type[_T], breakpoints: FloatArray, coefficients: FloatArray, **facts: object) -> _T:
        """A trajectory of arrays the caller vouches for: nothing is checked or copied.

        The idea of scipy's ``PPoly.construct_fast``, for code (the planners)
        that builds valid arrays itself. ``breakpoints`` must be float64 of
        shape ``(m+1,)`` or, per joint, ``(m+1, n_joints)`` (every column
        starting at 0, not decreasing, the last row all one value),
        ``coefficients`` finite float64 of shape ``(m, k, n_joints)``; arrays
        that are not give wrong values or errors later, not an error here.
        The arrays become the trajectory's own and are made read-only, so
        pass arrays nobody changes afterwards. Use the constructor for
        anything else.

        A subclass takes its planner facts as keywords, all of them (the names
        are the one thing checked: ``TypeError`` names the missing or unknown
        ones); a plain :class:`Trajectory` takes none.
        """
        self = cls.__new__(cls)
        self._set_curve(breakpoints, coefficients)
        self._check_fact_names(facts)
        self._set_facts(facts)
        return self

    @classmethod
    def _planned(cls: type[_T], breakpoints: FloatArray, coefficients: FloatArray, facts: tuple[object, ...]) -> _T:
        """:meth:`construct_fast` for the planners: the facts in :attr:`_FACTS` order, arrays already read-only.

        Nothing is checked, copied or frozen: the planner builds every array
        (views of arrays it made read-only first) and passes the facts in
        order, so none of construct_fast's per-fact work is repeated on the
        hot path.
        """
        self = cls.__new__(cls)
        self._set_curve(breakpoints, coefficients, frozen=True)
        self.__dict__.update(zip(cls._FACT_ATTRS, facts, strict=True))
        return self

    @staticmethod
    def from_ppoly(ppoly: PPoly) -> Trajectory:
        """The curve of a :class:`scipy.interpolate.PPoly` as a plain :class:`Trajectory`.

        ``ppoly.x`` becomes the breakpoints (it must start at 0 and increase)
        and ``ppoly.c`` (descending powers, shape ``(k, m)`` for one joint or
        ``(k, m, n_joints)``) the coefficients; both are checked like the
        constructor's input. scipy's ``extrapolate`` is not kept: outside
        ``[0, duration]`` a Trajectory holds its end state. Inverse of
        :meth:`to_ppoly`.
        """
        from scipy.interpolate import PPoly  # lazy: a caller with a PPoly has already paid for the import

        if not isinstance(ppoly, PPoly):
            raise TypeError(f"from_ppoly() expects a scipy.interpolate.PPoly, got {type(ppoly).__name__}")
        c = np.asarray(ppoly.c)
        if np.iscomplexobj(c):
            raise ValueError("from_ppoly() needs real coefficients, got a complex PPoly")
        if c.ndim == 2:
            c = c[:, :, None]
        if c.ndim != 3:
            raise ValueError(
                f"from_ppoly() needs a PPoly of scalars or 1-D values (c of shape (k, m) or (k, m, n_joints)), "
                f"got c of shape {c.shape}"
            )
        return Trajectory(ppoly.x, np.transpose(c[::-1], (1, 0, 2)))

    def _set_curve(self, breaks: FloatArray, coeffs: FloatArray, *, frozen: bool = False) -> None:
        if not frozen:
            breaks.setflags(write=False)
            coeffs.setflags(write=False)
        self._breaks = breaks
        self._coeffs = coeffs
        self._per_joint = per_joint = breaks.ndim == 2
        self._duration = float(breaks[-1, 0] if per_joint else breaks[-1])
        self._eval_cache = {}
        self._tables = {}
        self._merged = None

    def _check_fact_names(self, facts: Mapping[str, object]) -> None:
        if facts.keys() == self._FACT_SET:
            return
        missing = [name for name in self._FACTS if name not in facts]
        unknown = [name for name in facts if name not in self._FACTS]
        problems = [
            f"{what}: {', '.join(names)}" for what, names in (("missing", missing), ("unknown", unknown)) if names
        ]
        raise TypeError(
            f"{type(self).__name__} takes the facts ({', '.join(self._FACTS) or 'none'}); {'; '.join(problems)}"
        )

    def _set_facts(self, facts: Mapping[str, object]) -> None:
        """Store facts as the attributes behind their properties, arrays read-only."""
        for name, value in facts.items():
            if type(value) is np.ndarray:
                value.setflags(write=False)
            setattr(self, "_" + name, value)

    def __getstate__(self) -> dict[str, Any]:
        return {"breaks": self._breaks, "coeffs": self._coeffs, "facts": dict(self.facts)}

    def __setstate__(self, state: Mapping[str, Any]) -> None:
        self._set_curve(np.array(state["breaks"]), np.array(state["coeffs"]))
        facts = {key: np.array(val) if isinstance(val, np.ndarray) else val for key, val in state["facts"].items()}
        self._check_fact_names(facts)
        self._set_facts(facts)

    @property
    def facts(self) -> Mapping[str, Any]:
        """The planner's facts by name, read-only: the values of the typed properties.

        For code that handles every planner's result alike (``traj.facts.get("blend_intervals")``);
        ``traj.facts["tb"] is traj.tb``. Empty for a plain :class:`Trajectory`.
        """
        return MappingProxyType({name: getattr(self, name) for name in self._FACTS})

    # ------------------------------------------------------------- structure
    @property
    def duration(self) -> float:
        return self._duration

    @property
    def n_joints(self) -> int:
        return int(self._coeffs.shape[2])

    def _merged_curve(self) -> tuple[FloatArray, FloatArray]:
        """The curve on one shared set of breakpoints (the union of the joints'), made once when asked for."""
        if not self._per_joint:
            return self._breaks, self._coeffs
        if self._merged is None:
            breaks, coeffs = merge_joint_pieces(self._breaks, self._coeffs)
            self._merged = (_readonly(breaks), _readonly(coeffs))
        return self._merged

    @property
    def breakpoints(self) -> FloatArray:
        """``(M+1,)``: the breakpoints of all joints together (with per-joint pieces, their union)."""
        return self._merged_curve()[0]

    @property
    def coefficients(self) -> FloatArray:
        """``(M, k, n_joints)``: the coefficients on :attr:`breakpoints`."""
        return self._merged_curve()[1]

    @property
    def joint_breakpoints(self) -> FloatArray:
        """``(m+1, n_joints)``: every joint's own breakpoints (column j for joint j), read-only.

        With shared breakpoints every column is :attr:`breakpoints`.
        """
        if self._per_joint:
            return self._breaks
        return np.broadcast_to(self._breaks[:, None], (self._breaks.size, self.n_joints))

    @property
    def joint_coefficients(self) -> FloatArray:
        """``(m, k, n_joints)``: the coefficients on :attr:`joint_breakpoints`, each joint in its own local time."""
        return self._coeffs

    @property
    def degree(self) -> int:
        return int(self._coeffs.shape[1]) - 1

    @property
    def n_pieces(self) -> int:
        """Pieces on :attr:`breakpoints` (all joints together)."""
        return int(self._merged_curve()[1].shape[0])

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(duration={self._duration:.6g}, n_joints={self.n_joints}, "
            f"pieces={self.n_pieces}, degree={self.degree})"
        )

    # ------------------------------------------------------------ evaluation
    def _evaluate(self, t: FloatArray, orders: tuple[int, ...], *, ascending: bool = False) -> Sequence[FloatArray]:
        """The evaluator: derivatives ``orders`` at times ``t`` in [0, duration], one ``(N, n)`` array each.

        With per-joint breakpoints every joint is evaluated on its own pieces
        (:func:`~robotraj_gym.planning._pieces.evaluate_joint_pieces`), never
        merged. With shared ones ``searchsorted`` finds each time's piece and
        the powers of its local time times the piece's (derivative)
        coefficient matrix give the values: sorted times (the servo grid)
        fall into contiguous runs, one matrix product per piece; few times
        per piece or unsorted times use Horner's rule on coefficients
        gathered per time instead. ``ascending=True`` promises sorted times
        and skips the check. The arrays may be views of one another's buffer.
        """
        if self._per_joint:
            table = self._tables.get(orders)
            if table is None:
                table = self._tables[orders] = joint_table(self._breaks, self._coeffs, orders)
            return evaluate_joint_pieces(table, t, ascending=ascending)
        n = self._coeffs.shape[2]
        blocks: FloatArray = self._evaluate_shared(t, orders, ascending).reshape(t.size, len(orders), n)
        return list(blocks.transpose(1, 0, 2))

    def _evaluate_shared(self, t: FloatArray, orders: tuple[int, ...], ascending: bool) -> FloatArray:
        """Shared breakpoints: ``(N, len(orders) * n)``, column block ``i`` derivative ``orders[i]``."""
        coeffs = self._eval_cache.get(orders)
        if coeffs is None:
            coeffs = self._eval_cache[orders] = derivative_coefficients(self._coeffs, orders)
        m, k, width = coeffs.shape
        if m == 1:
            # one piece: (width, k) @ (k, N) on the power rows as built, returned as a
            # transposed view, spares transposing the powers into a copy
            single: FloatArray = np.matmul(coeffs[0].T, _power_rows(t, k)).T
            return single
        piece = self._breaks[1:-1].searchsorted(t, side="right")
        tau = t - self._breaks[piece]
        if t.size < _TIMES_PER_RUN * m or not (ascending or (t[1:] >= t[:-1]).all()):
            return _horner_gathered(coeffs[piece], tau)
        powers = _powers(tau, k)
        out = np.empty((t.size, width))
        lo = 0
        for p, hi in enumerate(piece.searchsorted(_piece_numbers(m)).tolist()):
            if hi > lo:
                np.dot(powers[lo:hi], coeffs[p], out=out[lo:hi])
            lo = hi
        return out

    def evaluate(self, t: npt.ArrayLike, order: int = 0) -> FloatArray:
        """The ``order``-th derivative at times ``t`` (scalar or array).

        Returns ``(n_joints,)`` for a scalar ``t`` and ``(*t.shape, n_joints)``
        otherwise. Times outside ``[0, duration]`` hold the end state.
        """
        order = _derivative_order(order)
        times = finite("t", t)
        flat = times.reshape(-1)
        values = self._evaluate(np.clip(flat, 0.0, self._duration), (order,))[0]
        if order > 0:
            outside = (flat < 0.0) | (flat > self._duration)
            if outside.any():
                values[outside] = 0.0
        return values.reshape((*times.shape, self.n_joints))

    def position(self, t: npt.ArrayLike) -> FloatArray:
        return self.evaluate(t, 0)

    def velocity(self, t: npt.ArrayLike) -> FloatArray:
        return self.evaluate(t, 1)

    def acceleration(self, t: npt.ArrayLike) -> FloatArray:
        return self.evaluate(t, 2)

    def jerk(self, t: npt.ArrayLike) -> FloatArray:
        return self.evaluate(t, 3)

    def sample_times(self, dt: float = SERVO_PERIOD) -> FloatArray:
        """The servo grid ``0, dt, 2 dt, ...`` ending exactly at ``duration``.

        The last step is the remainder ``duration - k dt``, unless that is
        below ``1e-6 dt`` (a grid that ends a hair after a tick): then the
        previous tick moves to ``duration`` and the last step is at most
        ``dt (1 + 1e-6)``. So no step is shorter than ``1e-6 dt``, except the
        only one of a trajectory shorter than that.
        """
        dt = positive("dt", dt)
        steps = math.floor(self._duration / dt)
        grid = _servo_grid(steps, dt)
        if self._duration == 0.0:
            return np.zeros(1)
        if self._duration - grid[-1] > _MIN_LAST_STEP * dt or steps == 0:
            times: FloatArray = np.empty(steps + 2)
            times[:-1] = grid
        else:
            times = grid.copy()
        times[-1] = self._duration
        return times

    def sample(self, dt: float = SERVO_PERIOD) -> Samples:
        """Position, velocity and acceleration every ``dt`` seconds.

        The grid (:meth:`sample_times`) includes 0 and ``duration``; the
        last step may be shorter than ``dt``.
        """
        times = self.sample_times(dt)
        values = self._evaluate(times, (0, 1, 2), ascending=True)
        return Samples(times, values[0], values[1], values[2])

    # ------------------------------------------------------------ derivation
    def derivative(self, n: int = 1) -> Trajectory:
        """The ``n``-th time derivative as a plain :class:`Trajectory` (degree lower by ``n``).

        On ``[0, duration]`` its :meth:`position` is this trajectory's
        ``evaluate(t, n)`` (``derivative().position`` is :meth:`velocity`).
        Outside that range it holds its end value, like every Trajectory,
        where this trajectory's derivative is zero; the two agree there only
        when the motion ends at rest. ``n = 0`` gives the same curve.
        Per-joint breakpoints stay per joint.
        """
        order = _derivative_order(n)
        keep = max(self._coeffs.shape[1] - order, 1)  # a constant of zeros past the degree, as scipy's
        coeffs = np.ascontiguousarray(derivative_coefficients(self._coeffs, (order,))[:, :keep])
        return Trajectory.construct_fast(self._breaks, coeffs)

    # ------------------------------------------------------------ composition
    def then(self, other: Trajectory, *, tol: float = 1e-9) -> Trajectory:
        """This trajectory followed by ``other`` (shifted to start at our end).

        The junction must be continuous in position and velocity (within
        ``tol`` relative to the magnitude), since a jump there would need
        infinite velocity or acceleration; ``ValueError`` says by how much it
        is not.

        The result is a plain :class:`Trajectory`, whatever planners made the
        two parts: their facts (blend times, via times, ...) describe each
        part on its own clock, not the chain. Keep the parts to read them.
        It has per-joint breakpoints when either part has.
        """
        if not isinstance(other, Trajectory):
            raise TypeError(f"then() expects a Trajectory, got {type(other).__name__}")
        if other.n_joints != self.n_joints:
            raise ValueError(f"cannot chain {self.n_joints} joints with {other.n_joints} joints")
        self._check_junction(other, tol)
        k = max(self._coeffs.shape[1], other._coeffs.shape[1])
        coeffs = np.concatenate([_pad_degree(self._coeffs, k), _pad_degree(other._coeffs, k)])
        if self._per_joint or other._per_joint:
            first, second = self.joint_breakpoints, other.joint_breakpoints
        else:
            first, second = self._breaks, other._breaks
        breaks = np.concatenate([first, second[1:] + self._duration])
        return Trajectory.construct_fast(breaks, coeffs)

    def _check_junction(self, other: Trajectory, tol: float) -> None:
        ends = [values[0] for values in self._evaluate(np.array([self._duration]), (0, 1))]
        starts = [values[0] for values in other._evaluate(np.array([0.0]), (0, 1))]
        for order, what in ((0, "position"), (1, "velocity")):
            end, start = ends[order], starts[order]
            gap = np.abs(end - start)
            scale = 1.0 + max(np.abs(end).max(), np.abs(start).max())
            if gap.max() > tol * scale:
                j = int(gap.argmax())
                raise ValueError(
                    f"cannot chain: joint {j} {what} jumps from {end[j]:.9g} to {start[j]:.9g} "
                    f"(gap {gap[j]:.3g}) at t = {self._duration:.6g}"
                )

    def to_ppoly(self) -> PPoly:
        """The same curve as a :class:`scipy.interpolate.PPoly` (descending powers, on :attr:`breakpoints`)."""
        from scipy.interpolate import PPoly  # lazy: scipy.interpolate is slow to import and only the converters need it

        breaks, coeffs = self._merged_curve()
        c = np.transpose(coeffs[:, ::-1, :], (1, 0, 2))
        return PPoly(c, breaks, extrapolate=False)


def prime_joint_table(traj: _T, orders: tuple[int, ...], table: JointTable) -> _T:
    """``traj`` with the evaluation table of its per-joint pieces for ``orders`` already made.

    For planners that compute the table together with the pieces (one
    matrix product for both) instead of having the first evaluation derive
    it from the coefficients; ``table`` must be what
    :func:`~robotraj_gym.planning._pieces.joint_table` would make of them,
    except that a joint's last piece may "end" at any time past the
    duration (the evaluator clips times to it) instead of at infinity.
    """
    traj._tables[orders] = table
    return traj


def _horner_gathered(coeffs: FloatArray, tau: FloatArray) -> FloatArray:
    """Horner's rule on per-time coefficients ``(N, k, w)``: ``(N, w)``."""
    k = coeffs.shape[1]
    tau = tau[:, None]
    out: FloatArray = coeffs[:, k - 1].copy()
    for j in range(k - 2, -1, -1):
        out *= tau
        out += coeffs[:, j]
    return out


@functools.lru_cache(maxsize=256)
def _servo_grid(steps: int, dt: float) -> FloatArray:
    """0, dt, ..., steps * dt (read-only, shared): most plans in a run share
    their servo period and often their length, so the grid is made once."""
    grid = np.arange(steps + 1, dtype=float)
    grid *= dt
    return _readonly(grid)


@functools.lru_cache(maxsize=64)
def _piece_numbers(m: int) -> npt.NDArray[np.intp]:
    """1 .. m: searched in the sorted piece indices they give where each run ends."""
    return _readonly(np.arange(1, m + 1, dtype=np.intp))


def _pad_degree(coeffs: FloatArray, k: int) -> FloatArray:
    if coeffs.shape[1] == k:
        return coeffs
    pad = np.zeros((coeffs.shape[0], k - coeffs.shape[1], coeffs.shape[2]))
    return np.concatenate([coeffs, pad], axis=1)
