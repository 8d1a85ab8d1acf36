"""Merge per-joint piecewise polynomials onto one set of breakpoints.

LSPB blends for a different time on each joint (Example 7.1: 0.347 s and
0.128 s), but a trajectory has one time axis for all joints. The
planners therefore describe each joint with its own breakpoints, all joints
with the same number of pieces, and this module re-expresses them on the
union of those breakpoints by a Taylor shift of each piece.
"""

from __future__ import annotations

import numpy as np

from .trajectory import FloatArray

__all__ = ["merge_joint_pieces"]

# Breakpoints closer than this (relative to the duration) are one instant.
_MERGE_RTOL = 1e-12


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

    The result is for :meth:`Trajectory.construct_fast`: valid, and not
    shared with anything the caller still changes.
    """
    m, _k, n = coeffs.shape
    end = float(breaks[-1, 0])
    inner = breaks[1:-1]
    if shared is None:
        shared = (
            n == 1
            or m == 1
            or np.maximum.reduce(np.abs(inner - inner[:, :1]), axis=None) <= _MERGE_RTOL * max(end, 1.0)
        )
    if shared:
        # All joints share their breakpoints: nothing to merge.
        return breaks[:, 0].copy(), coeffs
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
