"""Compiled inner loops of :mod:`.capsules` (numba): capsule clearance to spheres and boxes.

:func:`~.capsules._clearance3` in numpy spends most of its time in the
overhead of many small array operations, not in arithmetic; the arm
envs call it thousands of times per second of training. These kernels do
the same mathematics pair by pair in compiled loops. The numpy functions
of :mod:`.capsules` stay the reference: ``tests/test_capsules.py``
checks that both agree to rounding on random capsules, spheres and boxes,
and PyBullet checks both.

Compiled once per machine (``cache=True`` keeps the machine code on disk).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: numpy's error model (a division by zero gives inf or nan, as in numpy, with no checks compiled in)
_compiled = njit(cache=True, nogil=True, error_model="numpy")


@_compiled
def _clip(x: float, low: float, high: float) -> float:
    return min(max(x, low), high)


@_compiled
def segment_box(a0, a1, a2, d0, d1, d2, h0, h1, h2) -> float:  # pragma: no cover - compiled
    """Signed distance of the segment ``a + t d`` (t in [0, 1]) to the box ``[-h, h]`` (box frame).

    The same method as :func:`~.capsules.segment_box_distance`: the squared
    distance is convex and piecewise quadratic in t with breaks where a
    coordinate crosses a face plane, so its minimum is where the piecewise
    linear slope crosses zero between sorted breaks; where they meet,
    minus the penetration depth by separating axes.
    """
    a = (a0, a1, a2)
    d = (d0, d1, d2)
    h = (h0, h1, h2)
    ts = np.empty(8)
    ts[0], ts[1] = 0.0, 1.0
    for c in range(3):
        safe = d[c] if abs(d[c]) >= 1e-12 else 1e-12  # a coordinate that does not change never crosses a face
        ts[2 + c] = _clip((-h[c] - a[c]) / safe, 0.0, 1.0)
        ts[5 + c] = _clip((h[c] - a[c]) / safe, 0.0, 1.0)
    for i in range(1, 8):  # insertion sort of eight breaks
        x, j = ts[i], i - 1
        while j >= 0 and ts[j] > x:
            ts[j + 1] = ts[j]
            j -= 1
        ts[j + 1] = x
    slope = np.empty(8)  # half the derivative of the squared distance at each break: nondecreasing
    negative = 0
    for i in range(8):
        g = 0.0
        for c in range(3):
            p = a[c] + ts[i] * d[c]
            g += (p - _clip(p, -h[c], h[c])) * d[c]
        slope[i] = g
        negative += g < 0.0
    # the minimum: at the first break with slope >= 0, or before it, where the slope crosses zero
    k = min(negative, 7)
    km = max(k - 1, 0)
    t_hi, t_lo, g_hi, g_lo = ts[k], ts[km], slope[k], slope[km]
    span = g_hi - g_lo if g_hi > g_lo else 1.0
    t = t_lo - g_lo * (t_hi - t_lo) / span if g_lo < 0.0 else t_hi
    squared = 0.0
    for c in range(3):
        p = a[c] + t * d[c]
        e = p - _clip(p, -h[c], h[c])
        squared += e * e
    distance = math.sqrt(squared)
    if distance > 1e-9:
        return distance
    # they meet: the deepest separating axis (box faces, then d x e_k)
    faces = -math.inf
    mid = (a0 + 0.5 * d0, a1 + 0.5 * d1, a2 + 0.5 * d2)
    length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    for c in range(3):
        faces = max(faces, abs(mid[c]) - 0.5 * abs(d[c]) - h[c])
    faces = max(faces, _cross_gap(mid[1], mid[2], d1, d2, h1, h2, length))
    faces = max(faces, _cross_gap(mid[0], mid[2], d0, d2, h0, h2, length))
    return max(faces, _cross_gap(mid[0], mid[1], d0, d1, h0, h1, length))


@_compiled
def _cross_gap(ci, cj, di, dj, hi, hj, length) -> float:  # pragma: no cover - compiled
    """The gap along u = d x e_k, whose (i, j) plane holds the segment's projection (a point): -inf if d || e_k."""
    norm = math.sqrt(di * di + dj * dj)
    if norm > 1e-12 * length:
        return (abs(ci * dj - cj * di) - hi * abs(dj) - hj * abs(di)) / norm
    return -math.inf


@_compiled
def clearance(a, b, radius, is_box, centers, sizes, rotations, limit, use_limit, fill, use_fill):  # pragma: no cover
    """Signed clearance ``(N, K, M)`` of capsules ``a``-``b`` ``(3, N, K)`` with radii ``(K,)`` to M obstacles.

    Spheres exactly; boxes exactly, unless ``use_limit``: then a box whose
    cheap bound (separating axes along its own faces) exceeds ``limit[m]``
    keeps that bound (or ``fill`` when ``use_fill``), as in
    :func:`~.capsules._clearance3`.
    """
    n, k_count, m_count = a.shape[1], a.shape[2], centers.shape[0]
    out = np.empty((n, k_count, m_count))
    for m in range(m_count):
        c0, c1, c2 = centers[m, 0], centers[m, 1], centers[m, 2]
        box = is_box[m]
        rot = rotations[m]
        h0, h1, h2 = sizes[m, 0], sizes[m, 1], sizes[m, 2]
        for i in range(n):
            for k in range(k_count):
                ax, ay, az = a[0, i, k], a[1, i, k], a[2, i, k]
                dx, dy, dz = b[0, i, k] - ax, b[1, i, k] - ay, b[2, i, k] - az
                r = radius[k]
                if not box:
                    rx, ry, rz = c0 - ax, c1 - ay, c2 - az
                    dd = dx * dx + dy * dy + dz * dz
                    t = _clip((rx * dx + ry * dy + rz * dz) / (dd if dd > 0.0 else 1.0), 0.0, 1.0)
                    ex, ey, ez = t * dx - rx, t * dy - ry, t * dz - rz
                    out[i, k, m] = math.sqrt(ex * ex + ey * ey + ez * ez) - r - h0
                    continue
                # into the box frame: R^T (a - c), R^T d
                px, py, pz = ax - c0, ay - c1, az - c2
                la0 = rot[0, 0] * px + rot[1, 0] * py + rot[2, 0] * pz
                la1 = rot[0, 1] * px + rot[1, 1] * py + rot[2, 1] * pz
                la2 = rot[0, 2] * px + rot[1, 2] * py + rot[2, 2] * pz
                ld0 = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
                ld1 = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
                ld2 = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
                if use_limit:
                    bound = max(
                        abs(la0 + 0.5 * ld0) - 0.5 * abs(ld0) - h0,
                        abs(la1 + 0.5 * ld1) - 0.5 * abs(ld1) - h1,
                        abs(la2 + 0.5 * ld2) - 0.5 * abs(ld2) - h2,
                    )
                    if bound - r > limit[m]:
                        out[i, k, m] = fill if use_fill else bound - r
                        continue
                out[i, k, m] = segment_box(la0, la1, la2, ld0, ld1, ld2, h0, h1, h2) - r
    return out


@_compiled
def world_points(q, slots, turns, child, parent, index, fixed, capsule_frame, local):  # pragma: no cover - compiled
    """Points fixed in the links, in the world: ``(E, 3, N, K)`` at the configurations ``q (N, n)``.

    The chain of :meth:`~.capsules.ArmCapsules._transforms`, pose by pose:
    a revolute step is ``B0 + sin q B1 + (1 - cos q) B2`` (``turns (3, R, 4, 4)``,
    its joint ``q[:, slots[r]]``), a fixed step ``fixed[s]``, and link
    ``child[s]`` is link ``parent[s]`` times its step. Capsule k's points
    ``local (K, 4, E)`` (homogeneous) ride on link ``capsule_frame[k]``.
    """
    n, k_count, e_count = q.shape[0], local.shape[0], local.shape[2]
    steps = child.shape[0]
    out = np.empty((e_count, 3, n, k_count))
    frames = np.empty((steps + 1, 4, 4))
    step = np.empty((4, 4))
    for u in range(4):
        for v in range(4):
            frames[0, u, v] = 1.0 if u == v else 0.0
    for i in range(n):
        for s in range(steps):
            r = index[s]
            if r >= 0:
                angle = q[i, slots[r]]
                sin, versine = math.sin(angle), 1.0 - math.cos(angle)
                for u in range(4):
                    for v in range(4):
                        step[u, v] = turns[0, r, u, v] + sin * turns[1, r, u, v] + versine * turns[2, r, u, v]
            else:
                for u in range(4):
                    for v in range(4):
                        step[u, v] = fixed[s, u, v]
            top = frames[parent[s]]
            for u in range(4):
                for v in range(4):
                    frames[child[s], u, v] = (
                        top[u, 0] * step[0, v]
                        + top[u, 1] * step[1, v]
                        + top[u, 2] * step[2, v]
                        + top[u, 3] * step[3, v]
                    )
        for k in range(k_count):
            frame = frames[capsule_frame[k]]
            for e in range(e_count):
                x, y, z, w = local[k, 0, e], local[k, 1, e], local[k, 2, e], local[k, 3, e]
                for u in range(3):
                    out[e, u, i, k] = frame[u, 0] * x + frame[u, 1] * y + frame[u, 2] * z + frame[u, 3] * w
    return out


@_compiled
def _segment_segment(ends_a, ends_b, row, i, j) -> float:  # pragma: no cover - compiled
    """Distance between the segments of capsules i and j at ``row`` of ends ``(3, N, K)``, as
    :func:`~.capsules.segment_distance` (Ericson 5.1.9, parallel and point-like segments included)."""
    a = e = f = c = b = 0.0
    for u in range(3):
        d1 = ends_b[u, row, i] - ends_a[u, row, i]
        d2 = ends_b[u, row, j] - ends_a[u, row, j]
        r = ends_a[u, row, i] - ends_a[u, row, j]
        a += d1 * d1
        e += d2 * d2
        f += d2 * r
        c += d1 * r
        b += d1 * d2
    tiny = 1e-18
    denom = a * e - b * b
    if e > tiny:
        s = (b * f - c * e) / denom if denom > tiny * max(a * e, tiny) else 0.0
    else:  # the second segment a point
        s = -c / a if a > tiny else 0.0
    s = _clip(s, 0.0, 1.0)
    t = (b * s + f) / e if e > tiny else 0.0
    t_clamped = _clip(t, 0.0, 1.0)
    if t != t_clamped:  # t outside [0, 1]: clamp it and recompute s for the clamped t
        s = _clip((b * t_clamped - c) / a, 0.0, 1.0) if a > tiny else 0.0
    squared = 0.0
    for u in range(3):
        d1 = ends_b[u, row, i] - ends_a[u, row, i]
        d2 = ends_b[u, row, j] - ends_a[u, row, j]
        g = (ends_a[u, row, i] + s * d1) - (ends_a[u, row, j] + t_clamped * d2)
        squared += g * g
    return math.sqrt(squared)


@_compiled
def _pair_exact(oa, ob, row, i, j, radius) -> float:  # pragma: no cover - compiled
    return _segment_segment(oa, ob, row, i, j) - radius[i] - radius[j]


@_compiled
def _travel(joint_cum, lever, a, b, col) -> float:  # pragma: no cover - compiled
    """How far column ``col`` of ``lever (n, X)`` can move from tick a to tick b."""
    total = 0.0
    for j in range(joint_cum.shape[1]):
        total += (joint_cum[b, j] - joint_cum[a, j]) * lever[j, col]
    return total


@_compiled
def _touching(outer, floor, caps, t) -> bool:  # pragma: no cover - compiled
    """Does tick ``t`` touch an obstacle (any capsule) or the floor (capsules ``caps``)?"""
    for k in range(outer.shape[1]):
        for o in range(outer.shape[2]):
            if outer[t, k, o] <= 0.0:
                return True
    return _floor_touching(floor, caps, t)


@_compiled
def _floor_touching(floor, caps, t) -> bool:  # pragma: no cover - compiled
    touching = False
    for c in range(caps.shape[0]):
        touching |= floor[t, caps[c]] <= 0.0
    return touching


@_compiled
def _below(values, level) -> bool:  # pragma: no cover - compiled
    for v in values:  # noqa: SIM110 - a loop, not any() over a generator: numba compiles the loop
        if v < level:
            return True
    return False


@_compiled
def _indices(mask):  # pragma: no cover - compiled
    """``np.flatnonzero(mask)`` (numpy's own compiles far slower)."""
    count = 0
    for flag in mask:
        count += flag
    out = np.empty(count, dtype=np.int64)
    count = 0
    for i in range(mask.size):
        if mask[i]:
            out[count] = i
            count += 1
    return out


@_compiled
def _gather_rows(values, rows):  # pragma: no cover - compiled
    """``values[rows]`` of ``(N, n)``, contiguous."""
    out = np.empty((rows.size, values.shape[1]))
    for r in range(rows.size):
        for j in range(values.shape[1]):
            out[r, j] = values[rows[r], j]
    return out


@_compiled
def _gather(ends, ticks):  # pragma: no cover - compiled
    """``ends[:, ticks]`` of ``(3, N, K)``, contiguous."""
    out = np.empty((3, ticks.size, ends.shape[2]))
    for u in range(3):
        for r in range(ticks.size):
            for k in range(ends.shape[2]):
                out[u, r, k] = ends[u, ticks[r], k]
    return out


@_compiled
def _cuts(a, b, pieces):  # pragma: no cover - compiled
    """The ticks that cut ``(a, b)`` into up to ``pieces`` parts (each once), as ``capsules._split_points``."""
    out = np.empty(pieces - 1, dtype=np.int64)
    count, last = 0, a
    for p in range(1, pieces):
        cut = a + ((b - a) * p) // pieces
        if a < cut < b and cut != last:
            out[count] = cut
            count += 1
        last = cut
    return out[:count]


@_compiled
def _cumulative(flat, lever_arms):  # pragma: no cover - compiled
    """Each joint's travel so far ``(N, n)`` and the capsules' travel bounds ``(N, K)`` (lever arms times it)."""
    n_ticks, n_joints = flat.shape
    joint_cum = np.empty((n_ticks, n_joints))
    for j in range(n_joints):
        joint_cum[0, j] = 0.0
    for t in range(1, n_ticks):
        for j in range(n_joints):
            joint_cum[t, j] = joint_cum[t - 1, j] + abs(flat[t, j] - flat[t - 1, j])
    cum = np.empty((n_ticks, lever_arms.shape[1]))
    for t in range(n_ticks):
        for k in range(lever_arms.shape[1]):
            cum[t, k] = _travel(joint_cum, lever_arms, 0, t, k)
    return joint_cum, cum


@_compiled
def _first_ticks(n_ticks, stride):  # pragma: no cover - compiled
    """Every ``stride``-th tick and the last."""
    count = (n_ticks - 1) // stride + 1
    extra = (count - 1) * stride != n_ticks - 1
    todo = np.empty(count + extra, dtype=np.int64)
    for r in range(count):
        todo[r] = r * stride
    if extra:
        todo[count] = n_ticks - 1
    return todo


@_compiled
def _evaluate_pairs(
    oa, ob, todo, first_round, left, right, wanted, pairs, pair_reach, radius, joint_cum, pair_lever, values
):  # pragma: no cover
    """Self-pair values at the ticks ``todo``: the first round every pair (exact below 0.1 m by the midpoints'
    bound), later the ``wanted`` ones exactly and the others the travel bound from both ends of their interval."""
    for r in range(todo.size):
        t = todo[r]
        for p in range(pairs.shape[0]):
            i, j = pairs[p, 0], pairs[p, 1]
            if first_round:
                gap = 0.0
                for c in range(3):
                    g = 0.5 * (oa[c, r, i] + ob[c, r, i]) - 0.5 * (oa[c, r, j] + ob[c, r, j])
                    gap += g * g
                value = math.sqrt(gap) - pair_reach[p]
                values[t, p] = _pair_exact(oa, ob, r, i, j, radius) if value <= 0.1 else value
            elif wanted[r, p]:
                values[t, p] = _pair_exact(oa, ob, r, i, j, radius)
            else:  # a lower bound, above zero
                lo, hi = left[r], right[r]
                values[t, p] = max(
                    values[lo, p] - _travel(joint_cum, pair_lever, lo, t, p),
                    values[hi, p] - _travel(joint_cum, pair_lever, t, hi, p),
                )


@_compiled
def _store(values, todo, outer, best):  # pragma: no cover - compiled
    """``outer[todo] = values`` and each obstacle's smallest value so far in ``best``."""
    for r in range(todo.size):
        for k in range(values.shape[1]):
            for o in range(values.shape[2]):
                outer[todo[r], k, o] = values[r, k, o]
                best[o] = min(best[o], values[r, k, o])


@_compiled
def _store_floor(oa, ob, todo, radius, floor):  # pragma: no cover - compiled
    for r in range(todo.size):
        for k in range(radius.shape[0]):
            floor[todo[r], k] = min(oa[2, r, k], ob[2, r, k]) - radius[k]


@_compiled
def _contact_at(todo, outer, floor, caps, pair_values) -> bool:  # pragma: no cover - compiled
    """Does any tick of ``todo`` touch an obstacle, the floor or a self pair?"""
    hit = False
    for t in todo:
        hit |= _touching(outer, floor, caps, t)
        for p in range(pair_values.shape[1]):
            hit |= pair_values[t, p] <= 0.0
    return hit


@_compiled
def _interval_need(a, b, early, outer, floor, cum, caps, best, floor_best, near, tol) -> bool:  # pragma: no cover
    """Must the interval (a, b) be refined for an obstacle's minimum, the deepest floor contact or a first contact?"""
    need = False
    for o in range(outer.shape[2]):
        bound = np.inf
        for k in range(outer.shape[1]):
            bound = min(bound, (outer[a, k, o] + outer[b, k, o] - (cum[b, k] - cum[a, k])) / 2.0)
        need |= bound < min(best[o], near) - tol  # each obstacle's minimum, to tol
        need |= early and bound <= 0.0
    for c in range(caps.shape[0]):
        k = caps[c]
        bound = (floor[a, k] + floor[b, k] - (cum[b, k] - cum[a, k])) / 2.0
        need |= bound < min(floor_best[c], 0.0) - tol  # the deepest floor contact
        need |= early and bound <= 0.0
    return need


@_compiled
def _next_round(
    evaluated, outer, floor, cum, caps, best, near, tol, pair_values, joint_cum, pair_lever, pieces
):  # pragma: no cover
    """The ticks of the next round, with per tick its interval (left, right) and the self pairs wanted exactly."""
    n_ticks, p_count = outer.shape[0], pair_values.shape[1]
    index = _indices(evaluated)
    first = n_ticks  # contacts matter up to the first one: every tick before it that may touch is looked at
    for t in index:
        if _touching(outer, floor, caps, t):
            first = t
            break
    floor_best = np.empty(caps.shape[0])
    for c in range(caps.shape[0]):
        floor_best[c] = np.inf
        for t in index:
            floor_best[c] = min(floor_best[c], floor[t, caps[c]])
    room = max(index.size - 1, 0) * (pieces - 1)
    todo = np.empty(room, dtype=np.int64)
    left = np.empty(room, dtype=np.int64)
    right = np.empty(room, dtype=np.int64)
    wanted = np.empty((room, p_count), dtype=np.bool_)
    row = np.empty(p_count, dtype=np.bool_)
    count = 0
    for r in range(index.size - 1):
        a, b = index[r], index[r + 1]
        if b - a <= 1:
            continue
        early = a < first
        need = _interval_need(a, b, early, outer, floor, cum, caps, best, floor_best, near, tol)
        for p in range(p_count):
            row[p] = early and pair_values[a, p] + pair_values[b, p] - _travel(joint_cum, pair_lever, a, b, p) <= 0.0
            need |= row[p]
        if need:
            for cut in _cuts(a, b, pieces):
                todo[count], left[count], right[count] = cut, a, b
                for p in range(p_count):
                    wanted[count, p] = row[p]
                count += 1
    return todo[:count], left[:count], right[:count], wanted[:count]


@_compiled
def _bounds(evaluated, outer, cum, best, stopped):  # pragma: no cover - compiled
    """Each obstacle's lower bound over the whole path (-inf when ``stopped``) and the tick of its smallest value."""
    m = outer.shape[2]
    index = _indices(evaluated)
    lower = np.empty(m)
    best_tick = np.empty(m, dtype=np.int64)
    for o in range(m):
        lower[o] = -np.inf if stopped else best[o]
        best_tick[o] = 0
        smallest = np.inf
        for t in index:
            for k in range(outer.shape[1]):
                if outer[t, k, o] < smallest:
                    smallest, best_tick[o] = outer[t, k, o], t
    if not stopped:
        for r in range(index.size - 1):
            a, b = index[r], index[r + 1]
            if b - a <= 1:
                continue
            for o in range(m):
                for k in range(outer.shape[1]):
                    lower[o] = min(lower[o], (outer[a, k, o] + outer[b, k, o] - (cum[b, k] - cum[a, k])) / 2.0)
    return lower, best_tick


@_compiled
def path_check(  # pragma: no cover - compiled
    flat,
    ends_a,
    ends_b,
    has_ends,
    slots,
    turns,
    child,
    parent,
    index_of_step,
    fixed,
    capsule_frame,
    local,
    radius,
    is_box,
    centers,
    sizes,
    rotations,
    caps,
    pairs,
    pair_lever,
    pair_reach,
    lever_arms,
    near,
    tol,
    stride,
    stop,
    stop_below,
    use_stop_below,
    pieces,
):
    """:meth:`~.capsules.ArmCapsules.path_check`, compiled: the same rounds, cuts and bounds, tick by tick.

    Returns ``(evaluated, outer, floor, pair_values, best, lower, best_tick, stopped)``.
    """
    n_ticks = flat.shape[0]
    k_count, m, p_count = radius.shape[0], centers.shape[0], pairs.shape[0]
    joint_cum, cum = _cumulative(flat, lever_arms)
    outer = np.empty((n_ticks, k_count, m))  # read only where evaluated
    floor = np.empty((n_ticks, k_count))
    pair_values = np.empty((n_ticks, p_count))
    evaluated = np.empty(n_ticks, dtype=np.bool_)
    for t in range(n_ticks):
        evaluated[t] = False
    limit = np.empty(m)
    best = np.empty(m)
    for o in range(m):
        limit[o], best[o] = near, np.inf
    stopped = False
    first_round = True
    todo = _first_ticks(n_ticks, stride)
    left = np.empty(0, dtype=np.int64)
    right = np.empty(0, dtype=np.int64)
    wanted = np.empty((0, p_count), dtype=np.bool_)
    while todo.size:
        if has_ends:
            oa, ob = _gather(ends_a, todo), _gather(ends_b, todo)
        else:
            points = world_points(
                _gather_rows(flat, todo), slots, turns, child, parent, index_of_step, fixed, capsule_frame, local
            )
            oa, ob = points[0], points[1]
        if m:
            values = clearance(oa, ob, radius, is_box, centers, sizes, rotations, limit, True, 0.0, False)
            _store(values, todo, outer, best)
        _store_floor(oa, ob, todo, radius, floor)
        _evaluate_pairs(
            oa,
            ob,
            todo,
            first_round,
            left,
            right,
            wanted,
            pairs,
            pair_reach,
            radius,
            joint_cum,
            pair_lever,
            pair_values,
        )
        for t in todo:
            evaluated[t] = True
        first_round = False
        if (use_stop_below and _below(best, stop_below)) or (
            stop and _contact_at(todo, outer, floor, caps, pair_values)
        ):
            stopped = True
            break
        todo, left, right, wanted = _next_round(
            evaluated, outer, floor, cum, caps, best, near, tol, pair_values, joint_cum, pair_lever, pieces
        )
    lower, best_tick = _bounds(evaluated, outer, cum, best, stopped)
    return evaluated, outer, floor, pair_values, best, lower, best_tick, stopped
