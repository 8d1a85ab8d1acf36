"""Exact geometry of the simulated planar 2R arm against circular obstacles.

The simulator's 2R arm (:mod:`robotraj_gym.robots.planar2r`) has box links:
link i spans ``[0, l_i]`` along its own x axis with a square cross-section
of side :data:`~robotraj_gym.robots.planar2r.LINK_WIDTH`, centred on the
plane z = :data:`~robotraj_gym.sim.PLANAR_BASE_HEIGHT` in which the arm
turns. The envs' obstacles are spheres centred on that same plane, so

* the distance between a sphere and a link is the 2-D distance between the
  circle of the sphere's cross-section and the link's rectangle (the
  sphere's closest point to a box whose mid-plane holds its centre lies in
  that plane), and
* a penetration is never shallower in 3-D than in 2-D (pushing the sphere
  out along z needs ``r + w/2``, at least the in-plane depth), so both
  models agree on whether the bodies overlap.

So :func:`link_clearance` is what PyBullet's ``getClosestPoints`` reports
for the same bodies, to within its solver tolerance (measured below 0.5 mm)
while they are apart; once they overlap, the depth reported here is the
in-plane one, and PyBullet's narrowphase reports depths of its own (larger,
measured up to 7 cm more for deep overlaps),
and the envs can check a 2R motion tick by tick without PyBullet. The
margins the scenario generator keeps (:data:`DECISION_MARGIN`) are far
larger than that tolerance, so both models agree on every generated
episode's straight-line outcome.
"""

from __future__ import annotations

import dataclasses
import time
from types import MappingProxyType

import numpy as np

from ..robots.planar2r import LINK_WIDTH
from ..sim.log import Contact, ExecutionLog

__all__ = [
    "DECISION_MARGIN",
    "analytic_log",
    "clearance_along",
    "clearance_minima",
    "line_samples_for",
    "link_clearance",
    "straight_line",
    "with_planar_clearance",
]

#: Generated episodes keep the straight joint-space move at least this far
#: (m) from the collision boundary: a blocked episode's straight move
#: penetrates an obstacle by at least this much, a free one clears every
#: obstacle by at least this much.
DECISION_MARGIN = 0.03

_HALF_WIDTH = 0.5 * LINK_WIDTH


def _rectangle_distance(local_x: np.ndarray, local_y: np.ndarray, length: float) -> np.ndarray:
    """Signed distance from points (link frame) to the link's rectangle ``[0, L] x [-w/2, w/2]``.

    With ``mx = max(-x, x - L)`` and ``ay = |y| - w/2``: outside, the
    Euclidean distance to the rectangle, ``hypot(max(mx, 0), max(ay, 0))``;
    inside (both negative), minus the depth, ``max(mx, ay)``.
    """
    mx = np.maximum(-local_x, local_x - length)
    ay = np.abs(local_y) - _HALF_WIDTH
    return np.hypot(np.maximum(mx, 0.0), np.maximum(ay, 0.0)) + np.minimum(np.maximum(mx, ay), 0.0)


def link_clearance(q: np.ndarray, centers: np.ndarray, radii: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """Signed distance ``(N, M, 2)`` from each link to each circle, for configurations ``q`` ``(N, 2)``.

    Negative values are penetration depths. ``centers`` is ``(M, 2)`` (m,
    in the arm's plane, base at the origin), ``radii`` ``(M,)``.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    a1 = q[:, :1]
    a2 = a1 + q[:, 1:2]
    c1, s1, c2, s2 = np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2)
    cx, cy = centers[:, 0], centers[:, 1]
    # link 1 from the base
    d1 = _rectangle_distance(cx * c1 + cy * s1, -cx * s1 + cy * c1, l1)
    # link 2 from the elbow
    ex, ey = cx - l1 * c1, cy - l1 * s1
    d2 = _rectangle_distance(ex * c2 + ey * s2, -ex * s2 + ey * c2, l2)
    return np.stack([d1, d2], axis=-1) - radii[:, None]


def clearance_along(q: np.ndarray, centers, radii, l1: float, l2: float) -> np.ndarray:
    """Smallest signed distance ``(N, M)`` between the arm and each circle, per configuration."""
    return link_clearance(q, centers, radii, l1, l2).min(axis=-1)


def straight_line(start: np.ndarray, goal: np.ndarray, samples: int) -> np.ndarray:
    """``samples`` configurations evenly along the straight joint-space segment (ends included)."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    return start + s * (goal - start)


def line_samples_for(start: np.ndarray, goal: np.ndarray, reach: float, resolution: float) -> int:
    """Enough samples on the segment that no point of the arm moves more than ``resolution`` (m) between two.

    A point at distance at most ``reach`` from the base moves at most
    ``reach * (|dq1| + |dq2|)`` over the segment, so
    ``ceil(reach |dq|_1 / resolution) + 1`` samples bound every gap.
    """
    sweep = reach * float(np.abs(np.asarray(goal) - np.asarray(start)).sum())
    return int(np.ceil(sweep / resolution)) + 1


# ------------------------------------------------------------ analytic runs
def clearance_minima(per_tick: np.ndarray, t: np.ndarray, keys) -> tuple[MappingProxyType, MappingProxyType]:
    """Per obstacle key, the smallest clearance of ``per_tick`` ``(N, M)`` and when, as an ExecutionLog holds them."""
    worst = per_tick.argmin(axis=0)
    clearance = {k: float(per_tick[worst[i], i]) for i, k in enumerate(keys)}
    when = {k: float(t[worst[i]]) for i, k in enumerate(keys)}
    return MappingProxyType(clearance), MappingProxyType(when)


def with_planar_clearance(log, keys, centers, radii, l1: float, l2: float):
    """``log`` with its clearance per obstacle body computed from the measured joints (exact for the 2R's circles).

    The simulator then needs no distance queries: they cost about a tenth
    of a physics run near obstacles, and the box-circle distance here is
    what PyBullet reports for these bodies to within 0.5 mm while they are
    apart (tick 0, the start, is checked as well).
    """
    clearance, when = clearance_minima(clearance_along(log.q, centers, radii, l1, l2), log.t, keys)
    return dataclasses.replace(log, clearance=clearance, clearance_time=when)


def analytic_log(samples, centers, radii, robot, *, servo_dt: float, wall_started: float, distances=None):
    """The :class:`~robotraj_gym.sim.ExecutionLog` of an ideal-tracking 2R run, checked analytically.

    Obstacle keys are the slot numbers 0..M-1 (no PyBullet bodies exist).
    Every servo tick is checked, as the simulator's contact monitor does.
    ``distances`` are :func:`link_clearance` of ``samples.q`` when the caller
    computed them already (for many runs in one call).
    """
    t, q = samples.t, samples.q
    d = link_clearance(q, centers, radii, robot.l1, robot.l2) if distances is None else distances  # (N, M, 2)
    contacts = []
    for m in range(d.shape[1]):
        for link in range(2):
            touching = d[:, m, link] < 0.0
            if touching.any():
                ticks = np.flatnonzero(touching)
                depth = float(-d[ticks, m, link].min())
                contacts.append(
                    Contact(
                        "obstacle",
                        m,
                        f"link{link + 1}",
                        "",
                        float(t[ticks[0]]),
                        float(t[ticks[-1]]),
                        int(ticks.size),
                        depth,
                        0.0,
                    )
                )
    contacts.sort(key=lambda c: (c.t_first, c.body, c.link))
    clearance, clearance_time = clearance_minima(d.min(axis=2), t, range(d.shape[1]))
    names = tuple(robot.joint_names)
    return ExecutionLog(
        robot="planar2r",
        control="kinematic",
        servo_dt=servo_dt,
        joint_names=names,
        t=t,
        q_des=q,
        qd_des=samples.qd,
        qdd_des=samples.qdd,
        q=q,
        qd=samples.qd,
        torque=np.zeros_like(q),
        effort_limits=np.array(robot.effort_limits, dtype=float),
        joint_limits=np.array(robot.joint_limits, dtype=float),
        velocity_limits=np.array(robot.velocity_limits, dtype=float),
        contacts=tuple(contacts),
        clearance=clearance,
        clearance_time=clearance_time,
        wall_time=time.perf_counter() - wall_started,
    )
