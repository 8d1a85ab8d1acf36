"""Per-joint pieces: evaluating them as they are, and merging them onto one set of breakpoints.

LSPB blends for a different time on each joint (Example 7.1: 0.347 s and
0.128 s). The planners describe each joint with its own breakpoints, all
joints with the same number of pieces: breakpoints ``(m+1, n)`` and
coefficients ``(m, k, n)``. A :class:`~robotraj_gym.planning.Trajectory`
keeps them in that form and evaluates every joint on its own breakpoints
(:func:`evaluate_joint_pieces`); :func:`merge_joint_pieces` re-expresses
them on the union of the breakpoints by a Taylor shift of each piece, for
the code that asks for one shared set (``Trajectory.breakpoints``,
``to_ppoly``).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

__all__ = ["JointTable", "evaluate_joint_pieces", "joint_table", "merge_joint_pieces", "table_layout", "table_of"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

# Breakpoints closer than this (relative to the duration) are one instant.
_MERGE_RTOL = 1e-12

# Up to this many times the piece of every (time, joint) is found by comparing
# against all breakpoints at once; more sorted times use two searchsorted calls.
_COMPARE_TIMES = 8


def _readonly(arr: npt.NDArray[np.generic]) -> npt.NDArray[np.generic]:
    arr.setflags(write=False)
    return arr


# --------------------------------------------------------------- evaluation
@functools.cache
def table_layout(k: int, orders: tuple[int, ...]) -> tuple[FloatArray, tuple[tuple[int, ...], ...]]:
    """What a :class:`JointTable` of pieces with ``k`` coefficients holds for the derivatives ``orders``.

    Returns the operator ``(u, k)`` mapping a piece's coefficients to the
    ``u`` distinct coefficient rows the derivatives need, and for every
    order the rows of its coefficients among the gathered ones (ascending
    powers; the piece start comes first, so they count from 1). Slot ``j`` of
    derivative ``d`` is ``(j+d)!/j! c_{j+d}`` (``d/dt sum c_j tau^j``
    applied ``d`` times); a derivative past the degree is one slot of zero.
    Slots that are the same multiple of the same coefficient share a row
    (position and velocity both use ``c_1``, velocity and acceleration
    ``2 c_2``), so fewer rows are gathered.
    """
    keys: list[tuple[int, int]] = []  # (coefficient, factor); (k, 0) is the zero slot
    rows = []
    for order in orders:
        mine = []
        for j in range(max(k - order, 1)):
            key = (j + order, math.perm(j + order, order)) if j + order < k else (k, 0)
            if key not in keys:
                keys.append(key)
            mine.append(1 + keys.index(key))
        rows.append(tuple(mine))
    op = np.zeros((len(keys), k))
    for row, (index, factor) in enumerate(keys):
        if factor:
            op[row, index] = factor
    op.setflags(write=False)
    return op, tuple(rows)


class JointTable(NamedTuple):
    """What :func:`evaluate_joint_pieces` gathers from, for one set of derivative orders.

    Column ``j * m + p`` of ``slots_by_piece`` is piece ``p`` of joint ``j``
    (joint-major, so a joint's pieces are adjacent); row 0 holds the piece's
    start time, the next rows the distinct coefficient rows of the
    derivatives (:func:`table_layout`), and ``rows`` says, per order, which
    rows hold its coefficients (ascending powers). Rows, not columns, per
    coefficient: the gathered values of one coefficient are then contiguous,
    and numpy's arithmetic on them several times faster than on strided
    ones. ``starts`` is row 0 on its own, and ``bounds`` every piece's end
    (the next piece's start; past every time for a joint's last piece)
    followed by ``starts``, for one search.
    """

    starts: FloatArray
    bounds: FloatArray
    slots_by_piece: FloatArray
    rows: tuple[tuple[int, ...], ...]
    n: int


def joint_table(breaks: FloatArray, coeffs: FloatArray, orders: tuple[int, ...]) -> JointTable:
    """The :class:`JointTable` of per-joint pieces ``breaks (m+1, n)``, ``coeffs (m, k, n)`` for ``orders``."""
    m, k, n = coeffs.shape
    op, rows = table_layout(k, orders)
    table = np.empty((2 + op.shape[0], n, m))
    table[0] = breaks[1:].T
    table[0, :, -1] = np.inf
    table[1] = breaks[:-1].T
    table[2:] = np.matmul(op, coeffs).transpose(1, 2, 0)
    return table_of(table, rows)


def table_of(table: FloatArray, rows: tuple[tuple[int, ...], ...]) -> JointTable:
    """The :class:`JointTable` of a C-contiguous ``(2 + u, n, m)`` array: every piece's end (past
    every time for a joint's last piece), its start, then the coefficient rows of :func:`table_layout`.

    For planners that compute the table of their pieces directly.
    """
    r, n, m = table.shape
    flat = table.reshape(r, n * m)
    return JointTable(flat[1], flat[:2].reshape(-1), flat[1:], rows, n)


@functools.lru_cache(maxsize=64)
def _last_columns(n: int, m: int) -> IntArray:
    """``j * m + m - 1``: the table column of every joint's last piece."""
    return _readonly(np.arange(1, n + 1, dtype=np.intp) * m - 1)  # type: ignore[return-value]


def _gather_sorted(table: JointTable, t: FloatArray) -> FloatArray:
    """``(rows, n * N)``: for sorted times, joint by joint, the table column of the piece each time falls in.

    A joint's pieces cover runs of consecutive times, so one ``searchsorted``
    of every piece's end and start gives the length of every run, and
    ``repeat`` copies each piece's column along its run, for all joints at
    once. (Joint j's first piece starts at 0 and its last ends past every
    time, so its runs cover all the times.)
    """
    found = t.searchsorted(table.bounds)
    half = found.size // 2
    return table.slots_by_piece.repeat(np.subtract(found[:half], found[half:]), axis=1)


def _gather_compared(table: JointTable, t: FloatArray) -> FloatArray:
    """``(rows, n * N)`` like :func:`_gather_sorted`, for any times: each compared with every piece start."""
    n = table.n
    m = table.starts.size // n
    inner = table.starts.reshape(n, 1, m)[:, :, 1:]
    piece = np.add.reduce(inner <= t[:, None], axis=2, dtype=np.intp)  # (n, N)
    piece += (_last_columns(n, m) - (m - 1))[:, None]
    gathered: FloatArray = table.slots_by_piece.take(piece.reshape(-1), axis=1)
    return gathered


def evaluate_joint_pieces(table: JointTable, t: FloatArray, *, ascending: bool) -> list[FloatArray]:
    """Derivatives at times ``t`` (in range) of every joint on its own pieces: one ``(N, n)`` array per order.

    Every (joint, time) gets its piece's start and coefficients and
    Horner's rule evaluates them; no breakpoints are merged. A time on a
    breakpoint belongs to the piece that starts there (the last one, when
    zero-width pieces share the instant), as ``searchsorted(...,
    side="right")`` on one joint's breakpoints would say. ``ascending``
    promises sorted times; more than a few unsorted ones are sorted first
    and put back. The arrays are transposed views (of one buffer, where an
    order's only coefficient row is gathered as it is): the work runs joint
    by joint, along time, where numpy's loops are long.
    """
    n = table.n
    if t.size <= _COMPARE_TIMES:
        gathered = _gather_compared(table, t)
    elif ascending or not (t[1:] < t[:-1]).any():
        gathered = _gather_sorted(table, t)
    else:
        order = np.argsort(t, kind="stable")
        values = evaluate_joint_pieces(table, t[order], ascending=True)
        out = np.empty((len(values), t.size, n))
        out[:, order] = values
        return list(out)
    gathered = gathered.reshape(gathered.shape[0], n, t.size)
    tau = np.subtract(t, gathered[0], out=gathered[0])
    if table.rows == _QUADRATIC_ROWS:
        return _quadratic(gathered, tau)
    return [_horner(gathered, rows, tau).T for rows in table.rows]


# Position, velocity and acceleration of pieces of degree 2 (LSPB): the
# gathered rows are the start, c_0, c_1, c_2 and 2 c_2.
_QUADRATIC_ROWS = ((1, 2, 3), (2, 4), (4,))


def _quadratic(gathered: FloatArray, tau: FloatArray) -> list[FloatArray]:
    """Position, velocity and acceleration of degree-2 pieces in five operations, in the gathered buffer.

    With u = c_2 tau and w = c_1 + u: position c_0 + w tau, velocity
    w + u, acceleration 2 c_2 (its gathered row).
    """
    c0, c1, c2, acc = gathered[1], gathered[2], gathered[3], gathered[4]
    u = np.multiply(c2, tau, out=c2)
    w = np.add(c1, u, out=c1)
    position = np.multiply(w, tau, out=gathered[0])  # tau is not needed after this
    position += c0
    velocity = np.add(w, u, out=u)
    return [position.T, velocity.T, acc.T]


def _horner(gathered: FloatArray, rows: tuple[int, ...], tau: FloatArray) -> FloatArray:
    """sum_j gathered[rows[j]] tau^j, ``(n, N)``; with one coefficient, a view of its row."""
    top = len(rows) - 1
    if top == 0:
        constant: FloatArray = gathered[rows[0]]
        return constant
    out: FloatArray = np.multiply(gathered[rows[top]], tau)
    out += gathered[rows[top - 1]]
    for j in range(top - 2, -1, -1):
        out *= tau
        out += gathered[rows[j]]
    return out


# ------------------------------------------------------------------ merging
def _union_breakpoints(breaks: FloatArray) -> FloatArray:
    flat = np.sort(breaks, axis=None)
    end = flat[-1]
    keep = np.empty(flat.size, dtype=bool)
    keep[0] = True
    np.greater(flat[1:] - flat[:-1], _MERGE_RTOL * max(end, 1.0), out=keep[1:])
    union = flat[keep]
    if union.size == 1:  # a zero-duration plan: one empty piece
        return np.array([0.0, 0.0])
    union[-1] = end
    return union


def _taylor_shift(coeffs: FloatArray, offset: FloatArray) -> FloatArray:
    """Coefficients ``(k, U, n)`` of p(offset + tau) given those of p(tau).

    c'_i = sum_{l >= i} binom(l, i) c_l offset^(l - i), done as repeated
    synthetic division (``offset`` has shape ``(U, n)``); the input is
    modified in place and returned. Powers lead so each step works on
    contiguous ``(U, n)`` blocks.
    """
    k = coeffs.shape[0]
    for i in range(k - 1):
        for j in range(k - 2, i - 1, -1):
            coeffs[j] += offset * coeffs[j + 1]
    return coeffs


def shares_breakpoints(breaks: FloatArray) -> bool:
    """Whether all joints' breakpoints ``(m+1, n)`` are the same instants (within ``_MERGE_RTOL``)."""
    inner = breaks[1:-1]
    if breaks.shape[1] == 1 or inner.size == 0:
        return True
    end = float(breaks[-1, 0])
    return bool(np.maximum.reduce(np.abs(inner - inner[:, :1]), axis=None) <= _MERGE_RTOL * max(end, 1.0))


def merge_joint_pieces(
    breaks: FloatArray, coeffs: FloatArray, *, shared: bool | None = None
) -> tuple[FloatArray, FloatArray]:
    """Breakpoints ``(M+1,)`` and coefficients ``(M, k, n_joints)`` of one trajectory from per-joint pieces.

    Parameters
    ----------
    breaks : (m+1, n_joints)
        Each column is one joint's breakpoints, starting at 0 and all ending
        at the same time; zero-width pieces are allowed.
    coeffs : (m, k, n_joints)
        Ascending-power coefficients of each joint's pieces in their own
        local time.
    shared : bool, optional
        The caller already knows whether all joints share their breakpoints
        (within ``_MERGE_RTOL``); None makes this function check.

    The result is valid for :meth:`Trajectory.construct_fast` and shares no
    memory with the input.
    """
    _m, _k, n = coeffs.shape
    if shared is None:
        shared = shares_breakpoints(breaks)
    if shared:
        # All joints share their breakpoints: nothing to merge.
        return breaks[:, 0].copy(), coeffs.copy()
    union = _union_breakpoints(breaks)
    starts = union[:-1]
    mids = 0.5 * (starts + union[1:])
    # piece[u, j]: which of joint j's pieces covers the new piece u
    piece = np.add.reduce(breaks[None, 1:-1, :] <= mids[:, None, None], axis=1)
    cols = np.arange(n)
    offset = starts[:, None] - breaks[piece, cols]
    local = coeffs.transpose(1, 0, 2)[:, piece, cols]  # (k, U, n), a copy
    merged = _taylor_shift(local, offset).transpose(1, 0, 2)
    return union, np.ascontiguousarray(merged)
