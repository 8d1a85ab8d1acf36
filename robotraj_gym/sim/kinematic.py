"""Ideal tracking: setpoints applied kinematically, no dynamics (``physics=False`` of the envs).

A :class:`KinematicRun` is a drop-in for the servo loop's
:class:`~robotraj_gym.sim._loop.ServoRun`: at every servo tick the joints are
*set* to the desired position and velocity (``resetJointStatesMultiDof``,
one call for all joints), PyBullet's collision detection is run on that pose
(``performCollisionDetection``, no physics step), and the simulator's own
:class:`~robotraj_gym.sim._monitor.ContactMonitor` reads contacts and
clearance exactly as it does after a physics tick. So the
:class:`~robotraj_gym.sim.ExecutionLog` is built by the same
:meth:`Simulator.finish <robotraj_gym.sim.Simulator.finish>` and reads the
same way; only ``q == q_des`` and ``qd == qd_des`` (ideal tracking, tracking
error zero) and the torques differ:

* ``torques=False`` (default): zero torques, the cheapest run;
* ``torques=True``: the torque the ideal motion needs at every tick, from
  PyBullet's inverse dynamics ``tau = ID(q_des, qd_des, qdd_des)``, *not*
  clipped, so ``ExecutionLog.saturation`` tells how often the plan asks for
  more than the effort limits.

Collision policy: every tick is checked (the same fine check as the physics
loop: contacts after the pose is set). It is cheap because nothing is
simulated: setting 7 joints costs about 4 us, collision detection about
6 us and reading the contacts 1 us for the KUKA iiwa, against about 42 us
for one physics tick. Clearance follows the monitor's policy (each obstacle
asked only when its minimum could have changed, given how fast the arm can
move: see :mod:`robotraj_gym.sim._monitor`).

Because the pose jumps from setpoint to setpoint, a penetration is reported
as it is, never pushed out: ``Contact.max_penetration`` is the geometric
overlap of the desired pose.
"""

from __future__ import annotations

import time

import numpy as np
import pybullet

from .log import ExecutionLog
from .setpoints import setpoints

__all__ = ["KINEMATIC_CONTROL", "KinematicRun", "execute_kinematic", "link_pair_distances", "probe_pose"]

#: The ``control`` label of a kinematic run in its :class:`ExecutionLog`.
KINEMATIC_CONTROL = "kinematic"


class KinematicRun:
    """One kinematic execution in progress, with the interface of the servo loop's run.

    ``advance(stop)`` poses the arm at the setpoints of ticks ``done ..
    stop - 1`` and checks each pose; :meth:`Simulator.finish` then builds
    the log from :meth:`arrays`.
    """

    control = KINEMATIC_CONTROL

    def __init__(self, sim, samples, *, torques: bool = False):
        self.arm = sim.arm
        self.cid = sim.client._client
        self.samples = samples
        self.n_ticks = samples.t.size
        has_monitor = bool(sim.obstacles) or sim.self_collision
        self.monitor = sim.contact_monitor(samples) if has_monitor else None
        self.torques = bool(torques)
        self._q = samples.q.tolist()
        self._qd = samples.qd.tolist()
        self._tau = np.zeros(samples.q.shape)
        self.done = 0
        self.advance(1)  # tick 0: the arm starts at the first setpoint

    def advance(self, stop: int) -> None:
        """Pose and check ticks ``done .. stop - 1``."""
        stop = min(stop, self.n_ticks)
        if stop <= self.done:
            return
        body, joints, cid = self.arm.body, self.arm.joints, self.cid
        reset, detect, contacts = (
            pybullet.resetJointStatesMultiDof,
            pybullet.performCollisionDetection,
            pybullet.getContactPoints,
        )
        monitor = self.monitor
        next_clearance = 0 if monitor is None else monitor.next_tick
        next_contact = 0 if monitor is None else monitor.next_contact
        q, qd = self._q, self._qd
        for k in range(self.done, stop):
            reset(body, joints, [[v] for v in q[k]], [[v] for v in qd[k]], physicsClientId=cid)
            if monitor is not None:
                # the servo loop's reading of contacts, on a posed instead of a stepped arm
                if k >= next_contact:
                    detect(cid)
                    points = contacts(body, -1, -2, -2, cid)
                    if points:
                        monitor.touched.append((k, points))
                if k >= next_clearance:
                    next_clearance = monitor.measure_clearance(k)
                    next_contact = monitor.next_contact
        if monitor is not None:
            monitor.next_tick, monitor.next_contact = next_clearance, next_contact
        if self.torques:
            self._inverse_dynamics(self.done, stop)
        self.done = stop

    def _inverse_dynamics(self, start: int, stop: int) -> None:
        arm, cid = self.arm, self.cid
        slots = arm.dof_slots()
        n_dof = len(arm.all_dof_positions([0.0] * arm.n_joints))
        dynamics = pybullet.calculateInverseDynamics
        qdd = self.samples.qdd
        for k in range(start, stop):
            vel, acc = [0.0] * n_dof, [0.0] * n_dof
            for slot, v, a in zip(slots, self._qd[k], qdd[k].tolist(), strict=True):
                vel[slot], acc[slot] = v, a
            tau = dynamics(arm.body, arm.all_dof_positions(self._q[k]), vel, acc, physicsClientId=cid)
            self._tau[k] = [tau[slot] for slot in slots]

    def finish(self) -> None:
        """Leave the arm at rest where the run stopped (no motors were involved)."""
        if self.done:
            last = self._q[self.done - 1]
            pybullet.resetJointStatesMultiDof(
                self.arm.body, self.arm.joints, [[v] for v in last], [[0.0]] * len(last), physicsClientId=self.cid
            )

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ideal tracking: the measured motion is the desired one."""
        rows = self.done
        return np.array(self.samples.q[:rows]), np.array(self.samples.qd[:rows]), self._tau[:rows].copy()


def execute_kinematic(sim, program, *, torques: bool = False) -> ExecutionLog:
    """Run ``program`` on ``sim`` kinematically and return its :class:`ExecutionLog`.

    ``program`` is anything :meth:`Simulator.execute` takes. The arm starts
    at the program's first setpoint; the simulator's physics is never
    stepped, so dynamic bodies other than the arm stay where they are.
    """
    started = time.perf_counter()
    samples = setpoints(program, sim.servo_dt, sim.n_joints)
    sim.reset(samples.q[0])
    run = KinematicRun(sim, samples, torques=torques)
    run.advance(run.n_ticks)
    return sim.finish(run, started)


# ------------------------------------------------------------------ poses
def pose_contacts(sim, q) -> list[tuple[str, str]]:
    """``(kind, link name)`` of everything the arm touches when posed at ``q`` (no physics step).

    ``kind`` is ``"obstacle"``, ``"self"`` or ``"ground"``, as in
    :class:`~robotraj_gym.sim.Contact`. The arm is left at ``q``, at rest.
    """
    sim.reset(q)
    return [(kind, sim.arm.link_names.get(link, str(link))) for kind, _, link, _, _ in _touching(sim)]


def _touching(sim) -> list[tuple[str, int, int, int, float]]:
    """``(kind, other body, link, other link, depth)`` of every point in contact with the arm as posed now.

    Collision detection runs first (no physics step); points farther apart
    than 0 m (Bullet's speculative margin) are not contacts. ``link`` is the
    arm's link of the point, ``depth`` >= 0 (m).
    """
    cid, body = sim.client._client, sim.body
    pybullet.performCollisionDetection(cid)
    found = []
    for p in pybullet.getContactPoints(body, -1, -2, -2, cid):
        if p[8] > 0.0:
            continue
        other, link, other_link = (p[2], p[3], p[4]) if p[1] == body else (p[1], p[4], p[3])
        kind = "self" if other == body else ("ground" if other == sim.plane else "obstacle")
        found.append((kind, other, link, other_link, -p[8]))
    return found


def resting_links(sim) -> frozenset[str]:
    """Names of the links that touch the floor at ``home`` (a fixed base standing on it): not collisions."""
    return frozenset(link for kind, link in pose_contacts(sim, sim.robot.home) if kind == "ground")


def link_positions(sim, q) -> np.ndarray:
    """World positions ``(L, 3)`` of the arm's link frames (base excluded) at ``q``; the arm is left there."""
    sim.reset(q)
    links = [link for link in sim.arm.link_names if link >= 0]
    states = sim.client.getLinkStates(sim.body, links, computeForwardKinematics=1)
    return np.array([s[4] for s in states])


def probe_pose(sim, q, obstacles=(), radius: float = 0.0):
    """What one tick of a kinematic run sees at the pose ``q``: touching points and obstacle distances.

    Returns ``(contacts, distances)``: ``contacts`` lists ``(kind, other
    body, link, other link, depth)`` of every point really in contact (as
    the contact monitor reads them: ``kind`` ``"obstacle"``, ``"self"`` or
    ``"ground"``, PyBullet link indices, a self pair lowest link first,
    depth >= 0 in m); ``distances`` the smallest ``getClosestPoints``
    distance to each body of ``obstacles`` within ``radius`` (``inf`` when
    nothing is that close). The arm is left at ``q``, at rest.
    """
    cid, body, arm = sim.client._client, sim.body, sim.arm
    pybullet.resetJointStatesMultiDof(
        body, arm.joints, [[float(v)] for v in q], [[0.0]] * len(arm.joints), physicsClientId=cid
    )
    contacts = [
        (kind, other, min(link, other_link), max(link, other_link), depth)
        if kind == "self"
        else (kind, other, link, other_link, depth)
        for kind, other, link, other_link, depth in _touching(sim)
    ]
    distances = []
    for ob in obstacles:
        points = pybullet.getClosestPoints(body, ob, radius, physicsClientId=cid)
        distances.append(min((p[8] for p in points), default=float("inf")))
    return contacts, distances


def link_pair_distances(sim, qs, pairs, radius: float) -> np.ndarray:
    """``(N, P)``: PyBullet's distance between the arm's own links of each pair at each pose of ``qs``.

    ``pairs`` are PyBullet link index pairs; a pair farther apart than
    ``radius`` reads ``radius``. The arm is left at the last pose, at rest.
    """
    cid, body, arm = sim.client._client, sim.body, sim.arm
    zero = [[0.0]] * len(arm.joints)
    out = np.full((len(qs), len(pairs)), float(radius))
    for i, q in enumerate(np.asarray(qs, dtype=float).tolist()):
        pybullet.resetJointStatesMultiDof(body, arm.joints, [[v] for v in q], zero, physicsClientId=cid)
        for j, (a, b) in enumerate(pairs):
            points = pybullet.getClosestPoints(body, body, radius, a, b, physicsClientId=cid)
            if points:
                out[i, j] = min(p[8] for p in points)
    return out
