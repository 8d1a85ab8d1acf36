"""Contacts and clearance during a run, cheap enough to sit inside the servo loop.

Policy (measured on this kind of machine, see benchmarks/bench_sim.py):

* **Contacts** are read with one ``getContactPoints(arm)`` call
  (about 1 us, 5 % of a 2R tick; the physics has already found them), but
  only when something can touch the arm: an obstacle, the floor (arms that
  are not planar), or two of its own links (self-collision on, and a pair
  of links that are not neighbours: the planar 2R has none). Points farther
  apart than 0 m (Bullet's speculative margin) are not contacts. When the
  floor or the arm itself can touch it, they are read every tick; when
  only obstacles can, only from the tick at which the travel bound below
  says the arm can have reached one (every tick while it is that close).
* **Clearance** (``getClosestPoints``) costs 3 us per obstacle for the 2R
  and up to 40 us for the mesh links of the iiwa, as much as a whole tick.
  So each obstacle is measured only when its minimum could have changed.
  :func:`travel_bound` adds up, tick by tick, how far any point of the arm
  can have moved (each joint's speed times its lever arm, the farthest
  the arm reaches beyond that joint's axis, with a margin for tracking
  error). A query that finds the obstacle at distance ``d`` above the best
  distance so far ``b`` means nothing changes until the arm can have
  travelled ``d - b``; one that finds nothing within ``b +``
  :data:`NEAR_CLEARANCE` waits until it can have travelled that far. While
  the arm closes in, that is every tick; while it moves away or slows down
  in a blend, rarely. So below :data:`NEAR_CLEARANCE` the minimum is the
  one measured every tick (tested); farther away the distance matters less
  and is sampled instead, at least every :data:`CLEARANCE_EVERY` ticks and
  from the tick the arm can have come within ``NEAR_CLEARANCE``. A contact
  is never missed, as contacts are read whenever one is possible.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
import pybullet

from .log import Contact

__all__ = ["CLEARANCE_EVERY", "CLEARANCE_RANGE", "NEAR_CLEARANCE", "ContactMonitor", "travel_bound"]

#: Obstacles farther than this (m) report an infinite clearance.
CLEARANCE_RANGE = 5.0
#: Below this clearance (m) the minimum is exact to the tick; a query also
#: looks this far beyond the best distance so far.
NEAR_CLEARANCE = 0.1
#: Farther away, every obstacle is still measured at least every this many
#: ticks (50 ms at the 5 ms servo period).
CLEARANCE_EVERY = 10
#: Safety factor on the planned joint speeds: under physics the arm may
#: run a little ahead of its setpoints.
SPEED_MARGIN = 1.25


def travel_bound(qd, lever_arms, dt: float) -> np.ndarray:
    """How far (m) any point of the arm can have moved from tick 0 to each tick ``(N,)``.

    Joint j turning at ``|qd_j|`` moves a point at most ``lever_arms[j]``
    from its axis at ``|qd_j| * lever_arms[j]``; over a tick the faster
    of its two ends counts, and the sum over joints, times
    :data:`SPEED_MARGIN`, bounds every point.
    """
    speed = np.abs(np.asarray(qd, dtype=float)) @ np.asarray(lever_arms, dtype=float)
    per_tick = np.maximum(speed[1:], speed[:-1]) * (SPEED_MARGIN * float(dt))
    return np.concatenate([[0.0], np.cumsum(per_tick)])


class ContactMonitor:
    """Collects contacts and clearance for one run.

    The servo loop itself reads the contacts after every tick into
    :attr:`touched` and calls :meth:`measure_clearance` when
    :attr:`next_tick` comes (inline: a method call per tick would cost as
    much as the query); :meth:`contacts` and :meth:`clearance` sum up.
    """

    def __init__(
        self,
        client_id: int,
        arm,
        obstacles,
        plane: int,
        *,
        travel: np.ndarray,
        only_obstacles: bool = False,
        clearance: bool = True,
    ):
        self._cid = client_id
        self._arm = arm
        self._obstacles = tuple(obstacles)
        self._plane = plane
        self.touched: list[tuple[int, tuple]] = []
        self.best = {ob: float("inf") for ob in self._obstacles}
        self.best_tick = {ob: 0 for ob in self._obstacles}
        self._travel = np.asarray(travel, dtype=float)  # travel_bound of the run
        self._due = {ob: 0 for ob in self._obstacles}
        #: The next tick at which clearance is measured (the loop updates it; never without ``clearance``).
        self.measures_clearance = bool(clearance)
        self.next_tick = 0 if self._obstacles and clearance else float("inf")
        # Only obstacles can touch the arm (no floor in reach, no self-collision):
        # contacts need reading only from the tick an obstacle can have been
        # reached, which only the clearance queries can tell.
        self._only_obstacles = bool(only_obstacles) and bool(self._obstacles) and self.measures_clearance
        self._touch = {ob: 0 for ob in self._obstacles}
        #: The next tick at which contacts must be read (0: every tick).
        self.next_contact = 0

    def measure_clearance(self, k: int) -> int:
        """Measure the obstacles that are due at tick ``k``; return the next tick any one is due."""
        closest, body, cid, due, best = pybullet.getClosestPoints, self._arm.body, self._cid, self._due, self.best
        travel = self._travel
        for ob, tick in due.items():
            if k < tick:
                continue
            b = best[ob]
            radius = min(b + NEAR_CLEARANCE, CLEARANCE_RANGE)
            points = closest(body, ob, radius, physicsClientId=cid)
            if points:
                d = min(p[8] for p in points)
                if d < b:
                    best[ob], self.best_tick[ob], b = d, k, d
            else:
                d = radius  # at least
            exact = int(travel.searchsorted(travel[k] + d - b))  # before this tick the minimum cannot change
            if b >= NEAR_CLEARANCE and d >= NEAR_CLEARANCE:
                # far away: sample at least every CLEARANCE_EVERY ticks, and from the tick it can have come near
                exact = max(exact, min(k + CLEARANCE_EVERY, int(travel.searchsorted(travel[k] + d - NEAR_CLEARANCE))))
            due[ob] = max(k + 1, exact)
            if self._only_obstacles:
                self._touch[ob] = max(k + 1, int(travel.searchsorted(travel[k] + d))) if d > 0.0 else k + 1
        if self._only_obstacles:
            self.next_contact = min(self._touch.values())
        return min(due.values())

    # ------------------------------------------------------------ summary
    def _kind(self, other: int) -> str:
        if other == self._arm.body:
            return "self"
        if other == self._plane:
            return "ground"
        return "obstacle"

    def _touching(self):
        """``(tick, kind, other body, arm link, other link, point)`` of every point really in contact."""
        body = self._arm.body
        for k, points in self.touched:
            for p in points:
                if p[8] > 0.0:  # speculative point, not touching yet
                    continue
                # PyBullet may list the arm as either body of a point
                other, link, other_link = (p[2], p[3], p[4]) if p[1] == body else (p[1], p[4], p[3])
                kind = self._kind(other)
                if kind == "self" and link > other_link:
                    link, other_link = other_link, link
                yield k, kind, other, link, other_link, p

    def contacts(self, t) -> tuple[Contact, ...]:
        """The touching pairs of the run, first contact first (obstacle contacts also lower the clearance)."""
        pairs: dict[tuple, list] = {}
        for k, kind, other, link, other_link, p in self._touching():
            entry = pairs.setdefault((kind, other, link, other_link), [k, k, set(), 0.0, 0.0])
            entry[1] = k
            entry[2].add(k)
            entry[3] = max(entry[3], -p[8])
            entry[4] = max(entry[4], p[9])
            if kind == "obstacle" and p[8] < self.best.get(other, float("inf")):
                self.best[other], self.best_tick[other] = p[8], k
        names = self._arm.link_names
        found = []
        for (kind, other, link, other_link), (first, last, ticks, depth, force) in pairs.items():
            other_name = names.get(other_link, "") if kind == "self" else ""
            link_name = names.get(link, str(link))
            found.append(
                Contact(kind, other, link_name, other_name, float(t[first]), float(t[last]), len(ticks), depth, force)
            )
        return tuple(sorted(found, key=lambda c: (c.t_first, c.kind, c.body, c.link, c.other_link)))

    def clearance(self, t) -> tuple[MappingProxyType[int, float], MappingProxyType[int, float]]:
        """Obstacle id -> smallest distance, and obstacle id -> when (call after :meth:`contacts`); empty without ``clearance``."""
        if not self.measures_clearance:
            return MappingProxyType({}), MappingProxyType({})
        distance = {ob: float(d) for ob, d in self.best.items()}
        when = {ob: float(t[self.best_tick[ob]]) for ob in self._obstacles}
        return MappingProxyType(distance), MappingProxyType(when)
