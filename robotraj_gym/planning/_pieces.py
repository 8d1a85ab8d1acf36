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

__all__ = ["JointTable", "evaluate_joint_pieces", "joint_table", "merge_joint_pieces"]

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
@functools.lru_cache(maxsize=64)
def derivative_slots(k: int, orders: tuple[int, ...]) -> tuple[int, ...]:
    """How many coefficients derivative ``order`` of a degree ``k - 1`` polynomial keeps: k - order, at least one."""
    return tuple(max(k - order, 1) for order in orders)


@functools.cache
def _table_operator(k: int, orders: tuple[int, ...]) -> FloatArray:
    """``(sum of slots, k)``: maps a piece's coefficients to those of the derivatives ``orders``, stacked.

    Slot ``j`` of derivative ``d`` is ``(j+d)!/j! c_{j+d}`` (``d/dt sum c_j tau^j``
    applied ``d`` times); a derivative past the degree is one slot of zero.
    """
    slots = derivative_slots(k, orders)
    op = np.zeros((sum(slots), k))
    row = 0
    for order, count in zip(orders, slots, strict=True):
        for j in range(count):
            if j + order < k:
                op[row + j, j + order] = math.perm(j + order, order)
        row += count
    op.setflags(write=False)
    return op


class JointTable(NamedTuple):
    """What :func:`evaluate_joint_pieces` gathers from, for one set of derivative orders.

    Column ``j * m + p`` of ``slots_by_piece`` is piece ``p`` of joint ``j``
    (joint-major, so a joint's pieces are adjacent); row 0 holds the piece's
    start time, the next rows the coefficients of every derivative
    (``slots`` rows each, ascending powers). Rows, not columns, per
    coefficient: the gathered values of one coefficient are then contiguous,
    and numpy's arithmetic on them several times faster than on strided
    ones. ``starts`` is row 0 on its own, ``last`` the columns of every
    joint's last piece.
    """

    starts: FloatArray
    slots_by_piece: FloatArray
    slots: tuple[int, ...]
    last: IntArray
    n: int


def joint_table(breaks: FloatArray, coeffs: FloatArray, orders: tuple[int, ...]) -> JointTable:
    """The :class:`JointTable` of per-joint pieces ``breaks (m+1, n)``, ``coeffs (m, k, n)`` for ``orders``."""
    m, k, n = coeffs.shape
    op, slots = _table_operator(k, orders), derivative_slots(k, orders)
    table = np.empty((1 + op.shape[0], n, m))
    table[0] = breaks[:-1].T
    table[1:] = np.matmul(op, coeffs).transpose(1, 2, 0)
    table = table.reshape(table.shape[0], n * m)
    return JointTable(table[0], table, slots, _last_columns(n, m), n)


@functools.lru_cache(maxsize=64)
def _last_columns(n: int, m: int) -> IntArray:
    """``j * m + m - 1``: the table column of every joint's last piece."""
    return _readonly(np.arange(1, n + 1, dtype=np.intp) * m - 1)  # type: ignore[return-value]


def _gather_sorted(table: JointTable, t: FloatArray) -> FloatArray:
    """``(rows, n * N)``: for sorted times, joint by joint, the table column of the piece each time falls in.

    A joint's pieces cover runs of consecutive times, so one ``searchsorted``
    gives where every run starts and ``repeat`` copies each piece's column
    along its run, for all joints at once. (Joint j's first piece starts at
    0, so its run starts at the first time.)
    """
    first = t.searchsorted(table.starts)
    run = np.empty_like(first)
    run[:-1] = first[1:]
    run[table.last] = t.size
    run -= first
    return np.repeat(table.slots_by_piece, run, axis=1)


def _gather_compared(table: JointTable, t: FloatArray) -> FloatArray:
    """``(rows, n * N)`` like :func:`_gather_sorted`, for any times: each compared with every piece start."""
    n = table.n
    m = table.starts.size // n
    inner = table.starts.reshape(n, 1, m)[:, :, 1:]
    piece = np.add.reduce(inner <= t[:, None], axis=2, dtype=np.intp)  # (n, N)
    piece += (table.last - (m - 1))[:, None]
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
    and put back. The arrays are transposed views: the work runs joint by
    joint, along time, where numpy's loops are long.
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
    values = []
    row = 1
    for count in table.slots:
        values.append(_horner(gathered[row : row + count], tau).T)
        row += count
    return values


def _horner(coeffs: FloatArray, tau: FloatArray) -> FloatArray:
    """sum_j coeffs[j] tau^j, ``(n, N)``; with one coefficient, a view of it."""
    top = coeffs.shape[0] - 1
    if top == 0:
        constant: FloatArray = coeffs[0]
        return constant
    out: FloatArray = np.multiply(coeffs[top], tau)
    out += coeffs[top - 1]
    for j in range(top - 2, -1, -1):
        out *= tau
        out += coeffs[j]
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
