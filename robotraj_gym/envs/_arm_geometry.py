"""ViaPointArm's motions checked with capsules: conservative for obstacles and the floor, PyBullet for self contacts.

:meth:`~robotraj_gym.robots.capsules.ArmCapsules.path_check` evaluates the
outer capsules (which contain PyBullet's hulls) at every ``stride``-th servo
tick and refines between them where the travel bound says a contact or an
obstacle's minimum could hide. The verdict of :func:`analytic_log` is
**conservative**:

* an obstacle or the floor is reported touched at every tick where an
  outer capsule touches it, so no contact PyBullet's kinematic run
  (:func:`~robotraj_gym.sim.kinematic.execute_kinematic`) reports is missed
  and the first contact is never later than its; a contact may be reported
  while PyBullet's meshes are still apart by up to the outer capsules'
  looseness (``CLEARANCE_TOL`` of ``tests/test_arm_analytic.py``), and its
  depth is the outer capsules' (an overestimate by as much);
* self contacts are PyBullet's: the arm alone is posed and read
  (:func:`~robotraj_gym.sim.kinematic.probe_pose`) at the ticks where the
  outer capsules of a self pair touch; link pairs the capsules cannot
  separate at ``home`` (the iiwa's links 5 and 7) are bounded by a table of
  PyBullet's distance over the (at most two) joints between them, measured
  once per process; where it cannot rule a tick out, PyBullet measures every
  32nd such tick, bounded in between by how fast those joints turn (measured
  again wherever that bound reaches zero, up to the first touching tick);
  the ticks are probed in order, up to the first self contact PyBullet finds;
* contacts are looked for up to the first one (after it the verdict and
  the first contact are known); the clearance per obstacle is a lower
  bound of the outer capsules' minimum, within :data:`TOLERANCE` of it
  below :data:`NEAR`: never above PyBullet's minimum, and below it by at
  most the looseness plus :data:`TOLERANCE`.

:meth:`ArmGeometry.classify` decides the reference straight move for the
generator: blocked when the inner capsules (inside the hulls) penetrate an
obstacle by the margin, free when the outer ones clear every obstacle by
it and neither the floor nor (PyBullet's) self contact is touched; so a
decided verdict is PyBullet's. :meth:`ArmGeometry.collides` (the witness)
says False only when PyBullet's kinematic run surely touches nothing.

Obstacles never reach PyBullet here: only the arm alone is asked.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ..robots.capsules import ArmCapsules, Obstacles
from ..sim.kinematic import KINEMATIC_CONTROL, link_pair_distances, probe_pose
from ..sim.log import Contact, ExecutionLog

__all__ = ["NEAR", "TOLERANCE", "ArmGeometry", "MoveVerdict"]

#: Clearances below this (m) are exact to the outer capsules (the contact monitor's NEAR_CLEARANCE).
NEAR = 0.1
#: A clearance below :data:`NEAR` is found to this (m) of the outer capsules' minimum (a bound: never above it).
TOLERANCE = 0.002
_PAIR_STRIDE = 32
_PAIR_RADIUS = 0.2
# a pair's table: PyBullet's distance on a grid over the (at most two) joints between its links, each cell
# bounded by the travel to its nearest grid point; the grid is that fine (m of travel per joint)
_TABLE_SLACK = 0.0075
_TABLE_JOINTS = 2
_TABLE_LEVELS = 3  # the coarse grid, then twice finer, twice again, where the coarser cells' bounds reach zero
_TABLE_POINTS = 8000  # PyBullet queries at most for one table (the finer levels stop when they would exceed it)


@dataclass(frozen=True)
class MoveVerdict:
    """How the straight reference move came out: per obstacle ``lower``/``upper`` bounds of PyBullet's minimum.

    ``state`` ``"blocked"``, ``"free"`` (both decided by at least the
    margin, nothing else touched), ``"undecided"`` (surely not decided
    that way) or ``"doubt"`` (the bounds straddle the margin: ask PyBullet).
    """

    state: str
    lower: np.ndarray
    upper: np.ndarray
    clearance: np.ndarray
    tick: np.ndarray


class ArmGeometry:
    """Capsule checks of one arm (plain numpy: safe to copy and pickle; the simulator is passed in)."""

    def __init__(self, model: ArmCapsules, sim, resting: frozenset[str]):
        self.model = model
        self.resting = frozenset(resting)
        self.names = dict(sim.arm.link_names)
        links = model.capsule_links
        self._floor_caps = np.flatnonzero(model.moving & np.array([name not in self.resting for name in links]))
        index = model.capsule_link_index
        pairs = sorted(
            {(int(min(index[a], index[b])), int(max(index[a], index[b]))) for a, b in model.self_pairs_dropped}
        )
        home = link_pair_distances(sim, [model.home], pairs, _PAIR_RADIUS)[0] if pairs else np.zeros(0)
        # pairs PyBullet already finds touching at home are filtered out of its self-collision
        self._pairs = [pair for pair, d in zip(pairs, home.tolist(), strict=True) if d > 0.0]
        # how fast each pair can close in: the joints that move one link of the pair and not the other
        lever = np.zeros((model.n_joints, len(self._pairs)))
        for p, (a, b) in enumerate(self._pairs):
            ka, kb = np.flatnonzero(index == a), np.flatnonzero(index == b)
            reach_a = (model.lever_arms[:, ka] + model.outer_radius[ka]).max(axis=1) * (
                model.lever_arms[:, ka] > 0
            ).any(axis=1)
            reach_b = (model.lever_arms[:, kb] + model.outer_radius[kb]).max(axis=1) * (
                model.lever_arms[:, kb] > 0
            ).any(axis=1)
            alone = (reach_a > 0) != (reach_b > 0)
            lever[:, p] = np.where(alone, reach_a + reach_b, 0.0)
        self._pair_lever = lever
        self._tables = [self._pair_table(sim, p) for p in range(len(self._pairs))]

    def _pair_table(self, sim, p: int) -> _PairTable | None:
        """Pair ``p``'s table (see :class:`_PairTable`), or None when the pair has more joints between its links."""
        joints = np.flatnonzero(self._pair_lever[:, p] > 0.0)
        if not 0 < joints.size <= _TABLE_JOINTS:
            return None
        key = (self.model.arm_name, self._pairs[p], tuple(joints.tolist()))
        if key not in _TABLES:
            _TABLES[key] = _PairTable.measure(sim, self.model.home, self._pairs[p], joints, self._pair_lever[joints, p])
        return _TABLES[key]

    def _table_lower(self, q: np.ndarray) -> np.ndarray:
        """``(N, P)``: each pair's table bound at the poses ``q`` (-inf for a pair without a table)."""
        out = np.full((len(q), len(self._pairs)), -np.inf)
        for p, table in enumerate(self._tables):
            if table is not None:
                out[:, p] = table.lower(q)
        return out

    # ---------------------------------------------------------------- parts
    def endpoints_clear(self, qs: np.ndarray, shapes: Obstacles) -> bool:
        """No obstacle within the outer capsules at any of the poses ``qs`` (conservative: may say no wrongly)."""
        return not (len(shapes) and bool(self.model.touches(np.asarray(qs, dtype=float), shapes).any()))

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """World origins ``(L, 3)`` of the arm's link frames (base excluded) at ``q``: numpy FK."""
        return self.model.link_frames(q)[1][1:]

    def _pair_doubt(self, sim_of: Callable, q: np.ndarray) -> np.ndarray:
        """``(N,)`` ticks where a link pair the capsules cannot check may touch (PyBullet, travel bound between).

        Each pair's table bound rules most ticks out; the others are measured
        in PyBullet up to the first touching one (those after it are left in doubt).
        """
        n = len(q)
        doubt = np.zeros(n, dtype=bool)
        if not self._pairs:
            return doubt
        table = self._table_lower(q)
        # only ticks whose table bound reaches zero are looked at: PyBullet at every 32nd of them (and the last)
        wanted = (table <= 0.0).any(axis=1)
        if not wanted.any():
            return doubt
        sim = sim_of(False)
        cum = np.concatenate(
            [np.zeros((1, len(self._pairs))), np.cumsum(np.abs(np.diff(q, axis=0)) @ self._pair_lever, axis=0)]
        )
        candidates = np.flatnonzero(wanted)
        index = np.unique(np.r_[candidates[::_PAIR_STRIDE], candidates[-1]])
        values = np.full((n, len(self._pairs)), np.nan)
        values[index] = link_pair_distances(sim, q[index], self._pairs, _PAIR_RADIUS)
        done = np.zeros(n, dtype=bool)
        done[index] = True
        while True:
            known = np.flatnonzero(done)
            nxt = np.minimum(np.searchsorted(known, np.arange(n)), known.size - 1)
            prv = np.maximum(np.searchsorted(known, np.arange(n), side="right") - 1, 0)
            bound = np.maximum(
                values[known[prv]] - np.abs(cum - cum[known[prv]]), values[known[nxt]] - np.abs(cum[known[nxt]] - cum)
            )
            bound = np.maximum(bound, table)
            touching = done & (values <= 0.0).any(axis=1)
            # contacts matter up to the first (the caller probes in order): ticks after a touching one stay in doubt
            first = int(np.argmax(touching)) if touching.any() else n
            todo = np.flatnonzero((bound <= 0.0).any(axis=1) & ~done & (np.arange(n) < first))
            if not todo.size:
                break
            values[todo] = link_pair_distances(sim, q[todo], self._pairs, _PAIR_RADIUS)
            done[todo] = True
        return touching | (~done & (bound <= 0.0).any(axis=1))

    # ------------------------------------------------------------- a whole run
    def _self_contacts(self, q: np.ndarray, ticks: np.ndarray, sim_of: Callable) -> dict[int, list[tuple]]:
        """PyBullet's self contacts at ``ticks`` (the arm alone posed there): ``{tick: [(kind, key, link, other, depth)]}``.

        The ticks are probed in order up to the first with a self contact (contacts matter up to the first one).
        """
        found: dict[int, list[tuple]] = {}
        if not ticks.size:
            return found
        sim = sim_of(False)
        for k in np.sort(ticks).tolist():
            contacts, _ = probe_pose(sim, q[k])
            hits = [
                ("self", -1, self.names.get(link, str(link)), self.names.get(other_link, ""), depth)
                for kind, _, link, other_link, depth in contacts
                if kind == "self"
            ]
            if hits:
                found[k] = hits
                break
        return found

    def run(self, q: np.ndarray, shapes: Obstacles, sim_of: Callable, *, stop: bool = False, ends=None):
        """Contacts and clearance per obstacle of the poses ``q (N, n)``, the outer capsules' verdict (see the module).

        ``sim_of(obstacles: bool)`` returns the simulator (only the arm alone
        is ever asked here: ``sim_of(False)``). Returns ``(check, hits)``:
        the :class:`~robotraj_gym.robots.capsules.PathCheck` and per tick
        with a contact a list of ``(kind, key, link name, other link name,
        depth)`` (obstacles keyed by slot), up to and including the first
        contact tick, plus each obstacle's deepest tick. ``ends``: the outer
        segment ends of every tick of ``q``, when already made.
        """
        model, fc = self.model, self._floor_caps
        check = model.path_check(q, shapes, floor_caps=fc, near=NEAR, tol=TOLERANCE, stop=stop, ends=ends)
        obstacle, floor, pair = check.contact_ticks(fc)
        ticks = check.ticks
        links = model.capsule_links
        capsule_first = int(ticks[obstacle | floor][0]) if (obstacle | floor).any() else len(q)
        # self contacts: PyBullet where the capsules of a pair may touch, and the pairs they cannot check
        doubt = ticks[pair & (ticks <= capsule_first)]
        extra = np.flatnonzero(self._pair_doubt(sim_of, q[: capsule_first + 1])) if self._pairs else np.zeros(0, int)
        hits: dict[int, list[tuple]] = self._self_contacts(q, np.union1d(doubt, extra).astype(int), sim_of)
        first = min([capsule_first, *hits])
        keep = (ticks <= first) | np.isin(ticks, check.best_tick)
        for e in np.flatnonzero(keep & (obstacle | floor)).tolist():
            k = int(ticks[e])
            row = hits.setdefault(k, [])
            values = check.outer[e]  # (K, M)
            for j in np.flatnonzero((values <= 0.0).any(axis=0)).tolist():
                c = int(values[:, j].argmin())
                row.append(("obstacle", j, links[c], "", max(0.0, -float(values[c, j]))))
            for c in fc[check.floor[e, fc] <= 0.0].tolist():
                row.append(("ground", -1, links[c], "", max(0.0, -float(check.floor[e, c]))))
        return check, hits

    def collides(self, q: np.ndarray, shapes: Obstacles, sim_of: Callable) -> bool:
        """May a kinematic run through ``q`` touch anything (conservative: outer capsules, self pairs included)?

        False only when PyBullet's kinematic run surely touches nothing: the
        outer capsules clear every obstacle, the floor and each other at
        every tick, and the link pairs the capsules cannot check are clear
        in PyBullet.
        """
        check = self.model.path_check(q, shapes, floor_caps=self._floor_caps, near=NEAR, tol=TOLERANCE, stop=True)
        if check.stopped:
            return True
        if any(part.any() for part in check.contact_ticks(self._floor_caps)):
            return True
        if self._pairs:
            extra = np.flatnonzero(self._pair_doubt(sim_of, q))
            if self._self_contacts(q, extra, sim_of):
                return True
        return False

    def classify(self, q: np.ndarray, shapes: Obstacles, sim_of: Callable, margin: float, ends=None) -> MoveVerdict:
        """The reference move through ``q`` by the decision rule (see :class:`MoveVerdict`).

        ``lower``: the outer capsules' bound (PyBullet's minimum is at least
        this); ``upper``: the inner capsules' smallest clearance at the ticks
        where the outer ones penetrate by the margin (PyBullet's minimum is
        at most this; +inf where there are none).
        """
        check, hits = self.run(q, shapes, sim_of, ends=ends)
        m = len(shapes)
        lower = check.lower
        upper = np.full(m, np.inf)
        deep = check.ticks[(check.outer.min(axis=1) <= -margin).any(axis=1)] if m else np.zeros(0, int)
        if deep.size:
            upper = self.model.inner_clearance(q[deep], shapes).min(axis=0)
        surely_in, surely_out = upper <= -margin, lower >= margin
        if not np.all(surely_in | surely_out):
            state = "doubt"
        elif surely_in.any():
            state = "blocked"
        elif any(kind == "self" for found in hits.values() for kind, *_ in found):
            state = "undecided"  # PyBullet's own verdict: the arm touches itself
        elif any(found for found in hits.values()):
            state = "doubt"  # the outer capsules touch the floor: PyBullet may not
        else:
            state = "free"
        tick = check.best_tick if m else np.zeros(0, dtype=np.intp)
        return MoveVerdict(state, lower, upper, np.minimum(check.best, check.lower + TOLERANCE), tick)


class _PairTable:
    """A lower bound of PyBullet's distance between two of the arm's links over the joints between them.

    Only the joints between the two links change their distance (the
    others move both alike), so PyBullet's distance at a grid point (every
    other joint at home), less the travel to the poses nearest that grid
    point (half a step per joint, times the joint's ``lever``), bounds the
    distance below in every pose nearest it. The grid is coarse (about
    :data:`_TABLE_SLACK` of travel per joint), then twice finer in the cells
    whose bound reaches zero, and so on (:data:`_TABLE_LEVELS`). The levels
    are merged into the finest grid: a fine cell holds the best of each
    level's smallest bound over the cells it meets (``-inf`` outside the joint limits).
    """

    def __init__(self, joints: np.ndarray, low: np.ndarray, step: np.ndarray, bound: np.ndarray):
        self.joints, self.low, self.step, self.bound = joints, low, step, bound
        self._shape = np.array(bound.shape)
        self._scale = 1.0 / np.where(step > 0, step, 1.0)

    @classmethod
    def measure(cls, sim, home, pair: tuple[int, int], joints: np.ndarray, lever: np.ndarray) -> _PairTable:
        """The table of PyBullet link pair ``pair`` over ``joints`` (measured with ``sim``; the arm is left at home)."""
        lo, hi = np.asarray(sim.robot.joint_limits, dtype=float)[joints].T
        counts = np.ceil((hi - lo) * lever / (2.0 * _TABLE_SLACK)).astype(int) + 1
        step = (hi - lo) / np.maximum(counts - 1, 1)
        merged = np.full(tuple(counts), -np.inf)
        wanted = np.ones(tuple(counts), dtype=bool)
        spent = 0
        for level in range(_TABLE_LEVELS):
            if level:  # the next level's grid: each point meets the coarse cells of its neighbours
                merged, wanted = _finer(merged, np.minimum), _finer(wanted, np.logical_or)
                step = step / 2.0
            cells = np.argwhere(wanted)
            if not cells.size or spent + len(cells) > _TABLE_POINTS:
                break
            spent += len(cells)
            poses = np.tile(np.asarray(home, dtype=float), (len(cells) + 1, 1))  # home last: the arm is left there
            poses[:-1, joints] = lo + cells * step
            distance = link_pair_distances(sim, poses, [pair], _PAIR_RADIUS)[:-1, 0]
            index = tuple(cells.T)
            merged[index] = np.maximum(merged[index], distance - float((lever * step).sum()) / 2.0)
            wanted = np.zeros_like(wanted)
            wanted[index] = merged[index] <= 0.0  # measured at this level and not enough
        return cls(joints, lo, step, merged)

    def lower(self, q: np.ndarray) -> np.ndarray:
        """``(N,)``: the bound at the poses ``q (N, n)``."""
        cell = np.rint((q[:, self.joints] - self.low) * self._scale).astype(np.intp)
        inside = ((cell >= 0) & (cell < self._shape)).all(axis=1)
        value = self.bound[tuple(np.clip(cell, 0, self._shape - 1).T)]
        return np.where(inside, value, -np.inf)


def _finer(grid: np.ndarray, combine) -> np.ndarray:
    """``grid`` on a grid twice as fine: a new point between two old ones ``combine``s both (each axis in turn)."""
    for axis in range(grid.ndim):
        grid = np.moveaxis(grid, axis, 0)
        finer = np.empty((2 * grid.shape[0] - 1, *grid.shape[1:]), dtype=grid.dtype)
        finer[0::2] = grid
        finer[1::2] = combine(grid[:-1], grid[1:])
        grid = np.moveaxis(finer, 0, axis)
    return grid


_TABLES: dict[tuple, _PairTable] = {}  # per arm and pair: made once per process (a URDF's links do not change)


def analytic_log(
    geometry: ArmGeometry, sim, samples, shapes: Obstacles, sim_of: Callable, started: float
) -> ExecutionLog:
    """The :class:`ExecutionLog` of an ideal-tracking run of ``samples``, checked by ``geometry`` (keys: slots 0..M-1)."""
    q = np.asarray(samples.q, dtype=float)
    t = np.asarray(samples.t, dtype=float)
    check, hits = geometry.run(q, shapes, sim_of)
    pairs: dict[tuple, list] = {}
    for k in sorted(hits):
        for kind, key, link, other_link, depth in hits[k]:
            entry = pairs.setdefault((kind, key, link, other_link), [k, k, 0, 0.0])
            entry[1] = k
            entry[2] += 1
            entry[3] = max(entry[3], float(depth))
    contacts = tuple(
        sorted(
            (
                Contact(kind, key, link, other, float(t[first]), float(t[last]), count, depth, 0.0)
                for (kind, key, link, other), (first, last, count, depth) in pairs.items()
            ),
            key=lambda c: (c.t_first, c.kind, c.body, c.link, c.other_link),
        )
    )
    m = len(shapes)
    values = {j: float(check.lower[j]) for j in range(m)}
    when = {j: float(t[check.best_tick[j]]) for j in range(m)}
    arm = sim.arm
    return ExecutionLog(
        robot=sim.robot_name,
        control=KINEMATIC_CONTROL,
        servo_dt=sim.servo_dt,
        joint_names=sim.joint_names,
        t=t,
        q_des=np.array(samples.q),
        qd_des=np.array(samples.qd),
        qdd_des=np.array(samples.qdd),
        q=np.array(samples.q),
        qd=np.array(samples.qd),
        torque=np.zeros_like(q),
        effort_limits=np.array(arm.effort),
        joint_limits=np.array(arm.joint_limits),
        velocity_limits=np.array(arm.max_velocity),
        contacts=contacts,
        clearance=MappingProxyType(values),
        clearance_time=MappingProxyType(when),
        wall_time=time.perf_counter() - started,
    )
