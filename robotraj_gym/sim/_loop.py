"""The servo loop of chapter section 7.5 (steps 4-7), one tick at a time.

Each tick sends the setpoint of its period to the motors, advances the
physics one servo period in ``physics_substeps`` steps, and reads the joint
state. The motor targets were computed for the whole program before the
loop (:mod:`._servo`) and converted to Python lists, the measured states are
kept as PyBullet returns them and converted to arrays once at the end, and
every PyBullet call takes positional arguments and the client id: so a tick
costs hardly more than a bare PyBullet loop.
"""

from __future__ import annotations

import gc
import itertools
from operator import itemgetter

import numpy as np
import pybullet

from ..planning import Samples

__all__ = ["CONTROL_MODES", "ServoRun"]

CONTROL_MODES = ("position", "computed_torque")


class ServoRun:
    """One execution in progress: setpoints in, measured states out.

    ``advance(stop)`` runs the ticks up to (not including) ``stop``, so a
    caller can pause between ticks to render a frame or to keep pace with
    the wall clock; ``arrays()`` turns the states into ``(q, qd, torque)``.
    """

    def __init__(
        self, client_id: int, arm, samples: Samples, commands, *, control: str, gains: dict, substeps: int, monitor=None
    ):
        self.cid = client_id
        self.arm = arm
        self.samples = samples
        self.control = control
        self.gains = gains
        self.substeps = substeps
        self.monitor = monitor
        self.n_ticks = samples.t.size  # rows: the starting state, then one per tick
        self.states: list = [None] * self.n_ticks
        self.states[0] = pybullet.getJointStates(arm.body, arm.joints, client_id)
        self.commanded: list | None = None
        self._commands = commands
        self.done = 1  # row 0 is the state the run started from
        if control == "computed_torque":
            self.commanded = [[0.0] * arm.n_joints] + [None] * (self.n_ticks - 1)
            self._release_motors()
        else:
            arm.install_velocity_limits()

    def advance(self, stop: int) -> None:
        """Run ticks ``done .. stop - 1``.

        The cyclic garbage collector is paused meanwhile: every tick keeps a
        few tuples of joint states (acyclic, freed by reference counting
        anyway), and a full collection triggered by them in a large process
        would cost more than hundreds of ticks.
        """
        stop = min(stop, self.n_ticks)
        if stop <= self.done:
            return
        collecting = gc.isenabled()
        gc.disable()
        try:
            if self.control == "position":
                self._position_ticks(self.done, stop)
            else:
                self._torque_ticks(self.done, stop)
        finally:
            if collecting:
                gc.enable()
        self.done = stop

    # --------------------------------------------------------- position
    def _watch(self):
        """What the loop needs to read contacts and schedule clearance (None without a monitor)."""
        m = self.monitor
        return (
            None
            if m is None
            else (pybullet.getContactPoints, m.touched, m.measure_clearance, m.next_tick, m.next_contact)
        )

    def _position_ticks(self, start: int, stop: int) -> None:
        body, joints, cid = self.arm.body, self.arm.joints, self.cid
        forces = self.arm.effort
        kp = [self.gains["position_gain"]] * self.arm.n_joints
        kd = [self.gains["velocity_gain"]] * self.arm.n_joints
        (q, qd), states = self._commands, self.states
        set_motors, step, read = pybullet.setJointMotorControlArray, pybullet.stepSimulation, pybullet.getJointStates
        mode, substeps = pybullet.POSITION_CONTROL, range(self.substeps)
        watch = self._watch()
        if watch is not None:
            contacts, touched, measure, next_clearance, next_contact = watch
        for k in range(start, stop):
            set_motors(body, joints, mode, q[k], qd[k], forces, kp, kd, cid)
            for _ in substeps:
                step(cid)
            states[k] = read(body, joints, cid)
            if watch is not None:
                if k >= next_contact:
                    points = contacts(body, -1, -2, -2, cid)
                    if points:
                        touched.append((k, points))
                if k >= next_clearance:
                    next_clearance = measure(k)
                    next_contact = self.monitor.next_contact
        if watch is not None:
            self.monitor.next_tick, self.monitor.next_contact = next_clearance, next_contact

    # --------------------------------------------------- computed torque
    def _release_motors(self) -> None:
        # The default velocity motors would fight the torques; force 0 frees them.
        zeros = [0.0] * self.arm.n_joints
        pybullet.setJointMotorControlArray(
            self.arm.body, self.arm.joints, pybullet.VELOCITY_CONTROL, forces=zeros, physicsClientId=self.cid
        )

    def _torque_ticks(self, start: int, stop: int) -> None:
        """tau = ID(q, qd, qdd_ff + Kd (qd_des - qd) + Kp (q_des - q)), clipped to the effort limits.

        The errors are those at the start of the period (the state the
        controller has just read, against the plan at that instant); the
        feed-forward is the planned acceleration averaged over the period, so
        the torque held over it moves the arm along the plan. The
        torque is computed once per servo tick and held over its substeps;
        PyBullet forgets applied torques after every step, so it is sent
        again before each one.
        """
        arm, cid = self.arm, self.cid
        body, joints, slots, effort = arm.body, arm.joints, arm.dof_slots(), arm.effort
        kp, kd = self.gains["torque_gains"]
        (q, qd, qdd), states, commanded = self._commands, self.states, self.commanded
        if commanded is None:
            raise RuntimeError(f"a torque run needs its commanded torques; this run's control is {self.control!r}")
        watch = self._watch()
        if watch is not None:
            contacts, touched, measure, next_clearance, next_contact = watch
        dynamics, set_motors, step, read = (
            pybullet.calculateInverseDynamics,
            pybullet.setJointMotorControlArray,
            pybullet.stepSimulation,
            pybullet.getJointStates,
        )
        zeros = [0.0] * len(arm.all_dof_positions([0.0] * arm.n_joints))
        for k in range(start, stop):
            last = states[k - 1]
            pos = [s[0] for s in last]
            vel = [s[1] for s in last]
            ref = [
                a + kd * (vd - v) + kp * (qq - p)
                for a, vd, v, qq, p in zip(qdd[k], qd[k - 1], vel, q[k - 1], pos, strict=True)
            ]
            full_v, full_a = list(zeros), list(zeros)
            for slot, v, a in zip(slots, vel, ref, strict=True):
                full_v[slot], full_a[slot] = v, a
            tau = dynamics(body, arm.all_dof_positions(pos), full_v, full_a, physicsClientId=cid)
            tau = [min(max(tau[slot], -e), e) for slot, e in zip(slots, effort, strict=True)]
            for _ in range(self.substeps):
                set_motors(body, joints, pybullet.TORQUE_CONTROL, forces=tau, physicsClientId=cid)
                step(cid)
            states[k] = read(body, joints, cid)
            commanded[k] = tau
            if watch is not None:
                if k >= next_contact:
                    points = contacts(body, -1, -2, -2, cid)
                    if points:
                        touched.append((k, points))
                if k >= next_clearance:
                    next_clearance = measure(k)
                    next_contact = self.monitor.next_contact
        if watch is not None:
            self.monitor.next_tick, self.monitor.next_contact = next_clearance, next_contact

    def finish(self) -> None:
        """After a torque run, hand the joints back to position motors holding where they are."""
        if self.control == "computed_torque":
            self.arm.install_velocity_limits()

    # -------------------------------------------------------------- log
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Measured ``q``, ``qd`` and torques, each ``(done, n)``."""
        n, rows = self.arm.n_joints, self.done
        flat = list(itertools.chain.from_iterable(self.states[:rows]))
        q, qd, torque = (np.fromiter(map(itemgetter(i), flat), float, rows * n).reshape(rows, n) for i in (0, 1, 3))
        torque[0] = 0.0  # nothing was commanded before the first tick
        if self.commanded is not None:
            torque = np.array(self.commanded[:rows], dtype=float).reshape(rows, n)
        return q, qd, torque
