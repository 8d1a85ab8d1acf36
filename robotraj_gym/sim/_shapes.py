"""Obstacles made from shared shapes, and removed obstacle bodies kept for reuse.

PyBullet frees neither a shape that a body has used nor all of a removed
body (measured in one process with ``/proc/self/statm``, PyBullet 3.2.7):

* ``removeBody`` leaves the body's collision and visual shapes behind;
  ``removeCollisionShape`` refuses a shape that was ever used ("Don't
  remove collision shape: it is used") and no call removes a visual shape.
  A fresh pair of shapes per obstacle kept about 4.4 KB each time.
* A ``createMultiBody`` and ``removeBody`` of shapes made before still
  keeps about 0.7 KB per cycle.
* ``saveState`` followed by ``removeState``, ``restoreState`` and
  ``resetBasePositionAndOrientation`` keep nothing; recolouring a body
  with ``changeVisualShape`` keeps about 0.9 KB per call.

So :class:`ShapeCache` makes each shape once and hands the same ids to
every later body of that size and colour, and :class:`ObstacleBodies`
parks a removed obstacle at :data:`PARKING` instead of removing it and
gives it to the next obstacle with the same shapes. At most
:data:`MAX_SPARE_BODIES` bodies wait there (beyond that the least recently
parked one is removed for good), enough for the environments, whose
obstacles come from five sizes, at most three of a size: their worlds stop
growing once every size has been seen.

Obstacles are static rigid bodies (``useMaximalCoordinates=True``): a
fixed-base multibody, PyBullet's default, costs every physics step some
time even when it is parked far away, a static rigid body much less, and
the arm's joints, torques and contacts came out bit-identical with either
in the simulator's tests. Every body, parked or not, still costs a little
in each physics step and in ``saveState``, which is why only a few wait.
(A rigid body has no ``getCollisionShapeData``: ``getVisualShapeData``
and ``getAABB`` describe an obstacle.)

Sizes are continuous, so shapes are keyed on sizes rounded to
:data:`SIZE_QUANTUM` (1 mm): the geometry of an obstacle changes by at most
half of that (0.5 mm), sizes already on the millimetre grid (every size the
environments draw) do not change at all, and the number of shapes is at most
the number of distinct millimetre sizes used (381 spheres for every radius
from 0.02 m to 0.4 m). Since a used shape cannot be freed, no shape is ever
evicted: evicting would only forget a shape PyBullet keeps anyway. Colours
are keyed exactly as given (a visual shape per colour). Sizes that vary
continuously still cost a new body now and then (when no parked body has
the size), about 0.7 KB each.
"""

from __future__ import annotations

from typing import NamedTuple

import pybullet
from pybullet_utils.bullet_client import BulletClient

__all__ = [
    "MAX_SPARE_BODIES",
    "PARKING",
    "SIZE_QUANTUM",
    "ObstacleBodies",
    "ObstacleBodiesInfo",
    "ShapeCache",
    "ShapeCacheInfo",
    "quantised_sizes",
]

SIZE_QUANTUM = 1e-3
"""Resolution (m) of obstacle sizes: radii and half extents are rounded to it."""

PARKING = (0.0, 0.0, -1000.0)
"""Where a removed obstacle waits (m): under the floor, beyond the default camera's far plane, out of every arm's reach."""

MAX_SPARE_BODIES = 16
"""At most this many removed obstacle bodies wait for reuse on one client."""

_PER_METRE = round(1.0 / SIZE_QUANTUM)
_GEOMETRY = {"sphere": (pybullet.GEOM_SPHERE, 1), "box": (pybullet.GEOM_BOX, 3)}


class ShapeCacheInfo(NamedTuple):
    """Counters of a :class:`ShapeCache`: ``collision_shapes`` made (one per
    kind and rounded size), ``visual_shapes`` made (one per kind, rounded
    size and colour), ``hits`` (requests served from shapes made before)
    and ``misses`` (requests that made at least one new shape)."""

    collision_shapes: int
    visual_shapes: int
    hits: int
    misses: int


class ObstacleBodiesInfo(NamedTuple):
    """Counters of an :class:`ObstacleBodies`: bodies ``made`` with
    ``createMultiBody``, obstacles that got a parked body instead
    (``reused``), parked bodies ``removed`` for good (beyond the limit of
    spare bodies), bodies parked now (``spare``), and the ``shapes``
    counters (:class:`ShapeCacheInfo`)."""

    made: int
    reused: int
    removed: int
    spare: int
    shapes: ShapeCacheInfo


def quantised_sizes(sizes) -> tuple[int, ...]:
    """Sizes (m) as whole multiples of :data:`SIZE_QUANTUM`, at least one.

    A size under half a quantum (0.5 mm) becomes one quantum, the smallest
    shape the cache makes.
    """
    return tuple(max(1, round(float(s) * _PER_METRE)) for s in sizes)


class ShapeCache:
    """Collision and visual shapes of fixed obstacles on one PyBullet client, each made once.

    Parameters
    ----------
    client : BulletClient
        The client the shapes live on; they are freed with it when it
        disconnects, never before.

    Notes
    -----
    Sizes are rounded to :data:`SIZE_QUANTUM` before a shape is looked up
    or made, so the shape is a function of the rounded size alone, whatever
    was asked for earlier. The module docstring explains why nothing is
    evicted.
    """

    def __init__(self, client: BulletClient):
        self._client = client
        self._collision: dict[tuple[str, tuple[int, ...]], int] = {}
        self._visual: dict[tuple[str, tuple[int, ...], tuple[float, ...]], int] = {}
        self._hits = 0
        self._misses = 0

    def __len__(self) -> int:
        """Number of collision shapes (distinct kinds and rounded sizes) made."""
        return len(self._collision)

    def __repr__(self) -> str:
        return f"ShapeCache({self.info()})"

    def info(self) -> ShapeCacheInfo:
        """Shapes made so far and how many requests reused them."""
        return ShapeCacheInfo(len(self._collision), len(self._visual), self._hits, self._misses)

    def shapes(self, kind: str, sizes, rgba) -> tuple[int, int]:
        """``(collision shape, visual shape)`` ids for ``kind`` ``"sphere"`` or ``"box"``.

        Parameters
        ----------
        kind : ``"sphere"`` or ``"box"``
            The obstacle's geometry.
        sizes : sequence of float
            The radius (one value) or the three half extents (m), positive;
            rounded to :data:`SIZE_QUANTUM`.
        rgba : sequence of four floats
            The colour of the visual shape.

        Returns
        -------
        tuple of int
            Ids on this cache's client, to pass to ``createMultiBody``.
        """
        shape_type, count = _GEOMETRY[kind]
        steps = quantised_sizes(sizes)
        if len(steps) != count:
            raise ValueError(f"a {kind} takes {count} size(s), got {len(steps)}")
        geometry = (kind, steps)
        colour = tuple(float(v) for v in rgba)
        collision = self._collision.get(geometry)
        visual = self._visual.get((kind, steps, colour))
        if collision is not None and visual is not None:
            self._hits += 1
            return collision, visual
        self._misses += 1
        metres = [step / _PER_METRE for step in steps]  # correctly rounded: 175 / 1000 is the float 0.175
        args = {"radius": metres[0]} if kind == "sphere" else {"halfExtents": metres}
        if collision is None:
            collision = self._collision[geometry] = self._client.createCollisionShape(shape_type, **args)
        if visual is None:
            visual = self._visual[(kind, steps, colour)] = self._client.createVisualShape(
                shape_type, rgbaColor=list(colour), **args
            )
        return collision, visual


class ObstacleBodies:
    """The fixed obstacle bodies of one PyBullet client: shapes shared, removed bodies parked and reused.

    Parameters
    ----------
    client : BulletClient
        The client the bodies and shapes live on.
    max_spare : int
        At most this many removed bodies wait at :data:`PARKING`; beyond
        that the least recently parked one is removed with ``removeBody``.

    Notes
    -----
    Bodies are static rigid bodies (``useMaximalCoordinates=True``; the
    module docstring says why). A parked body is still a body of the
    client (``getNumBodies`` counts it, ``saveState`` saves it), but it
    sits far from everything, so it touches nothing and no camera shows
    it; the simulator watches only the obstacles in use. A reused body is
    placed with ``resetBasePositionAndOrientation``, as a moved obstacle is,
    and keeps its id.
    """

    def __init__(self, client: BulletClient, *, max_spare: int = MAX_SPARE_BODIES):
        self._client = client
        self.shapes = ShapeCache(client)
        self._max_spare = int(max_spare)
        self._shapes_of: dict[int, tuple[int, int]] = {}  # every body made here, in use or parked
        self._spare: dict[int, tuple[int, int]] = {}  # parked bodies, least recently parked first
        self._made = 0
        self._reused = 0
        self._removed = 0

    def __len__(self) -> int:
        """Number of bodies made here that still exist (in use or parked)."""
        return len(self._shapes_of)

    def info(self) -> ObstacleBodiesInfo:
        """Bodies and shapes made so far, and how many were reused."""
        return ObstacleBodiesInfo(self._made, self._reused, self._removed, len(self._spare), self.shapes.info())

    def __repr__(self) -> str:
        return f"ObstacleBodies({self.info()})"

    def add(self, kind: str, sizes, rgba, position, orientation) -> int:
        """A fixed body of ``kind`` and ``sizes`` (see :meth:`ShapeCache.shapes`) at ``position``, ``orientation``."""
        pair = self.shapes.shapes(kind, sizes, rgba)
        body = next((b for b in reversed(self._spare) if self._spare[b] == pair), None)
        if body is not None:
            del self._spare[body]
            self._client.resetBasePositionAndOrientation(body, position, orientation)
            self._reused += 1
            return body
        body = self._client.createMultiBody(0.0, pair[0], pair[1], position, orientation, useMaximalCoordinates=True)
        self._shapes_of[body] = pair
        self._made += 1
        return body

    def remove(self, body: int) -> None:
        """Park ``body`` (made by :meth:`add`) for reuse; remove the oldest parked body beyond the limit."""
        pair = self._shapes_of[body]
        self._client.resetBasePositionAndOrientation(body, PARKING, (0.0, 0.0, 0.0, 1.0))
        self._spare[body] = pair
        while len(self._spare) > self._max_spare:
            oldest = next(iter(self._spare))
            del self._spare[oldest], self._shapes_of[oldest]
            self._client.removeBody(oldest)
            self._removed += 1
