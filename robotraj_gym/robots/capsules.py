"""Capsule models of the URDF arms' links: batched kinematics and clearance, without PyBullet.

PyBullet answers "how far is the arm from this obstacle" for one pose at a
time, against the links' collision meshes. This module answers it for many
poses at once (numpy, its inner loops compiled in :mod:`._kernels`), against **capsules** (a segment swept by a ball)
fitted once to those meshes:

* :class:`ArmCapsules` is built from a :class:`~robotraj_gym.robots.UrdfArm`
  (:func:`arm_capsules` caches one per URDF). Its forward kinematics is its
  own, from the URDF's joint origins and axes, batched over configurations.
* Each convex piece of a link's collision geometry gets two capsules on one
  axis: an **outer** one that contains the piece as PyBullet collides it,
  and an **inner** one that the piece contains. The signed distance of a
  body only shrinks as the body grows (its distance falls, its penetration
  depth rises), so for every obstacle::

      clearance(outer capsules) <= PyBullet's clearance <= clearance(inner capsules)

  The lower bound never misses a collision; the upper bound proves one.
* :func:`capsule_clearance` gives the signed clearance of capsules against
  spheres and oriented boxes, exactly (no iteration), for N configurations
  x K capsules x M obstacles; :meth:`ArmCapsules.clearance`,
  :meth:`~ArmCapsules.touches`, :meth:`~ArmCapsules.floor_clearance` and
  :meth:`~ArmCapsules.self_clearance` apply it to the arm at configurations.
* :meth:`ArmCapsules.straight_move` bounds the clearance over the whole
  straight joint-space move from ``q_start`` to ``q_goal`` (to obstacles,
  the floor and between the arm's own links), sampling it densely enough
  that the sampled minimum is within ``max_error`` of the continuous one
  (below); :meth:`~ArmCapsules.path_clearance` does the same for a given
  sampled path.

What PyBullet collides
----------------------
A link's mesh is collided as the convex hull of its vertices (an OBJ file
with several ``o``/``g`` groups, as the xArm6's V-HACD meshes, as one hull
per group), grown by Bullet's collision margin :data:`BULLET_MARGIN`.
The vertices are read back from PyBullet (``getMeshData``, the hull it
really uses), so the capsules follow the simulator, not the mesh files.
Spheres are collided exactly. Bullet rounds a box's edges and corners by
the same margin, which makes its box smaller than the sharp one used here
(up to (sqrt 3 - 1) x 1 mm = 0.73 mm more clearance at a corner): on the
conservative side for the outer capsules, inside the tests' tolerance for
the inner ones.

Sampling a move
---------------
A point of capsule k's segment lies within ``rho_jk`` (:attr:`ArmCapsules.lever_arms`)
of joint j's axis in every pose: the joint offsets down the chain from j to
the capsule's link plus the segment's farther end. Turning joint j by
``dq_j`` moves it at most ``|dq_j| rho_jk``, so along the straight move
q(s) = q_start + s (q_goal - q_start), s in [0, 1], every point of the
capsule moves at most ``travel_k = sum_j |q_goal_j - q_start_j| rho_jk``
per unit of s, and a signed distance (1-Lipschitz in the Hausdorff distance
of convex bodies, penetration included) changes at most that fast. Between
samples s_i and s_i+1 with clearances f_i and f_i+1 the clearance therefore
stays above ``(f_i + f_i+1 - travel_k (s_i+1 - s_i)) / 2``. With evenly
spaced samples, ``travel_k / (2 (n - 1))`` bounds how much the sampled
minimum can overstate the true one: :meth:`straight_move` starts from such
a grid (``coarse_error`` apart) and cuts every interval whose bound is more
than ``max_error`` below the smallest sample, until none is, so::

    lower <= true minimum <= clearance <= lower + max_error

For a pair of the arm's own capsules only the joints that move one of them
and not the other count (the others move both rigidly).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, cKDTree
from scipy.spatial.transform import Rotation

from ..validation import InvalidArgumentError, choice, finite, in_range, positive, positive_array, stack_of, vector
from . import _kernels

if TYPE_CHECKING:
    from .urdf_arm import UrdfArm

__all__ = [
    "BULLET_MARGIN",
    "MAX_ERROR",
    "SAFETY",
    "ArmCapsules",
    "MoveClearance",
    "ObstacleLike",
    "Obstacles",
    "PathCheck",
    "TickBounds",
    "arm_capsules",
    "capsule_clearance",
    "segment_box_distance",
    "segment_distance",
]

#: Bullet's collision margin around the convex hulls of mesh links (m),
#: measured: a probe 10 mm off a hull vertex reads 10 - 1 mm.
BULLET_MARGIN = 0.001
#: Outer capsules are grown by this much more (m): PyBullet reports link
#: poses and hull vertices in single precision, and its penetration depth
#: (EPA) to about a tenth of a millimetre.
SAFETY = 0.0005
#: Default bound (m) on how much a sampled straight move can overstate the minimum clearance.
MAX_ERROR = 0.002

_F = NDArray[np.float64]
#: Each interval :meth:`ArmCapsules.path_check` refines is cut into this many parts a round.
_PIECES = 4
_NO_LIMIT = np.zeros(0)
_NO_ENDS = np.zeros((3, 0, 0))


# --------------------------------------------------------------- obstacles
class ObstacleLike(Protocol):
    """What :meth:`Obstacles.from_shapes` reads: the envs' ``Obstacle`` has it.

    ``kind`` ``"sphere"`` (``size = (radius,)``) or ``"box"`` (``size`` = half
    extents); an optional ``orientation`` quaternion (x, y, z, w) turns a box.
    """

    @property
    def kind(self) -> str: ...

    @property
    def position(self) -> Sequence[float]: ...

    @property
    def size(self) -> Sequence[float]: ...


@dataclass(frozen=True)
class Obstacles:
    """Spheres and oriented boxes, in slot order (what the clearance is reported per).

    ``is_box (M,)``, ``centers (M, 3)`` (m, world), ``sizes (M, 3)`` (a
    sphere's radius in every column, a box's half extents), ``rotations
    (M, 3, 3)`` (box frame to world; identity for spheres).
    """

    is_box: NDArray[np.bool_]
    centers: _F
    sizes: _F
    rotations: _F

    @classmethod
    def from_shapes(cls, shapes: Iterable[ObstacleLike]) -> Obstacles:
        """From objects with ``kind``, ``position`` and ``size`` (and maybe ``orientation``)."""
        is_box, centers, sizes, rotations = [], [], [], []
        for i, shape in enumerate(shapes):
            kind = choice(f"obstacles[{i}].kind", shape.kind, ("sphere", "box"))
            centers.append(vector(f"obstacles[{i}].position", shape.position, 3))
            if kind == "sphere":
                sizes.append(np.repeat(positive(f"obstacles[{i}].size[0]", np.ravel(shape.size)[0]), 3))
                rotations.append(np.eye(3))
            else:
                sizes.append(vector(f"obstacles[{i}].size", shape.size, 3, positive=True))
                quat = getattr(shape, "orientation", None)
                q = np.array([0.0, 0.0, 0.0, 1.0]) if quat is None else vector(f"obstacles[{i}].orientation", quat, 4)
                rotations.append(Rotation.from_quat(q).as_matrix())
            is_box.append(kind == "box")
        m = len(centers)
        return cls(
            np.array(is_box, dtype=bool),
            np.array(centers, dtype=float).reshape(m, 3),
            np.array(sizes, dtype=float).reshape(m, 3),
            np.array(rotations, dtype=float).reshape(m, 3, 3),
        )

    @classmethod
    def spheres(cls, centers: ArrayLike, radii: ArrayLike) -> Obstacles:
        """Spheres at ``centers (M, 3)`` with ``radii (M,)`` (m)."""
        c = stack_of("centers", centers, 3).reshape(-1, 3)
        r = positive_array("radii", radii).reshape(-1)
        if r.shape != (c.shape[0],):
            raise InvalidArgumentError(
                f"radii must hold one radius per centre ({c.shape[0]}), got {r.size}", argument="radii", asked=r.size
            )
        eye = np.tile(np.eye(3), (len(c), 1, 1))
        return cls(np.zeros(len(c), dtype=bool), c, np.repeat(r[:, None], 3, axis=1), eye)

    @classmethod
    def boxes(cls, centers: ArrayLike, half_extents: ArrayLike, rotations: ArrayLike | None = None) -> Obstacles:
        """Boxes at ``centers (M, 3)``, ``half_extents (M, 3)`` (m), turned by ``rotations (M, 3, 3)`` (box to world)."""
        c = stack_of("centers", centers, 3).reshape(-1, 3)
        h = positive_array("half_extents", stack_of("half_extents", half_extents, 3)).reshape(-1, 3)
        if h.shape != c.shape:
            raise InvalidArgumentError(
                f"half_extents must hold one triple per centre ({c.shape[0]}), got {h.shape[0]}",
                argument="half_extents",
                asked=h.shape[0],
            )
        rot = np.tile(np.eye(3), (len(c), 1, 1)) if rotations is None else finite("rotations", rotations)
        if rot.shape != (len(c), 3, 3):
            raise InvalidArgumentError(
                f"rotations must have shape ({len(c)}, 3, 3), got {rot.shape}", argument="rotations", asked=rot.shape
            )
        return cls(np.ones(len(c), dtype=bool), c, h, rot.astype(float))

    def __len__(self) -> int:
        return int(self.centers.shape[0])

    def subset(self, slots: ArrayLike) -> Obstacles:
        """The obstacles of ``slots`` (indices), in that order."""
        index = np.asarray(slots, dtype=np.intp)
        return Obstacles(self.is_box[index], self.centers[index], self.sizes[index], self.rotations[index])


# ------------------------------------------------------- distance kernels
# The kernels work on coordinate-first arrays, (3, ...): a dot product is then
# a sum over the first axis, which numpy does as two adds of whole slabs
# (a sum over a last axis of length 3 costs several times more).
def _dot(u: _F, v: _F) -> _F:
    out: _F = (u * v).sum(axis=0)
    return out


def _clamp(x: _F, low: float | _F, high: float | _F) -> _F:
    out: _F = np.minimum(np.maximum(x, low), high)
    return out


_CROSS_I, _CROSS_J = np.array([1, 0, 0]), np.array([2, 2, 1])  # u = d x e_k lies in the (i, j) plane of k


def _segment_box3(a: _F, b: _F, half: _F) -> _F:
    """:func:`segment_box_distance` on coordinate-first arrays ``(3, X)``."""
    d = b - a
    x = d.shape[1]
    safe = np.where(np.abs(d) < 1e-12, 1e-12, d)  # a coordinate that does not change never crosses a face
    ts = np.empty((8, x))
    ts[0], ts[1] = 0.0, 1.0
    ts[2:5] = (-half - a) / safe
    ts[5:8] = (half - a) / safe
    ts = _clamp(ts, 0.0, 1.0)
    ts.sort(axis=0)
    h = half[:, None, :]
    p = a[:, None, :] + ts[None] * d[:, None, :]  # (3, 8, X)
    slope = _dot(p - _clamp(p, -h, h), d[:, None, :])  # half the derivative of the squared distance: nondecreasing
    # the minimum: the first break where the slope is >= 0, or between it and the one before where it crosses zero
    k = np.minimum((slope < 0.0).sum(axis=0), 7)
    cols = np.arange(x)
    km = np.maximum(k - 1, 0)
    t_hi, t_lo, g_hi, g_lo = ts[k, cols], ts[km, cols], slope[k, cols], slope[km, cols]
    span = np.where(g_hi > g_lo, g_hi - g_lo, 1.0)
    t = np.where(g_lo < 0.0, t_lo - g_lo * (t_hi - t_lo) / span, t_hi)
    p2 = a + t * d
    excess = p2 - _clamp(p2, -half, half)
    distance: _F = np.sqrt(_dot(excess, excess))
    inside = np.flatnonzero(distance <= 1e-9)  # they meet (rounding leaves some 1e-17 apart)
    if inside.size == 0:
        return distance
    # separating axes for the segments that meet their box: the box's face normals and
    # u = d x e_k (k = 0, 1, 2), across which the segment projects to a point
    di, hi = d[:, inside], half[:, inside]
    c = a[:, inside] + 0.5 * di
    ad = np.abs(di)
    faces = (np.abs(c) - 0.5 * ad - hi).max(axis=0)
    i, j = _CROSS_I, _CROSS_J
    norm = np.sqrt(di[i] ** 2 + di[j] ** 2)  # (3, X_in)
    ok = norm > 1e-12 * np.sqrt(_dot(di, di))
    gap = (np.abs(c[i] * di[j] - c[j] * di[i]) - hi[i] * ad[j] - hi[j] * ad[i]) / np.where(ok, norm, 1.0)
    distance[inside] = np.maximum(faces, np.where(ok, gap, -np.inf).max(axis=0))
    return distance


def _segment_segment3(p1: _F, q1: _F, p2: _F, q2: _F) -> _F:
    """:func:`segment_distance` on coordinate-first arrays (broadcast)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, b = _dot(d1, r), _dot(d1, d2)
    tiny = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > tiny * np.maximum(a * e, tiny), (b * f - c * e) / denom, 0.0)
        s = np.where(e > tiny, s, np.where(a > tiny, -c / a, 0.0))  # the second segment a point
        s = _clamp(s, 0.0, 1.0)
        t = np.where(e > tiny, (b * s + f) / e, 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_clamped = _clamp(t, 0.0, 1.0)
        s = np.where(t != t_clamped, np.where(a > tiny, (b * t_clamped - c) / a, 0.0), s)
    s = _clamp(s, 0.0, 1.0)
    diff = (p1 + s * d1) - (p2 + t_clamped * d2)
    out: _F = np.sqrt(_dot(diff, diff))
    return out


def _first(x: ArrayLike) -> _F:
    """``(..., 3)`` -> coordinate-first ``(3, ...)``."""
    out: _F = np.moveaxis(np.asarray(x, dtype=float), -1, 0)
    return out


def segment_box_distance(a: ArrayLike, b: ArrayLike, half: ArrayLike) -> _F:
    """Signed distance between segments ``a``-``b`` and boxes ``[-half, half]`` (box frame), all (..., 3).

    Positive: the Euclidean distance, found exactly: the squared distance
    to the box along the segment is convex and piecewise quadratic in the
    segment parameter, with breaks where a coordinate crosses a face
    plane; its derivative is piecewise linear and nondecreasing, so the
    minimum is where it crosses zero (found between the sorted breaks) or
    at an end. Negative: minus the penetration depth (the shortest
    translation that separates them), exact by separating axes: the faces
    of the box swept along the segment have the box's normals and the
    cross products of the segment with the box's edges.
    """
    aa, bb, hh = np.broadcast_arrays(
        np.asarray(a, dtype=float), np.asarray(b, dtype=float), np.asarray(half, dtype=float)
    )
    shape = aa.shape[:-1]
    flat = [np.ascontiguousarray(v.reshape(-1, 3).T) for v in (aa, bb, hh)]
    return _segment_box3(flat[0], flat[1], flat[2]).reshape(shape)


def segment_distance(p1: ArrayLike, q1: ArrayLike, p2: ArrayLike, q2: ArrayLike) -> _F:
    """Distance between segments ``p1``-``q1`` and ``p2``-``q2`` (all broadcast over (..., 3)).

    The closest points of the two lines, clamped onto the segments in turn
    (Ericson, *Real-Time Collision Detection*, 5.1.9), parallel and
    point-like segments included.
    """
    return _segment_segment3(_first(p1), _first(q1), _first(p2), _first(q2))


def _kernel_array(x: ArrayLike, dtype: type = float) -> NDArray:  # type: ignore[type-arg]
    """``x`` as the compiled kernels take it: C-contiguous, writable, one dtype (each new array type compiles anew)."""
    out: NDArray = np.require(x, dtype, ("C", "W"))  # type: ignore[type-arg]
    return out


def _obstacle_arrays(obstacles: Obstacles) -> tuple[NDArray[np.bool_], _F, _F, _F]:
    """``is_box, centers, sizes, rotations`` as the compiled kernels take them (contiguous, one dtype each)."""
    c = _kernel_array
    return (
        c(obstacles.is_box, dtype=np.bool_),
        c(obstacles.centers, dtype=float),
        c(obstacles.sizes, dtype=float),
        c(obstacles.rotations, dtype=float),
    )


def _clearance3(
    a: _F, b: _F, radius: _F, obstacles: Obstacles, limit: _F | None = None, *, fill: float | None = None
) -> _F:
    """Coordinate-first segment ends ``(3, N, K)``, radii ``(K,)``: signed clearance ``(N, K, M)``.

    Every pair is exact (:func:`segment_box_distance` for boxes, the
    closest point of the segment for spheres), except with ``limit (M,)``:
    then a box pair whose cheap lower bound (separating axes along the
    box's own faces) exceeds ``limit`` keeps that bound instead (it cannot
    be the minimum), or ``fill`` when given. Compiled (:mod:`._kernels`).
    """
    lead = a.shape[1:]
    shape3 = (3, -1, lead[-1]) if lead else (3, 1, 1)
    c = _kernel_array
    out: _F = _kernels.clearance(
        c(a, dtype=float).reshape(shape3),
        c(b, dtype=float).reshape(shape3),
        c(np.broadcast_to(radius, lead[-1:] or (1,)), dtype=float),
        *_obstacle_arrays(obstacles),
        _NO_LIMIT if limit is None else c(np.broadcast_to(limit, (len(obstacles),)), dtype=float),
        limit is not None,
        0.0 if fill is None else float(fill),
        fill is not None,
    )
    return out.reshape(*lead, len(obstacles))


def capsule_clearance(a: ArrayLike, b: ArrayLike, radius: ArrayLike, obstacles: Obstacles) -> _F:
    """Signed clearance (m) of capsules ``a``-``b`` (``(..., K, 3)``, radii ``(K,)``) to each obstacle.

    Returns ``(..., K, M)``: the distance between the capsule and the
    obstacle where they are apart, minus the penetration depth where they
    overlap, both exact.
    """
    aa = _first(a)
    lead = aa.shape[1:]
    flat_a = aa.reshape(3, -1, lead[-1]) if aa.ndim > 1 else aa
    flat_b = _first(b).reshape(flat_a.shape)
    out = _clearance3(flat_a, flat_b, np.asarray(radius, dtype=float), obstacles)
    return out.reshape(*lead, len(obstacles))


# ---------------------------------------------------------------- results
@dataclass(frozen=True)
class MoveClearance:
    """The straight joint-space move from ``q_start`` to ``q_goal`` against obstacles (and the floor).

    Per obstacle slot ``(M,)``, all in m:

    * ``clearance``: the smallest clearance of the outer capsules over the
      sampled poses (reached at ``s_min``, 0 start to 1 goal, by a capsule
      on link ``link_min``);
    * ``lower``: no pose of the whole move, sampled or not, comes closer
      to the obstacle than this, neither with the capsules nor with
      PyBullet's meshes: ``clearance - max_error <= lower <= clearance``;
    * ``upper``: the inner capsules' smallest sampled clearance: PyBullet's
      meshes come at least this close somewhere on the move (+inf, no
      claim, for an obstacle whose ``clearance`` is above the ``band`` of
      :meth:`ArmCapsules.straight_move`).

    So ``lower <= PyBullet's minimum clearance <= upper``. ``floor_lower
    (K,)`` bounds each capsule's height above the floor z = 0 over the
    move the same way (``capsule_links`` names their links), and
    ``self_lower (P,)`` the clearance between the capsules of each pair of
    :attr:`ArmCapsules.self_pairs`. ``n_samples`` poses were evaluated;
    ``max_error`` is the refinement's tolerance (NaN for a given path).
    """

    clearance: _F
    lower: _F
    upper: _F
    s_min: _F
    link_min: tuple[str, ...]
    floor_lower: _F
    self_lower: _F
    capsule_links: tuple[str, ...]
    max_error: float
    n_samples: int

    @property
    def may_collide(self) -> bool:
        """Some obstacle may be touched: the lower bound reaches zero (never a missed collision)."""
        return bool((self.lower <= 0.0).any())

    @property
    def must_collide(self) -> bool:
        """Some obstacle is surely penetrated: the inner capsules overlap it."""
        return bool((self.upper < 0.0).any())


@dataclass(frozen=True)
class TickBounds:
    """Bounds on PyBullet's signed distances at every tick of a sampled path (:meth:`ArmCapsules.path_bounds`).

    ``N`` ticks, ``K`` capsules, ``M`` obstacles, ``P`` self pairs; all in m.

    * ``outer (N, M)``: a lower bound of PyBullet's clearance at every tick:
      the outer capsules' exact clearance at the ``evaluated`` ticks, a
      travel bound from the nearest evaluated ticks elsewhere;
      ``outer_capsule (N, M)`` is the capsule of the minimum (-1 where not
      evaluated).
    * ``inner (N, M)``: an upper bound of PyBullet's clearance (the inner
      capsules) at the evaluated ticks where ``outer`` is below
      ``inner_below`` (+inf, no claim, elsewhere); ``inner_capsule`` its
      capsule.
    * ``floor (N, K)``: a lower bound of each outer capsule's height above
      the floor; ``floor_inner (N, K)``: the inner capsule's height at the
      evaluated ticks (+inf elsewhere).
    * ``self_lower (N, P)``: a lower bound of the clearance of each pair of
      :attr:`ArmCapsules.self_pairs`.

    Every tick that is not evaluated has ``outer`` at least ``min(best,
    near)`` for every obstacle (``best`` the smallest evaluated value of
    that obstacle), and ``floor`` and ``self_lower`` above zero, so the
    minimum over the evaluated ticks is the outer capsules' minimum over
    the whole path whenever it is below ``near``.
    """

    outer: _F
    outer_capsule: NDArray[np.intp]
    inner: _F
    inner_capsule: NDArray[np.intp]
    floor: _F
    floor_inner: _F
    self_lower: _F
    evaluated: NDArray[np.bool_]


@dataclass(frozen=True)
class PathCheck:
    """The outer capsules along the ticks of a sampled path, refined where it matters (:meth:`ArmCapsules.path_check`).

    ``E`` evaluated ticks, ``K`` capsules, ``M`` obstacles, ``P`` self pairs;
    all in m. ``ticks (E,)`` are the evaluated ticks (sorted), ``outer
    (E, K, M)``, ``floor (E, K)`` and ``pairs (E, P)`` the outer capsules'
    clearance to each obstacle, height above the floor and self-pair
    clearance there (lower bounds; obstacles exact below ``near``, a self
    pair exact wherever its travel bound let it reach zero, else that
    bound, above zero). Every tick where
    an outer capsule touches an obstacle, the floor (capsules of
    ``floor_caps``) or another capsule of a self pair is evaluated, so its
    contacts up to the first obstacle or floor contact are all in these
    arrays (unless ``stopped``); after it, only each obstacle's minimum and
    the deepest floor contact are refined.

    ``lower (M,)`` bounds each obstacle's outer clearance at every tick of
    the path from below; ``best (M,)`` is the smallest evaluated one (at
    tick ``best_tick``): ``lower <= outer minimum <= best``, and ``best -
    lower <= tol`` wherever ``best`` is below ``near``. ``stopped``: the
    check ended early at a contact (``stop``) or below ``stop_below``.
    """

    n_ticks: int
    ticks: NDArray[np.intp]
    outer: _F
    floor: _F
    pairs: _F
    lower: _F
    best: _F
    best_tick: NDArray[np.intp]
    stopped: bool

    def contact_ticks(
        self, floor_caps: NDArray[np.intp]
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
        """Per evaluated tick ``(E,)``: an obstacle, the floor (``floor_caps``) or a self pair within the outer capsules."""
        obstacle: NDArray[np.bool_] = np.asarray((self.outer <= 0.0).any(axis=(1, 2)), dtype=bool)
        floor: NDArray[np.bool_] = np.asarray((self.floor[:, floor_caps] <= 0.0).any(axis=1), dtype=bool)
        pair: NDArray[np.bool_] = np.asarray((self.pairs <= 0.0).any(axis=1), dtype=bool)
        return obstacle, floor, pair


def _propagated(index: NDArray[np.intp], values: _F, cum: _F) -> _F:
    """Lower bounds at every tick from exact ``values`` at the sorted ticks ``index`` (first and last included).

    ``cum (N, ...)``: the cumulative travel bound of each column; a value can
    fall by at most the travel between two ticks, from either side.
    """
    ticks = np.arange(cum.shape[0])
    nxt = np.searchsorted(index, ticks)
    prv = np.searchsorted(index, ticks, side="right") - 1
    c = cum.reshape(cum.shape + (1,) * (values.ndim - cum.ndim))
    out: _F = np.maximum(values[prv] - (c - c[index[prv]]), values[nxt] - (c[index[nxt]] - c))
    return out


# ----------------------------------------------------------------- fitting
def _capsules_for_axes(points: _F, centers: _F, axes: _F, spread: float, n_radii: int) -> tuple[_F, _F, _F, _F]:
    """For each axis line ``(A,)``, the smallest-volume capsule around ``points`` among ``n_radii`` radii.

    A point at axial position t and distance rho from the axis is covered by
    the segment [ta, tb] with radius r when ta <= t + w and tb >= t - w,
    w = sqrt(r^2 - rho^2): so ta = min(t + w), tb = max(t - w) (a sphere
    when they cross). Radii run from the largest rho to it plus ``spread``.
    Returns the volume, radius, ta and tb of each axis's best capsule.
    """
    rel = points[None, :, :] - centers[:, None, :]  # (A, P, 3)
    t = np.einsum("apk,ak->ap", rel, axes)
    rho2 = np.maximum(np.einsum("apk,apk->ap", rel, rel) - t * t, 0.0)
    radii = np.sqrt(rho2.max(axis=1))[:, None] + np.linspace(0.0, spread, n_radii)[None, :]  # (A, R)
    w = np.sqrt(np.maximum(radii[:, :, None] ** 2 - rho2[:, None, :], 0.0))  # (A, R, P)
    ta = (t[:, None, :] + w).min(axis=2)
    tb = (t[:, None, :] - w).max(axis=2)
    volume = np.pi * radii**2 * np.maximum(tb - ta, 0.0) + 4.0 / 3.0 * np.pi * radii**3
    k = volume.argmin(axis=1)
    rows = np.arange(len(axes))
    ta_k, tb_k = ta[rows, k], tb[rows, k]
    sphere = tb_k < ta_k  # no segment needed: any point between them is the centre
    mid = 0.5 * (ta_k + tb_k)
    return volume[rows, k], radii[rows, k], np.where(sphere, mid, ta_k), np.where(sphere, mid, tb_k)


def _smallest_capsule(points: _F) -> tuple[_F, _F, float]:
    """A capsule of (nearly) least volume containing ``points``.

    The axis starts as the principal axis and is refined by a few rounds
    of random search (direction and offset, shrinking steps, fixed seed)
    against a subsample of the hull's corners; the final capsule is then
    fitted around *all* of them, so it contains every point whatever the
    search found.
    """
    points = points[ConvexHull(points).vertices]  # only the hull's corners can be the farthest
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    u0, e1, e2 = vt[0], vt[1], vt[2]
    extent = float(np.ptp(points @ u0))
    step = max(1, len(points) // 64)
    sample = points[np.argsort(np.linalg.norm(points - centroid, axis=1))[::-1]][::step]
    rng = np.random.default_rng(0)

    def axes_of(x: _F) -> tuple[_F, _F]:
        u = u0 + x[:, :1] * e1 + x[:, 1:2] * e2
        return centroid + x[:, 2:3] * e1 + x[:, 3:4] * e2, u / np.linalg.norm(u, axis=1, keepdims=True)

    best = np.zeros(4)
    scale = np.array([0.3, 0.3, 0.1 * extent, 0.1 * extent])
    for _ in range(5):
        x = np.vstack([best, best + rng.normal(size=(160, 4)) * scale])
        centers, axes = axes_of(x)
        volume, _, _, _ = _capsules_for_axes(sample, centers, axes, 0.5 * extent, 24)
        best = x[int(volume.argmin())]
        scale *= 0.4
    centers, axes = axes_of(best[None, :])
    _, radius, ta, tb = _capsules_for_axes(points, centers, axes, 0.5 * extent, 400)
    c, u = centers[0], axes[0]
    return c + ta[0] * u, c + tb[0] * u, float(radius[0])


def _inner_capsule(points: _F, a: _F, b: _F) -> tuple[_F, _F, float]:
    """The largest capsule on the segment ``a``-``b`` (shortened at either end) inside the hull of ``points``.

    A capsule is the hull of its two end balls, so it lies inside a convex
    hull exactly when both balls do: when both centres are at least the
    radius deep behind every facet plane.
    """
    hull = ConvexHull(points)
    normals, offsets = hull.equations[:, :3], hull.equations[:, 3]
    grid = np.linspace(0.0, 0.5, 26)
    ends_a = a + grid[:, None] * (b - a)
    ends_b = b - grid[:, None] * (b - a)
    depth_a = -(ends_a @ normals.T + offsets).max(axis=1)
    depth_b = -(ends_b @ normals.T + offsets).max(axis=1)
    radius = np.minimum(depth_a[:, None], depth_b[None, :])
    length = np.linalg.norm(b - a) * np.maximum(1.0 - grid[:, None] - grid[None, :], 0.0)
    volume = np.where(radius > 0.0, np.pi * np.maximum(radius, 0.0) ** 2 * length + 4.0 / 3.0 * radius**3, -1.0)
    i, j = np.unravel_index(int(volume.argmax()), volume.shape)
    if volume[i, j] < 0.0:  # no end ball fits (a degenerate hull): the deepest vertex-free point, radius 0
        mid = points.mean(axis=0)
        return mid, mid, 0.0
    return ends_a[i], ends_b[j], float(radius[i, j])


def _obj_groups(path: Path) -> list[_F]:
    """The vertices of each ``o``/``g`` group of an OBJ file (one group when it has none or one)."""
    groups: list[list[list[float]]] = [[]]
    for line in path.read_text(errors="replace").splitlines():
        if line.startswith(("o ", "g ")) and groups[-1]:
            groups.append([])
        elif line.startswith("v "):
            groups[-1].append([float(v) for v in line.split()[1:4]])
    return [np.array(g, dtype=float) for g in groups if g]


# ------------------------------------------------------------------- model
@dataclass(frozen=True)
class _Joint:
    link: int  # PyBullet link index of the child (0..L-1); its parent's index is parent (-1: base)
    parent: int
    rotation: _F  # 3 x 3: joint origin in the parent link frame
    translation: _F  # 3
    axis: _F  # unit, in the joint (child link) frame
    kind: str  # "revolute" / "continuous", "prismatic" or "fixed"
    slot: int  # index into q, or -1 (held or fixed)
    held: float  # position of a held movable joint (Panda's fingers)


def _rpy(text: str | None) -> _F:
    values = [0.0, 0.0, 0.0] if text is None else [float(v) for v in text.split()]
    out: _F = Rotation.from_euler("xyz", values).as_matrix()  # URDF: fixed axes roll, pitch, yaw
    return out


def _xyz(text: str | None, default: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> _F:
    return np.array(default if text is None else [float(v) for v in text.split()], dtype=float)


class ArmCapsules:
    """Capsules around every link of a URDF arm, and batched kinematics to place them.

    Attributes
    ----------
    arm_name : str
    n_joints : int
    link_names : tuple of str
        Every link in PyBullet's order, base first (``link_names[i + 1]`` is
        PyBullet link ``i``).
    capsule_links : tuple of str
        The link each capsule rides on (``K`` capsules).
    outer_a, outer_b, inner_a, inner_b : (K, 3)
        Segment ends in their link's URDF frame (m).
    outer_radius, inner_radius : (K,)
        Radii (m); the outer ones include :data:`BULLET_MARGIN` and
        :data:`SAFETY`, the inner ones the margin.
    lever_arms : (n, K)
        ``rho_jk``: how far any point of capsule k's segment can be from
        joint j's axis (0 when joint j does not move it), in every pose.
    moving : (K,) bool
        Capsules some controlled joint moves (not the base's).
    self_pairs : (P, 2) int
        Capsule pairs checked against each other: on links more than one
        movable joint apart (as the simulator filters link pairs) and apart
        at ``home``. ``self_pairs_dropped`` are the pairs that joint rule
        keeps but whose capsules already overlap at ``home`` (the meshes may
        not: PyBullet checks those, the capsules cannot).
    floor_at_home : (K,)
        Each capsule's height above the floor at ``home`` (a fixed base's
        capsules reach into it).
    """

    def __init__(self, arm: UrdfArm) -> None:
        self.arm_name = arm.name
        self.n_joints = arm.n_joints
        client, body = arm._bullet, arm._body
        self._joints, self.link_names = self._read_chain(arm)
        outer: list[tuple[int, _F, _F, float]] = []
        inner: list[tuple[_F, _F, float]] = []
        for link in range(-1, len(self._joints)):
            for piece in self._pieces(client, body, link):
                a, b, r = _smallest_capsule(piece)
                outer.append((link, a, b, r + BULLET_MARGIN + SAFETY))
                inner.append(_inner_capsule(piece, a, b))
        self._capsule_link = np.array([o[0] for o in outer], dtype=np.intp)
        self.capsule_links = tuple(self.link_names[i + 1] for i in self._capsule_link)
        self.outer_a = np.array([o[1] for o in outer])
        self.outer_b = np.array([o[2] for o in outer])
        self.outer_radius = np.array([o[3] for o in outer])
        self.inner_a = np.array([i[0] for i in inner])
        self.inner_b = np.array([i[1] for i in inner])
        self.inner_radius = np.array([i[2] for i in inner]) + BULLET_MARGIN
        self.lever_arms = self._lever_arms()
        self.moving = self.lever_arms.any(axis=0)
        # (K, 3, 4): a capsule's segment ends as the columns of one matrix, outer then inner
        self._local4 = np.stack([self.outer_a, self.outer_b, self.inner_a, self.inner_b], axis=-1)
        self._prepare_kinematics()
        self.home = np.array(arm.home, dtype=float)
        self.self_pairs, self.self_pairs_dropped = self._find_self_pairs()
        # a pair's distance changes only with the joints that move one of its capsules and not the other
        i, j = self.self_pairs[:, 0], self.self_pairs[:, 1]
        alone = (self.lever_arms[:, i] > 0) != (self.lever_arms[:, j] > 0)  # (n, P)
        self._pair_lever = np.where(alone, self.lever_arms[:, i] + self.lever_arms[:, j], 0.0)
        half_length = 0.5 * np.linalg.norm(self.outer_b - self.outer_a, axis=1)
        self._pair_reach = half_length[i] + half_length[j] + self.outer_radius[i] + self.outer_radius[j]
        self.floor_at_home = self.floor_clearance(self.home)
        for arr in (self.outer_a, self.outer_b, self.outer_radius, self.inner_a, self.inner_b, self.inner_radius):
            arr.setflags(write=False)

    def __repr__(self) -> str:
        return f"ArmCapsules({self.arm_name!r}, {len(self.capsule_links)} capsules on {len(set(self.capsule_links))} links)"

    @property
    def n_capsules(self) -> int:
        return len(self.capsule_links)

    # ---------------------------------------------------------- reading
    @staticmethod
    def _read_chain(arm: UrdfArm) -> tuple[list[_Joint], tuple[str, ...]]:
        """The joints from the URDF file (origins, axes), indexed as PyBullet indexes their child links."""
        client, body = arm._bullet, arm._body
        infos = [client.getJointInfo(body, j) for j in range(client.getNumJoints(body))]
        # the robot's own joints (a transmission names joints too)
        xml = {j.get("name"): j for j in ET.parse(arm.urdf_path).getroot().findall("joint")}
        slots = {index: k for k, index in enumerate(arm.joint_indices)}
        joints = []
        for info in infos:
            index, name = int(info[0]), info[1].decode()
            element = xml[name]
            origin = element.find("origin")
            axis_el = element.find("axis")
            axis = _xyz(None if axis_el is None else axis_el.get("xyz"), (1.0, 0.0, 0.0))
            kind = str(element.get("type"))
            norm = float(np.linalg.norm(axis))
            joints.append(
                _Joint(
                    link=index,
                    parent=int(info[16]),
                    rotation=_rpy(None if origin is None else origin.get("rpy")),
                    translation=_xyz(None if origin is None else origin.get("xyz")),
                    axis=axis / norm if norm > 0 else axis,
                    kind=kind,
                    slot=slots.get(index, -1),
                    held=float(arm.fixed_joints.get(index, 0.0)),
                )
            )
        names = (client.getBodyInfo(body)[0].decode(), *(info[12].decode() for info in infos))
        return joints, names

    @staticmethod
    def _pieces(client: object, body: int, link: int) -> list[_F]:
        """The convex pieces PyBullet collides for ``link``, as vertices in the link's URDF frame."""
        c = client
        shapes = c.getCollisionShapeData(body, link)  # type: ignore[attr-defined]
        if not shapes:
            return []
        count, vertices = c.getMeshData(body, link)  # type: ignore[attr-defined]
        if not count:
            raise NotImplementedError(
                f"link {link} has a collision shape that is no mesh ({shapes[0][2]}): not modelled"
            )
        points = np.array(vertices, dtype=float)  # in the link's inertial frame
        if link == -1:
            dynamics = c.getDynamicsInfo(body, -1)  # type: ignore[attr-defined]
            inertial_pos, inertial_orn = dynamics[3], dynamics[4]
        else:
            state = c.getLinkState(body, link)  # type: ignore[attr-defined]
            inertial_pos, inertial_orn = state[2], state[3]
        to_link = Rotation.from_quat(inertial_orn)
        pieces = [points]
        path = Path(shapes[0][4].decode())
        if len(shapes) == 1 and path.suffix.lower() == ".obj":
            groups = _obj_groups(path)
            if len(groups) > 1:
                # match PyBullet's vertices to the file's groups (same points, another order)
                scale, pos, orn = np.array(shapes[0][3]), np.array(shapes[0][5]), Rotation.from_quat(shapes[0][6])
                owner = np.concatenate([np.full(len(g), i) for i, g in enumerate(groups)])
                file_points = pos + orn.apply(np.concatenate(groups) * scale)
                _, nearest = cKDTree(file_points).query(points)
                pieces = [points[owner[nearest] == i] for i in range(len(groups))]
                pieces = [p for p in pieces if len(p) >= 4]
        out: list[_F] = [np.asarray(inertial_pos) + to_link.apply(p) for p in pieces]
        return out

    def _lever_arms(self) -> _F:
        """rho_jk: offsets from joint j's origin down to capsule k's link, plus the farther segment end."""
        n, k_count = self.n_joints, self.n_capsules
        by_link = {j.link: j for j in self._joints}
        rho = np.zeros((n, k_count))
        for k, link in enumerate(self._capsule_link):
            reach = float(max(np.linalg.norm(self.outer_a[k]), np.linalg.norm(self.outer_b[k])))
            depth, current = 0.0, int(link)
            while current != -1:
                joint = by_link[current]
                if joint.slot >= 0:
                    if joint.kind == "prismatic":
                        raise NotImplementedError(
                            f"{self.arm_name}: joint of link {joint.link} is a controlled prismatic joint: "
                            "its travel is not bounded here"
                        )
                    rho[joint.slot, k] = depth + reach
                offset = joint.translation
                if joint.kind == "prismatic":  # held (Panda's fingers): where it is held
                    offset = offset + joint.rotation @ joint.axis * joint.held
                depth += float(np.linalg.norm(offset))
                current = joint.parent
        return rho

    def _find_self_pairs(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        by_link = {j.link: j for j in self._joints}

        def chain(link: int) -> list[int]:
            out = [link]
            while out[-1] != -1:
                out.append(by_link[out[-1]].parent)
            return out

        def movable_between(a: int, b: int) -> int:
            up_a, up_b = chain(a), chain(b)
            common = next(link for link in up_a if link in up_b)
            between = up_a[: up_a.index(common)] + up_b[: up_b.index(common)]
            return sum(1 for link in between if by_link[link].kind in ("revolute", "continuous", "prismatic"))

        links = self._capsule_link.tolist()
        pairs = [
            (i, j)
            for i in range(len(links))
            for j in range(i + 1, len(links))
            if movable_between(links[i], links[j]) > 1
        ]
        candidates = np.array(pairs, dtype=np.intp).reshape(-1, 2)
        at_home = self.self_clearance(self.home, candidates)
        return candidates[at_home > 0.0], candidates[at_home <= 0.0]

    def self_clearance(self, q: ArrayLike, pairs: ArrayLike | None = None) -> _F:
        """Signed clearance ``(..., P)`` between the outer capsules of each pair (default :attr:`self_pairs`)."""
        chosen = self.self_pairs if pairs is None else np.asarray(pairs, dtype=np.intp).reshape(-1, 2)
        qs = self._check_q(q)
        a, b = self._ends(qs.reshape(-1, self.n_joints))
        i, j = chosen[:, 0], chosen[:, 1]
        dist = _segment_segment3(a[:, :, i], b[:, :, i], a[:, :, j], b[:, :, j])
        out: _F = (dist - self.outer_radius[i] - self.outer_radius[j]).reshape(*qs.shape[:-1], len(chosen))
        return out

    def path_clearance(self, qs: ArrayLike, obstacles: Obstacles) -> MoveClearance:
        """A path through configurations ``qs`` ``(N, n)``, straight in joint space between them, against ``obstacles``.

        No refinement (the path between the given configurations is taken
        to be straight): ``lower`` bounds the whole piecewise-straight path
        with the same interval bound as :meth:`straight_move`, per interval
        the travel of that step. A trajectory sampled at a servo period is
        straight between ticks to second order (``|qdd| dt^2 / 8`` per joint).
        """
        flat = self._check_q(qs, "qs").reshape(-1, self.n_joints)
        if flat.shape[0] < 2:
            flat = np.vstack([flat, flat])
        step = np.abs(np.diff(flat, axis=0)) @ self.lever_arms  # (N - 1, K)
        ends = self._ends4(flat)
        outer = _clearance3(ends[0], ends[1], self.outer_radius, obstacles)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(flat, axis=0), axis=1))])
        s = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(flat))
        i, j = self.self_pairs[:, 0], self.self_pairs[:, 1]
        pair = _segment_segment3(ends[0][:, :, i], ends[1][:, :, i], ends[0][:, :, j], ends[1][:, :, j])
        pair -= self.outer_radius[i] + self.outer_radius[j]
        pair_step = np.abs(np.diff(flat, axis=0)) @ self._pair_lever  # (N - 1, P)
        pair_bound = (pair[:-1] + pair[1:] - pair_step) / 2.0
        pair_lower = np.minimum(pair.min(axis=0), pair_bound.min(axis=0, initial=math.inf))
        return self._summary(flat, s, outer, ends, step, pair_lower, obstacles, math.nan)

    @property
    def capsule_link_index(self) -> NDArray[np.intp]:
        """``(K,)``: the PyBullet link index (-1: the base) each capsule rides on."""
        out: NDArray[np.intp] = self._capsule_link.copy()
        return out

    def path_bounds(
        self,
        qs: ArrayLike,
        obstacles: Obstacles,
        *,
        near: float = 0.1,
        inner_below: float = 0.1,
        stride: int = 8,
    ) -> TickBounds:
        """Per-tick bounds of PyBullet's clearance along the configurations ``qs (N, n)`` (see :class:`TickBounds`).

        Every ``stride``-th tick (and the last) is evaluated first; between
        evaluated ticks each capsule moves at most ``|q_i+1 - q_i| @
        lever_arms`` per tick, which bounds the others. Ticks whose bound
        of some obstacle falls below ``min(best, near)``, or whose floor or
        self-pair bound reaches zero (moving capsules), are evaluated next,
        until none is left. Only the ticks of the path count (a servo loop
        checks ticks), not the motion between them.
        """
        flat = self._check_q(qs, "qs").reshape(-1, self.n_joints)
        near = positive("near", near)
        stride = int(positive("stride", stride))
        n_ticks, k_count, m = flat.shape[0], self.n_capsules, len(obstacles)
        p_count = len(self.self_pairs)
        dq = np.abs(np.diff(flat, axis=0))
        cum = np.concatenate([np.zeros((1, k_count)), np.cumsum(dq @ self.lever_arms, axis=0)])
        pair_cum = np.concatenate([np.zeros((1, p_count)), np.cumsum(dq @ self._pair_lever, axis=0)])
        outer = np.full((n_ticks, k_count, m), np.nan)
        floor = np.full((n_ticks, k_count), np.nan)
        pairs = np.full((n_ticks, p_count), np.nan)
        inner_ends = (np.zeros((3, n_ticks, k_count)), np.zeros((3, n_ticks, k_count)))
        evaluated = np.zeros(n_ticks, dtype=bool)
        todo = np.unique(np.r_[np.arange(0, n_ticks, stride), n_ticks - 1])
        moving = self.moving
        limit = np.full(m, near)  # farther box pairs keep a cheap lower bound: exactness is only needed below near
        while todo.size:
            oa, ob, ia, ib = self._ends4(flat[todo])
            outer[todo] = _clearance3(oa, ob, self.outer_radius, obstacles, limit)
            floor[todo] = np.minimum(oa[2], ob[2]) - self.outer_radius
            if p_count:
                pairs[todo] = self._pair_values(oa, ob)
            inner_ends[0][:, todo], inner_ends[1][:, todo] = ia, ib
            evaluated[todo] = True
            index = np.flatnonzero(evaluated)
            need = np.zeros(n_ticks, dtype=bool)
            if m:
                bound = _propagated(index, outer[index], cum).min(axis=1)  # (N, M)
                best = outer[index].min(axis=(0, 1))
                need |= (bound < np.maximum(np.minimum(best, near), 0.0)).any(axis=1)  # every possible contact too
            floor_bound = _propagated(index, floor[index], cum)
            need |= (floor_bound[:, moving] <= 0.0).any(axis=1)
            if p_count:
                need |= (_propagated(index, pairs[index], pair_cum) <= 0.0).any(axis=1)
            todo = np.flatnonzero(need & ~evaluated)
        index = np.flatnonzero(evaluated)
        floor_lower = _propagated(index, floor[index], cum)
        floor_lower[index] = floor[index]
        self_lower = _propagated(index, pairs[index], pair_cum) if p_count else np.zeros((n_ticks, 0))
        outer_capsule = np.full((n_ticks, m), -1, dtype=np.intp)
        inner = np.full((n_ticks, m), math.inf)
        inner_capsule = np.full((n_ticks, m), -1, dtype=np.intp)
        if m:
            lower = _propagated(index, outer[index], cum)
            lower[index] = outer[index]
            outer_min = lower.min(axis=1)
            outer_capsule[index] = outer[index].argmin(axis=1)
            close = index[(outer_min[index] < inner_below).any(axis=1)]
            if close.size:
                ia, ib = inner_ends[0][:, close], inner_ends[1][:, close]
                values = _clearance3(ia, ib, self.inner_radius, obstacles, np.full(m, inner_below), fill=math.inf)
                inner[close] = values.min(axis=1)
                inner_capsule[close] = values.argmin(axis=1)
        else:
            outer_min = np.zeros((n_ticks, 0))
        floor_inner = np.full((n_ticks, k_count), math.inf)
        floor_inner[index] = np.minimum(inner_ends[0][2][index], inner_ends[1][2][index]) - self.inner_radius
        return TickBounds(
            outer=outer_min,
            outer_capsule=outer_capsule,
            inner=inner,
            inner_capsule=inner_capsule,
            floor=floor_lower,
            floor_inner=floor_inner,
            self_lower=self_lower,
            evaluated=evaluated,
        )

    def path_check(
        self,
        qs: ArrayLike,
        obstacles: Obstacles,
        *,
        floor_caps: ArrayLike | None = None,
        pairs: bool = True,
        near: float = 0.1,
        tol: float = 0.005,
        stride: int = 16,
        stop: bool = False,
        stop_below: float | None = None,
        ends: tuple[_F, _F] | None = None,
    ) -> PathCheck:
        """The outer capsules along the ticks ``qs (N, n)`` of a path, evaluated coarse to fine (see :class:`PathCheck`).

        Every ``stride``-th tick (and the last) is evaluated first. Between
        two evaluated ticks a and b a capsule moves at most ``T = travel(a,
        b)`` (``|q_i+1 - q_i| @ lever_arms`` summed), so every value in
        between is at least ``(f_a + f_b - T) / 2``. An interval is cut in
        quarters (its inner ticks evaluated), until none is, when its bound reaches zero
        before the first contact found (obstacles, the floor of
        ``floor_caps`` (default: the moving capsules), self pairs when
        ``pairs``), or falls more than ``tol`` below an obstacle's smallest
        value (below ``near``) or the deepest floor contact. ``stop``: end at the
        first evaluated contact; ``stop_below``: end as soon as an obstacle
        is evaluated below it (a decision needs no more). ``ends``: the outer
        segment ends of every tick (:meth:`all_ends`), when already made.
        """
        flat = self._check_q(qs, "qs").reshape(-1, self.n_joints)
        near = positive("near", near)
        stride = int(positive("stride", stride))
        tol = in_range("tol", tol, 0.0, math.inf, high_open=True)
        caps = np.flatnonzero(self.moving) if floor_caps is None else np.asarray(floor_caps, dtype=np.intp)
        local = self._world_local(slice(0, 2))
        if self._prismatic and ends is None:
            ends = self._ends(flat)  # the compiled chain has no moving prismatic joints
        c = _kernel_array
        ends_a, ends_b = (_NO_ENDS, _NO_ENDS) if ends is None else (c(ends[0], dtype=float), c(ends[1], dtype=float))
        p_count = len(self.self_pairs) if pairs else 0
        evaluated, outer, floor, pair_values, best, lower, best_tick, stopped = _kernels.path_check(
            c(flat, dtype=float),
            ends_a,
            ends_b,
            ends is not None,
            *self._chain,
            local,
            c(self.outer_radius),
            *_obstacle_arrays(obstacles),
            c(caps, dtype=np.intp),
            c(self.self_pairs[:p_count], dtype=np.intp),
            c(self._pair_lever[:, :p_count]),
            c(self._pair_reach[:p_count]),
            c(self.lever_arms),
            float(near),
            float(tol),
            stride,
            bool(stop),
            0.0 if stop_below is None else float(stop_below),
            stop_below is not None,
            _PIECES,
        )
        index = np.flatnonzero(evaluated)
        return PathCheck(
            n_ticks=flat.shape[0],
            ticks=index,
            outer=outer[index],
            floor=floor[index],
            pairs=pair_values[index],
            lower=lower,
            best=best,
            best_tick=best_tick.astype(np.intp),
            stopped=bool(stopped),
        )

    def inner_clearance(self, q: ArrayLike, obstacles: Obstacles) -> _F:
        """``(..., M)``: the inner capsules' smallest clearance to each obstacle at ``q`` (PyBullet's is at most this)."""
        qs = self._check_q(q)
        a, b = self._ends(qs.reshape(-1, self.n_joints), inner=True)
        out: _F = _clearance3(a, b, self.inner_radius, obstacles).min(axis=1).reshape(*qs.shape[:-1], len(obstacles))
        return out

    # ------------------------------------------------------- kinematics
    def _prepare_kinematics(self) -> None:
        """Per joint, the constant parts of ``origin @ Rot(axis, q)`` (Rodrigues: R0 + sin q R0 K + (1 - cos q) R0 K^2).

        Held joints (Panda's fingers) become fixed ones at their held position.
        """
        self._steps: list[tuple[int, int, int, _F, _F, _F]] = []  # child, parent, revolute index or -1, R0, t, axis
        locals_: list[_F] = []
        rks: list[_F] = []
        rk2s: list[_F] = []
        slots: list[int] = []
        self._prismatic: list[tuple[int, int]] = []
        for joint in self._joints:
            ax = joint.axis
            cross = np.array([[0.0, -ax[2], ax[1]], [ax[2], 0.0, -ax[0]], [-ax[1], ax[0], 0.0]])
            local, t = joint.rotation, joint.translation
            kind = "revolute" if joint.kind in ("revolute", "continuous") else joint.kind
            index = -1
            if kind == "revolute" and joint.slot >= 0:
                index = len(slots)
                locals_.append(local)
                rks.append(local @ cross)
                rk2s.append(local @ cross @ cross)
                slots.append(joint.slot)
            elif kind == "revolute":  # held still
                local = local @ Rotation.from_rotvec(ax * joint.held).as_matrix()
            elif kind == "prismatic" and joint.slot < 0:
                t = t + local @ ax * joint.held
            elif kind == "prismatic":
                self._prismatic.append((joint.link + 1, joint.slot))
            self._steps.append((joint.link + 1, joint.parent + 1, index, local, t, local @ ax))
        self._turns = (
            np.array(locals_).reshape(-1, 3, 3),
            np.array(rks).reshape(-1, 3, 3),
            np.array(rk2s).reshape(-1, 3, 3),
            np.array(slots, dtype=np.intp),
        )
        # homogeneous 4 x 4 forms: a revolute step is B0 + sin q B1 + (1 - cos q) B2 (translation in B0),
        # a fixed one F; so the chain is one batched product per step
        eye4 = np.eye(4)
        homogeneous = np.zeros((3, len(slots), 4, 4))
        self._fixed4: list[_F | None] = []
        for _, _, index, local, t, _ in self._steps:
            if index >= 0:
                homogeneous[0, index] = eye4
                homogeneous[0, index, :3, :3] = local
                homogeneous[0, index, :3, 3] = t
                homogeneous[1, index, :3, :3] = rks[index]
                homogeneous[2, index, :3, :3] = rk2s[index]
                self._fixed4.append(None)
            else:
                fixed = eye4.copy()
                fixed[:3, :3], fixed[:3, 3] = local, t
                self._fixed4.append(fixed)
        self._homogeneous = homogeneous
        self._capsule_frames = (self._capsule_link + 1).tolist()
        # the same chain as arrays, for the compiled kernel
        self._chain = (
            self._turns[3],
            homogeneous,
            np.array([c for c, _, _, _, _, _ in self._steps], dtype=np.intp),
            np.array([p for _, p, _, _, _, _ in self._steps], dtype=np.intp),
            np.array([i for _, _, i, _, _, _ in self._steps], dtype=np.intp),
            np.array([eye4 if f is None else f for f in self._fixed4]).reshape(-1, 4, 4),
            np.asarray(self._capsule_frames, dtype=np.intp),
        )
        self._homogeneous_points: dict[tuple[int, int], _F] = {}  # the ``_local4`` columns of _world_points, with 1s

    def _check_q(self, q: ArrayLike, name: str = "q") -> _F:
        return stack_of(name, q, self.n_joints, hint=f"one value per joint of {self.arm_name}")

    def _transforms(self, flat: _F) -> list[_F]:
        """Homogeneous link transforms ``(N, 4, 4)`` (base first) for checked configurations ``(N, n)``.

        Every revolute joint's ``[R0 Rot(axis, q) | t]`` is made in one batch (Rodrigues), then the
        chain ``T = T_parent A`` is one batched matrix product per step.
        """
        n = flat.shape[0]
        q = flat[:, self._turns[3]]
        b0, b1, b2 = self._homogeneous
        turns = b0 + np.sin(q)[:, :, None, None] * b1 + (1.0 - np.cos(q))[:, :, None, None] * b2  # (N, J, 4, 4)
        out: list[_F] = [np.broadcast_to(np.eye(4), (n, 4, 4))] * (len(self._steps) + 1)
        for (i, p, index, _, _, _), fixed in zip(self._steps, self._fixed4, strict=True):
            turn = turns[:, index] if fixed is None else fixed
            out[i] = (turn + np.zeros((n, 1, 1))) if p == 0 else out[p] @ turn
        for i, slot in self._prismatic:
            out[i] = out[i].copy()
            out[i][:, :3, 3] += (out[i][:, :3, :3] @ self._steps[i - 1][5]) * flat[:, slot, None]
        return out

    def _frames(self, flat: _F) -> tuple[list[_F], list[_F]]:
        """Link frames for checked configurations ``(N, n)``: per link (base first) the rotation
        ``(N, 3, 3)`` and the origin ``(N, 3)``."""
        transforms = self._transforms(flat)
        return [t[:, :3, :3] for t in transforms], [t[:, :3, 3] for t in transforms]

    def link_frames(self, q: ArrayLike) -> tuple[_F, _F]:
        """World rotations ``(..., L + 1, 3, 3)`` and origins ``(..., L + 1, 3)`` of every link frame.

        Index 0 is the base (at the world origin), index ``i + 1`` PyBullet
        link ``i``: the frames ``getLinkState(..)[4:6]`` reports.
        """
        qs = self._check_q(q)
        rot_list, pos_list = self._frames(qs.reshape(-1, self.n_joints))
        rot, pos = np.stack(rot_list, axis=1), np.stack(pos_list, axis=1)  # (N, L + 1, 3, 3), (N, L + 1, 3)
        lead = qs.shape[:-1]
        return rot.reshape((*lead, *rot.shape[1:])), pos.reshape((*lead, *pos.shape[1:]))

    def _world_local(self, cols: slice) -> _F:
        """``_local4[:, :, cols]`` with a row of 1s: ``(K, 4, E)`` homogeneous points (made once per ``cols``)."""
        local = self._homogeneous_points.get((cols.start, cols.stop))
        if local is None:
            points = self._local4[:, :, cols]  # (K, 3, E)
            local = np.ascontiguousarray(
                np.concatenate([points, np.ones((points.shape[0], 1, points.shape[2]))], axis=1)
            )
            self._homogeneous_points[(cols.start, cols.stop)] = local
        return local

    def _world_points(self, flat: _F, cols: slice) -> _F:
        """The points ``_local4[:, :, cols]`` (``E`` per capsule, fixed in its link) in the world: ``(E, 3, N, K)`` at ``flat``.

        Contiguous. Compiled
        (:func:`._kernels.world_points`); an arm with a moving prismatic joint takes
        :meth:`_transforms` in numpy.
        """
        local = self._world_local(cols)
        if not self._prismatic:
            out: _F = _kernels.world_points(_kernel_array(flat), *self._chain, local)
            return out
        transforms = self._transforms(flat)
        frames = np.stack([transforms[i] for i in self._capsule_frames], axis=1)[:, :, :3]  # (N, K, 3, 4)
        out = np.ascontiguousarray((frames @ local).transpose(3, 2, 0, 1))
        return out

    def _ends(self, flat: _F, *, inner: bool = False) -> tuple[_F, _F]:
        """Segment ends ``a, b`` ``(3, N, K)`` (coordinate-first) of the outer or inner capsules at ``flat`` ``(N, n)``."""
        ends = self._world_points(flat, slice(2, 4) if inner else slice(0, 2))
        return ends[0], ends[1]

    def _ends4(self, flat: _F) -> tuple[_F, _F, _F, _F]:
        """Outer and inner segment ends, ``(3, N, K)`` each, in one pass."""
        ends = self._world_points(flat, slice(0, 4))
        return ends[0], ends[1], ends[2], ends[3]

    def segments(self, q: ArrayLike, *, inner: bool = False) -> tuple[_F, _F]:
        """World ends ``a, b`` ``(..., K, 3)`` of every capsule's segment at ``q`` ``(..., n)``."""
        qs = self._check_q(q)
        a, b = self._ends(qs.reshape(-1, self.n_joints), inner=inner)
        shape = (*qs.shape[:-1], self.n_capsules, 3)
        return np.moveaxis(a, 0, -1).reshape(shape), np.moveaxis(b, 0, -1).reshape(shape)

    def radii(self, *, inner: bool = False) -> _F:
        return self.inner_radius if inner else self.outer_radius

    # -------------------------------------------------------- clearance
    def clearance(self, q: ArrayLike, obstacles: Obstacles, *, inner: bool = False) -> _F:
        """Signed clearance ``(..., K, M)`` of every capsule to every obstacle at ``q`` ``(..., n)``."""
        a, b = self.segments(q, inner=inner)
        return capsule_clearance(a, b, self.radii(inner=inner), obstacles)

    def touches(self, q: ArrayLike, obstacles: Obstacles) -> NDArray[np.bool_]:
        """``(..., M)``: may the arm at ``q`` ``(..., n)`` touch each obstacle (outer capsules, clearance <= 0)?

        Cheaper than :meth:`clearance`: a box is computed exactly only for
        the capsules whose cheap lower bound does not already clear it.
        """
        qs = self._check_q(q)
        a, b = self._ends(qs.reshape(-1, self.n_joints))
        clear = _clearance3(a, b, self.outer_radius, obstacles, np.zeros(len(obstacles)))
        out: NDArray[np.bool_] = (clear.min(axis=1) <= 0.0).reshape(*qs.shape[:-1], len(obstacles))
        return out

    def ends(self, q: ArrayLike) -> tuple[_F, _F]:
        """Outer segment ends ``a, b`` ``(3, N, K)`` (coordinate first) at the configurations ``q (N, n)``."""
        return self._ends(self._check_q(q).reshape(-1, self.n_joints))

    def all_ends(self, q: ArrayLike) -> tuple[_F, _F, _F, _F]:
        """Outer and inner segment ends ``(3, N, K)`` each (coordinate first) at ``q (N, n)``, in one pass.

        A path's poses placed once: :meth:`path_check` (``ends``) and other checks index them by tick.
        """
        return self._ends4(self._check_q(q).reshape(-1, self.n_joints))

    def clearance_bound(self, q: ArrayLike, obstacles: Obstacles, limit: float) -> _F:
        """``(N, K, M)``: the outer capsules' clearance at ``q (N, n)``, exact up to ``limit`` (m), a lower bound above."""
        a, b = self.ends(q)
        return self.clearance_bound_ends(a, b, obstacles, limit)

    def clearance_bound_ends(self, a: _F, b: _F, obstacles: Obstacles, limit: float) -> _F:
        """:meth:`clearance_bound` of outer segment ends ``(3, N, K)`` (from :meth:`ends`)."""
        return _clearance3(a, b, self.outer_radius, obstacles, np.full(len(obstacles), float(limit)))

    def floor_clearance(self, q: ArrayLike, *, inner: bool = False) -> _F:
        """Height ``(..., K)`` of every capsule above the floor z = 0 (negative: below it)."""
        a, b = self.segments(q, inner=inner)
        out: _F = np.minimum(a[..., 2], b[..., 2]) - self.radii(inner=inner)
        return out

    def travel(self, q_start: ArrayLike, q_goal: ArrayLike) -> _F:
        """``(K,)``: how far (m) any point of each capsule's segment can move on the straight move (bound)."""
        q0 = self._check_q(q_start, "q_start").reshape(self.n_joints)
        q1 = self._check_q(q_goal, "q_goal").reshape(self.n_joints)
        out: _F = np.abs(q1 - q0) @ self.lever_arms
        return out

    def straight_move(
        self,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        obstacles: Obstacles,
        *,
        max_error: float = MAX_ERROR,
        coarse_error: float = 0.025,
        band: tuple[float, float] = (-math.inf, math.inf),
    ) -> MoveClearance:
        """The straight joint-space move ``q_start`` -> ``q_goal`` against ``obstacles`` (see :class:`MoveClearance`).

        The move is sampled evenly, ``coarse_error`` apart in the sense of
        the bound in the module notes, then refined: capsule k's clearance
        changes along the move by at most ``travel[k]`` per unit of the move
        parameter s, so between samples s_i and s_i+1 (values f_i, f_i+1)
        it stays above ``(f_i + f_i+1 - travel[k] (s_i+1 - s_i)) / 2``. Every
        interval whose bound is more than ``max_error`` below the smallest
        sampled clearance is cut (into pieces short enough for its bound),
        until none is: then no pose of the move is more than ``max_error``
        closer than the samples say (``lower``, the smallest bound). The
        inner capsules are evaluated where each obstacle's minimum is. Self
        pairs and the floor are checked on the same samples, and refined
        where their bound could fall below zero while no sample does.

        ``band = (low, high)``: clearances outside it need no precision (a
        decision only asks which side of a margin a move is). An obstacle
        whose sampled minimum is below ``low`` is not refined further, nor
        an interval whose bound is at least ``high``; ``lower`` stays a
        bound, but may then be more than ``max_error`` below ``clearance``.
        """
        q0 = self._check_q(q_start, "q_start").reshape(self.n_joints)
        q1 = self._check_q(q_goal, "q_goal").reshape(self.n_joints)
        max_error = positive("max_error", max_error)
        coarse_error = max(positive("coarse_error", coarse_error), max_error)
        dq = q1 - q0
        travel = np.abs(dq) @ self.lever_arms  # (K,)
        n0 = max(2, math.ceil(float(travel.max()) / (2.0 * coarse_error)) + 1)
        s = np.linspace(0.0, 1.0, n0)
        # a box pair whose lower bound is farther than this above the minimum cannot pull
        # an interval's bound below the minimum - max_error (the intervals only shrink)
        slack = float(travel.max()) / (n0 - 1) + max_error
        m = len(obstacles)
        ends = self._ends4(q0 + s[:, None] * dq)
        outer = self._first_pass(ends, obstacles, slack)
        rate = np.maximum(travel, 1e-12)[None, :, None]
        while m:
            best = outer.min(axis=(0, 1))
            h = np.diff(s)
            total = outer[:-1] + outer[1:]  # (I, K, M)
            target = np.minimum(best - max_error, band[1])  # (M,): what each interval's bound must reach
            target = np.where(best < band[0], -math.inf, target)
            # the bound (total - travel h) / 2 reaches the target once h <= allowed
            allowed = ((total - 2.0 * target) / rate).min(axis=(1, 2))
            short = allowed < h
            if not short.any():
                break
            pieces = np.minimum(np.ceil(h[short] / np.maximum(allowed[short], 1e-6)), 64).astype(int)
            s_new = _subdivide(s[:-1][short], h[short], pieces)
            new = self._ends4(q0 + s_new[:, None] * dq)
            o_new = _clearance3(new[0], new[1], self.outer_radius, obstacles, best + slack)
            s, order = _merged(s, s_new)
            outer = np.concatenate([outer, o_new])[order]
            oa, ob, ia, ib = (np.concatenate([e, e_new], axis=1)[:, order] for e, e_new in zip(ends, new, strict=True))
            ends = (oa, ob, ia, ib)
        flat = q0 + s[:, None] * dq
        step = travel[None, :] * np.diff(s)[:, None]
        pair_lower = self._self_lower(q0, dq, s, ends[0], ends[1], travel)
        return self._summary(flat, s, outer, ends, step, pair_lower, obstacles, max_error, band[1])

    def _first_pass(self, ends: tuple[_F, _F, _F, _F], obstacles: Obstacles, slack: float) -> _F:
        """Outer clearance of the first samples; boxes pruned against the best inscribed-ball bound plus ``slack``."""
        limit = np.full(len(obstacles), math.inf)
        boxes = np.flatnonzero(obstacles.is_box)
        if boxes.size:
            a, d = ends[0], ends[1] - ends[0]
            mid = (a + 0.5 * d).reshape(3, -1)  # the segment's midpoint is no nearer than the segment
            dist = np.sqrt(((mid[None] - obstacles.centers[boxes][:, :, None]) ** 2).sum(axis=1))
            ball = (dist - (self.outer_radius + np.zeros(a.shape[1:])).reshape(-1)).min(axis=1)
            limit[boxes] = ball - obstacles.sizes[boxes].min(axis=1) + slack
        return _clearance3(ends[0], ends[1], self.outer_radius, obstacles, limit)

    def _self_lower(self, q0: _F, dq: _F, s: _F, oa: _F, ob: _F, travel: _F) -> _F:
        """``(P,)``: a bound of each self pair's clearance over the move, refined where it could be negative."""
        if self.self_pairs.size == 0:
            return np.zeros(0)
        rate = np.maximum(np.abs(dq) @ self._pair_lever, 1e-12)  # (P,): the joints between the two capsules
        values = self._pair_values(oa, ob)
        for _ in range(3):
            h = np.diff(s)
            bound = (values[:-1] + values[1:] - rate * h[:, None]) / 2.0  # (I, P)
            touching = (values <= 0.0).any(axis=0)  # found: no need to look closer
            doubtful = (bound < 0.0) & ~touching
            short = doubtful.any(axis=1)
            if not short.any():
                break
            # pieces so that the bound of a straight-line interpolation clears zero
            allowed = np.where(doubtful, (values[:-1] + values[1:]) / rate, np.inf).min(axis=1)
            pieces = np.minimum(np.ceil(h[short] / np.maximum(allowed[short], 1e-6)) + 1, 64).astype(int)
            s_new = _subdivide(s[:-1][short], h[short], pieces)
            na, nb = self._ends(q0 + s_new[:, None] * dq)
            new = self._pair_values(na, nb)
            s, order = _merged(s, s_new)
            values = np.concatenate([values, new])[order]
        h = np.diff(s)
        bound = (values[:-1] + values[1:] - rate * h[:, None]) / 2.0
        out: _F = np.minimum(values.min(axis=0), bound.min(axis=0, initial=math.inf))
        return out

    def _pair_values(self, a: _F, b: _F, near: float = 0.1) -> _F:
        """Self-pair clearance ``(N, P)`` from segment ends ``(3, N, K)``: exact below ``near``, else a lower bound.

        The bound: midpoints' distance less half of each length and both radii.
        """
        i, j = self.self_pairs[:, 0], self.self_pairs[:, 1]
        mid = 0.5 * (a + b)
        gap = mid[:, :, i] - mid[:, :, j]
        values: _F = np.sqrt(_dot(gap, gap)) - self._pair_reach  # (N, P)
        rows, cols = np.nonzero(values <= near)
        if rows.size:
            ci, cj = i[cols], j[cols]
            exact = _segment_segment3(a[:, rows, ci], b[:, rows, ci], a[:, rows, cj], b[:, rows, cj])
            values[rows, cols] = exact - self.outer_radius[ci] - self.outer_radius[cj]
        return values

    def _summary(
        self,
        flat: _F,
        s: _F,
        outer: _F,
        ends: tuple[_F, ...],
        step: _F,
        pair_lower: _F,
        obstacles: Obstacles,
        max_error: float,
        high: float = math.inf,
    ) -> MoveClearance:
        """The :class:`MoveClearance` of samples at path parameters ``s``; ``step (N - 1, K)``: travel per interval."""
        k_count, m = self.n_capsules, len(obstacles)
        flat_index = outer.reshape(-1, m).argmin(axis=0) if m else np.zeros(0, dtype=np.intp)
        best = outer.reshape(-1, m)[flat_index, np.arange(m)] if m else np.zeros(0)
        at = flat_index // k_count
        if m:
            bound = (outer[:-1] + outer[1:] - step[:, :, None]) / 2.0
            lower = np.minimum(best, bound.min(axis=(0, 1), initial=math.inf))
            # only where it can matter: obstacles nearer than the band's top; inner pairs cheaply more
            # than 10 cm beyond the outer minimum are skipped (+inf); the others' upper stays +inf
            upper = np.full(m, math.inf)
            chosen = np.flatnonzero(best < high)
            if chosen.size:
                where = np.unique(at[chosen])
                subset = obstacles.subset(chosen)
                upper[chosen] = _clearance3(
                    ends[2][:, where], ends[3][:, where], self.inner_radius, subset, best[chosen] + 0.1, fill=math.inf
                ).min(axis=(0, 1))
        else:
            lower = upper = np.zeros(0)
        floor = np.minimum(ends[0][2], ends[1][2]) - self.outer_radius  # (N, K)
        floor_bound = (floor[:-1] + floor[1:] - step) / 2.0
        return MoveClearance(
            clearance=best,
            lower=lower,
            upper=upper,
            s_min=s[at],
            link_min=tuple(self.capsule_links[int(w) % k_count] for w in flat_index),
            floor_lower=np.minimum(floor.min(axis=0), floor_bound.min(axis=0, initial=math.inf)),
            self_lower=pair_lower,
            capsule_links=self.capsule_links,
            max_error=max_error,
            n_samples=int(s.size),
        )


def _subdivide(starts: _F, widths: _F, pieces: NDArray[np.int_]) -> _F:
    """The inner points that cut each interval ``[start, start + width]`` into ``pieces`` equal parts."""
    parts = [
        s0 + w * np.arange(1, k) / k for s0, w, k in zip(starts.tolist(), widths.tolist(), pieces.tolist(), strict=True)
    ]
    return np.concatenate(parts) if parts else np.zeros(0)


def _merged(s: _F, s_new: _F) -> tuple[_F, NDArray[np.intp]]:
    """Sorted union of the sample parameters and the order that sorts values stacked ``[old, new]``."""
    both = np.concatenate([s, s_new])
    order = np.argsort(both, kind="stable")
    return both[order], order


_CACHE: dict[tuple[str, tuple[str, ...], tuple[tuple[int, float], ...]], ArmCapsules] = {}


def arm_capsules(arm: UrdfArm) -> ArmCapsules:
    """The capsule model of ``arm``, built on first use and then shared (per URDF, joints and held joints)."""
    key = (str(arm.urdf_path), arm.joint_names, tuple(sorted(arm.fixed_joints.items())))
    model = _CACHE.get(key)
    if model is None:
        model = _CACHE[key] = ArmCapsules(arm)
    return model
