"""The one trajectory type every planner returns: a piecewise polynomial in time.

A :class:`Trajectory` holds breakpoints ``t[0] = 0 < t[1] < ... < t[m]`` and
coefficients of shape ``(m, k, n_joints)``. On piece ``i`` the position of
every joint is

    q(t) = sum_j  c[i, j, :] * (t - t[i]) ** j,      t[i] <= t <= t[i+1]

so ``c[i, 0]`` is the position at the start of the piece, ``c[i, 1]`` its
velocity, ``2 * c[i, 2]`` its acceleration (ascending powers, the chapter's
``a_0 + a_1 t + a_2 t^2 + ...``). A cubic is one piece of degree 3, a single
LSPB three pieces of degree 2 (more when the joints blend for different
times), Craig's via-point LSPB 2p-1 pieces.

Evaluation is one vectorised routine (``searchsorted`` to find the piece,
then the powers of local time times the coefficient matrix, for all times
and joints at once); differentiation shifts coefficients. Planners only
build coefficients.

Shapes: time runs along axis 0 and joints along the last axis, always. A
scalar time gives ``(n_joints,)``, an array of N times ``(N, n_joints)``; a
one-joint trajectory keeps its joint axis (``(N, 1)``).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from ..validation import finite, positive

__all__ = ["SERVO_PERIOD", "Samples", "Trajectory"]

#: The chapter's servo period (section 7.5): setpoints every 5 ms.
SERVO_PERIOD = 0.005

# Relative tolerance for "the same instant" when times are compared.
_TIME_EPS = 1e-9


class Samples(NamedTuple):
    """Setpoints on a time grid: what a servo loop consumes.

    ``t`` has shape ``(N,)``; ``q``, ``qd``, ``qdd`` have shape
    ``(N, n_joints)``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


# The evaluator loops over runs of times in one piece (one matrix product
# each, ~1.3 us) when there are at least this many times per piece on
# average; otherwise gathering coefficients per time (~85 ns a time) wins.
_TIMES_PER_RUN = 12


@functools.cache
def _derivative_operator(k: int, orders: tuple[int, ...]) -> np.ndarray:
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


def derivative_coefficients(coeffs: np.ndarray, orders: tuple[int, ...]) -> np.ndarray:
    """Coefficients of the time derivatives ``orders`` side by side: ``(m, k, len(orders) * n)``.

    Column block ``i`` holds derivative ``orders[i]``, so one matrix product
    with the powers of tau evaluates all of them at once.
    """
    m, k, n = coeffs.shape
    return np.matmul(_derivative_operator(k, tuple(orders)), coeffs).reshape(m, k, len(orders) * n)


def _powers(tau: np.ndarray, k: int) -> np.ndarray:
    """The matrix ``[1, tau, tau^2, ..., tau^(k-1)]`` of shape ``(N, k)``.

    Built row by row in a ``(k, N)`` buffer and returned transposed: writing
    contiguous rows is several times cheaper than strided columns, and
    ``np.vander`` alone costs more than a whole evaluation at servo sizes.
    """
    rows = np.empty((k, tau.size))
    rows[0] = 1.0
    if k > 1:
        rows[1] = tau
        for j in range(2, k):
            np.multiply(rows[j - 1], tau, out=rows[j])
    # C order: np.dot with out= needs contiguous operands to avoid copies
    return np.ascontiguousarray(rows.T)


class Trajectory:
    """A piecewise polynomial in time for ``n_joints`` joints.

    Parameters
    ----------
    breakpoints : array_like, shape (m+1,)
        Piece boundaries, starting at 0, non-decreasing.
    coefficients : array_like, shape (m, k, n_joints)
        Ascending-power coefficients in the local time of each piece (see the
        module docstring).
    **facts
        Planner-specific results that ride along read-only, e.g. ``tb`` and
        ``v_max`` for LSPB. They are reachable as attributes (``traj.tb``) and
        as the mapping :attr:`facts`.

    Outside ``[0, duration]`` the trajectory holds its end state: position
    stays at the boundary value and velocity, acceleration and jerk are zero
    (the arm waits at rest).
    """

    def __init__(self, breakpoints, coefficients, **facts: Any):
        breaks = finite("breakpoints", breakpoints)
        coeffs = finite("coefficients", coefficients)
        if breaks.ndim != 1 or breaks.size < 2:
            raise ValueError(f"breakpoints must be 1-D with at least 2 entries, got shape {breaks.shape}")
        if coeffs.ndim != 3 or coeffs.shape[0] != breaks.size - 1 or coeffs.shape[1] < 1 or coeffs.shape[2] < 1:
            raise ValueError(
                f"coefficients must have shape (m, k, n_joints) with m = len(breakpoints) - 1 = {breaks.size - 1}, "
                f"got shape {coeffs.shape}"
            )
        if breaks[0] != 0.0:
            raise ValueError(f"breakpoints must start at 0, got {breaks[0]!r}")
        if (np.diff(breaks) < 0).any():
            raise ValueError(f"breakpoints must be non-decreasing, got {breaks.tolist()!r}")
        facts = {key: np.array(val) if isinstance(val, np.ndarray) else val for key, val in facts.items()}  # own copies
        self._init(breaks.copy(), coeffs.copy(), facts)

    # Planners call this with arrays they built themselves and know to be valid.
    @classmethod
    def _from_parts(cls, breaks: np.ndarray, coeffs: np.ndarray, facts: Mapping[str, Any] | None = None) -> Trajectory:
        self = cls.__new__(cls)
        self._init(breaks, coeffs, dict(facts) if facts else {})
        return self

    def _init(self, breaks: np.ndarray, coeffs: np.ndarray, facts: Mapping[str, Any]) -> None:
        self._breaks = _readonly(breaks)
        self._coeffs = _readonly(coeffs)
        self._inner = breaks[1:-1]
        self._duration = float(breaks[-1])
        for value in facts.values():
            if type(value) is np.ndarray:
                value.setflags(write=False)
        self._facts = MappingProxyType(facts)
        self._deriv_cache: dict[tuple[int, ...], np.ndarray] = {}

    # ------------------------------------------------------------------ facts
    def __getattr__(self, name: str) -> Any:
        # Only called when normal lookup fails; private names never are facts
        # (this also keeps copy/pickle from recursing before _facts exists).
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._facts[name]
        except KeyError:
            known = ", ".join(self._facts) or "none"
            raise AttributeError(f"Trajectory has no attribute {name!r} (planner facts: {known})") from None

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self._facts))

    def __getstate__(self):
        return {"breaks": self._breaks, "coeffs": self._coeffs, "facts": dict(self._facts)}

    def __setstate__(self, state):
        facts = {key: np.array(val) if isinstance(val, np.ndarray) else val for key, val in state["facts"].items()}
        self._init(np.array(state["breaks"]), np.array(state["coeffs"]), facts)

    @property
    def facts(self) -> Mapping[str, Any]:
        """Read-only mapping of the planner's results (blend times, ...)."""
        return self._facts

    # ------------------------------------------------------------- structure
    @property
    def duration(self) -> float:
        return self._duration

    @property
    def n_joints(self) -> int:
        return self._coeffs.shape[2]

    @property
    def breakpoints(self) -> np.ndarray:
        return self._breaks

    @property
    def coefficients(self) -> np.ndarray:
        return self._coeffs

    @property
    def degree(self) -> int:
        return self._coeffs.shape[1] - 1

    @property
    def n_pieces(self) -> int:
        return self._coeffs.shape[0]

    def __repr__(self) -> str:
        facts = f", facts=[{', '.join(self._facts)}]" if self._facts else ""
        return (
            f"Trajectory(duration={self._duration:.6g}, n_joints={self.n_joints}, "
            f"pieces={self.n_pieces}, degree={self.degree}{facts})"
        )

    # ------------------------------------------------------------ evaluation
    def _derivatives(self, orders: tuple[int, ...]) -> np.ndarray:
        if orders not in self._deriv_cache:
            self._deriv_cache[orders] = derivative_coefficients(self._coeffs, orders)
        return self._deriv_cache[orders]

    def _evaluate(self, t: np.ndarray, orders: tuple[int, ...], *, ascending: bool = False) -> np.ndarray:
        """The evaluator: derivatives ``orders`` at times ``t`` in [0, duration].

        ``searchsorted`` finds each time's piece; the powers of its local time
        times the piece's (derivative) coefficient matrix give the values.
        Sorted times (the servo grid) fall into contiguous runs, one matrix
        product per piece; few times per piece or unsorted times use Horner's
        rule on coefficients gathered per time instead (``ascending=True`` promises
        sorted times and skips the check).

        Returns ``(N, len(orders) * n)``: column block ``i`` is derivative
        ``orders[i]``.
        """
        coeffs = self._deriv_cache.get(orders)
        if coeffs is None:
            coeffs = self._deriv_cache[orders] = derivative_coefficients(self._coeffs, orders)
        m, k, width = coeffs.shape
        if m == 1:
            return np.matmul(_powers(t, k), coeffs[0])
        piece = self._inner.searchsorted(t, side="right")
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

    def evaluate(self, t, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative at times ``t`` (scalar or array).

        Returns ``(n_joints,)`` for a scalar ``t`` and ``(*t.shape, n_joints)``
        otherwise. Times outside ``[0, duration]`` hold the end state.
        """
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
            raise ValueError(f"order must be a non-negative integer, got {order!r}")
        times = finite("t", t)
        flat = times.reshape(-1)
        values = self._evaluate(np.clip(flat, 0.0, self._duration), (int(order),))
        if order > 0:
            outside = (flat < 0.0) | (flat > self._duration)
            if outside.any():
                values[outside] = 0.0
        return values.reshape((*times.shape, self.n_joints))

    def position(self, t) -> np.ndarray:
        return self.evaluate(t, 0)

    def velocity(self, t) -> np.ndarray:
        return self.evaluate(t, 1)

    def acceleration(self, t) -> np.ndarray:
        return self.evaluate(t, 2)

    def jerk(self, t) -> np.ndarray:
        return self.evaluate(t, 3)

    def sample_times(self, dt: float = SERVO_PERIOD) -> np.ndarray:
        """The servo grid ``0, dt, 2 dt, ...`` ending exactly at ``duration``."""
        dt = positive("dt", dt)
        steps = int(self._duration / dt + _TIME_EPS)
        grid = _servo_grid(steps, dt)
        if self._duration - grid[-1] > _TIME_EPS * max(dt, self._duration):
            return np.append(grid, self._duration)
        times = grid.copy()
        times[-1] = self._duration
        return times

    def sample(self, dt: float = SERVO_PERIOD) -> Samples:
        """Position, velocity and acceleration every ``dt`` seconds.

        The grid includes 0 and ``duration`` (the last step may be shorter).
        """
        times = self.sample_times(dt)
        n = self._coeffs.shape[2]
        values = self._evaluate(times, (0, 1, 2), ascending=True)
        return Samples(times, values[:, :n], values[:, n : 2 * n], values[:, 2 * n :])

    # ------------------------------------------------------------ composition
    def then(self, other: Trajectory, *, tol: float = 1e-9) -> Trajectory:
        """This trajectory followed by ``other`` (shifted to start at our end).

        The junction must be continuous in position and velocity (within
        ``tol`` relative to the magnitude), since a jump there would need
        infinite velocity or acceleration; ``ValueError`` says by how much it
        is not.
        """
        if not isinstance(other, Trajectory):
            raise TypeError(f"then() expects a Trajectory, got {type(other).__name__}")
        if other.n_joints != self.n_joints:
            raise ValueError(f"cannot chain {self.n_joints} joints with {other.n_joints} joints")
        self._check_junction(other, tol)
        k = max(self._coeffs.shape[1], other._coeffs.shape[1])
        coeffs = np.concatenate([_pad_degree(self._coeffs, k), _pad_degree(other._coeffs, k)])
        breaks = np.concatenate([self._breaks, other._breaks[1:] + self._duration])
        return Trajectory._from_parts(breaks, coeffs)

    def _check_junction(self, other: Trajectory, tol: float) -> None:
        n = self.n_joints
        ends = self._evaluate(np.array([self._duration]), (0, 1))[0].reshape(2, n)
        starts = other._evaluate(np.array([0.0]), (0, 1))[0].reshape(2, n)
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

    def to_ppoly(self):
        """The same curve as a :class:`scipy.interpolate.PPoly` (descending powers)."""
        from scipy.interpolate import (
            PPoly,
        )  # lazy: scipy.interpolate is slow to import and only this converter needs it

        c = np.transpose(self._coeffs[:, ::-1, :], (1, 0, 2))
        return PPoly(c, self._breaks, extrapolate=False)


def _horner_gathered(coeffs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Horner's rule on per-time coefficients ``(N, k, w)``: ``(N, w)``."""
    k = coeffs.shape[1]
    tau = tau[:, None]
    out = coeffs[:, k - 1].copy()
    for j in range(k - 2, -1, -1):
        out *= tau
        out += coeffs[:, j]
    return out


@functools.lru_cache(maxsize=256)
def _servo_grid(steps: int, dt: float) -> np.ndarray:
    """0, dt, ..., steps * dt (read-only, shared): most plans in a run share
    their servo period and often their length, so the grid is made once."""
    grid = np.arange(steps + 1, dtype=float)
    grid *= dt
    return _readonly(grid)


@functools.lru_cache(maxsize=64)
def _piece_numbers(m: int) -> np.ndarray:
    """1 .. m: searched in the sorted piece indices they give where each run ends."""
    return _readonly(np.arange(1, m + 1))


def _pad_degree(coeffs: np.ndarray, k: int) -> np.ndarray:
    if coeffs.shape[1] == k:
        return coeffs
    pad = np.zeros((coeffs.shape[0], k - coeffs.shape[1], coeffs.shape[2]))
    return np.concatenate([coeffs, pad], axis=1)
