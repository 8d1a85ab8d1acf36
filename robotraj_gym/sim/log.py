"""What a run of the servo loop leaves behind: :class:`ExecutionLog`.

Every array has one row per servo tick (time along axis 0, joints along the
last axis, as the planners' :class:`~robotraj_gym.planning.Samples`). Row 0
is the state the arm started in, before any command; row ``k`` is what was
measured after the setpoint of tick ``k`` had been sent and the physics had
advanced one servo period, so ``q[k]`` and ``q_des[k]`` belong to the same
instant ``t[k]``.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NamedTuple

import numpy as np

__all__ = ["Contact", "ExecutionLog", "LimitViolation", "limit_violations"]

#: A measured position counts as beyond a joint limit only past this (rad):
#: PyBullet's limits are constraints that give way by solver tolerance.
LIMIT_TOLERANCE = 1e-6
#: The same for measured velocities (rad/s): the motors' velocity clamp is
#: met to solver tolerance too.
VELOCITY_TOLERANCE = 1e-3


class Contact(NamedTuple):
    """One touching pair over a run: which links, when, how hard.

    ``kind`` is ``"obstacle"``, ``"self"`` (two links of the arm) or
    ``"ground"``. ``body`` is the other body's id (the obstacle id for
    obstacles, the arm's own id for self-collisions). ``t_first`` and
    ``t_last`` are the times of the first and last ticks in contact,
    ``ticks`` how many ticks were; ``max_penetration`` (m, >= 0) and
    ``max_force`` (N) are the worst over those ticks.
    """

    kind: str
    body: int
    link: str
    other_link: str
    t_first: float
    t_last: float
    ticks: int
    max_penetration: float
    max_force: float


class LimitViolation(NamedTuple):
    """A joint outside its limit: ``source`` is ``"desired"`` (the program
    asked for it) or ``"measured"``; ``quantity`` is ``"position"`` or
    ``"velocity"``; ``worst`` is the value farthest beyond ``limit``."""

    joint: str
    source: str
    quantity: str
    limit: float
    worst: float
    t_first: float
    ticks: int


def limit_violations(t, q_des, qd_des, q, qd, joint_limits, velocity_limits, names) -> tuple[LimitViolation, ...]:
    """Position and velocity limit violations of the setpoints and of the measured motion.

    The four signals are tested side by side in one pass (this runs after
    every execution); only the joints found beyond a limit are looked at
    one by one.
    """
    lower, upper = np.asarray(joint_limits, dtype=float).T
    speed = np.asarray(velocity_limits, dtype=float)
    n = lower.size
    values = np.concatenate([q_des, qd_des, q, qd], axis=1)
    bound_low = np.concatenate([lower, -speed, lower, -speed])
    bound_high = np.concatenate([upper, speed, upper, speed])
    slack = np.repeat([0.0, 0.0, LIMIT_TOLERANCE, VELOCITY_TOLERANCE], n)  # measured values get solver slack
    below, above = values < bound_low - slack, values > bound_high + slack
    found = []
    for column in np.flatnonzero(below.any(axis=0) | above.any(axis=0)).tolist():
        block, j = divmod(column, n)
        source, quantity = ("desired", "measured")[block // 2], ("position", "velocity")[block % 2]
        sides = (
            (below[:, column], bound_low[column], values[:, column].min()),
            (above[:, column], bound_high[column], values[:, column].max()),
        )
        for beyond, limit, worst in sides:
            if beyond.any():
                first, count = float(t[beyond.argmax()]), int(beyond.sum())
                found.append(LimitViolation(names[j], source, quantity, float(limit), float(worst), first, count))
    return tuple(found)


@dataclass(frozen=True, eq=False)
class ExecutionLog:
    """The record of one :meth:`Simulator.execute <robotraj_gym.sim.Simulator.execute>` run.

    Attributes
    ----------
    t : (N,)
        Tick times, 0, servo_dt, 2 servo_dt, ... (s).
    q_des, qd_des, qdd_des : (N, n)
        The setpoints sent at every tick.
    q, qd : (N, n)
        Measured joint positions (rad) and velocities (rad/s).
    torque : (N, n)
        Joint torques (N m): in ``"position"`` control what PyBullet's motors
        applied in the last physics substep of the tick; in
        ``"computed_torque"`` control the torque commanded for the tick
        (after clipping to the effort limits). Row 0 is zero.
    contacts : tuple of :class:`Contact`
        Every touching pair (obstacles, self, ground), with times.
    clearance : mapping
        Obstacle id -> smallest distance (m) between the arm and it over the
        run (negative: penetration; ``inf``: never within
        :data:`~robotraj_gym.sim.CLEARANCE_RANGE`).
    clearance_time : mapping
        Obstacle id -> when that distance was measured.
    wall_time : float
        Seconds the run took on the wall clock (sampling, loop and log).
    """

    robot: str
    control: str
    servo_dt: float
    joint_names: tuple
    t: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    qdd_des: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    effort_limits: np.ndarray
    joint_limits: np.ndarray
    velocity_limits: np.ndarray
    contacts: tuple[Contact, ...] = ()
    clearance: Mapping[int, float] = field(default_factory=lambda: MappingProxyType({}))
    clearance_time: Mapping[int, float] = field(default_factory=lambda: MappingProxyType({}))
    wall_time: float = 0.0

    def __post_init__(self):
        self._freeze_arrays()

    def _freeze_arrays(self) -> None:
        arrays = (
            "t",
            "q_des",
            "qd_des",
            "qdd_des",
            "q",
            "qd",
            "torque",
            "effort_limits",
            "joint_limits",
            "velocity_limits",
        )
        for name in arrays:
            getattr(self, name).setflags(write=False)

    # Mapping proxies do not pickle: a log travels (subprocess vector envs,
    # multiprocessing) with plain dicts and comes back read-only as before.
    _MAPPINGS = ("clearance", "clearance_time")

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        for name in self._MAPPINGS:
            state[name] = dict(state[name])
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        for name in self._MAPPINGS:
            state[name] = MappingProxyType(dict(state[name]))
        self.__dict__.update(state)
        self._freeze_arrays()

    @functools.cached_property
    def limit_violations(self) -> tuple[LimitViolation, ...]:
        """Every position and velocity limit the setpoints or the measured motion went beyond.

        Computed on first access (against ``joint_limits`` and ``velocity_limits``),
        so a run that nobody asks about does not pay.
        """
        return limit_violations(
            self.t, self.q_des, self.qd_des, self.q, self.qd, self.joint_limits, self.velocity_limits, self.joint_names
        )

    # ------------------------------------------------------------- tracking
    @property
    def n_joints(self) -> int:
        return self.q.shape[1]

    @property
    def ticks(self) -> int:
        """Servo ticks executed (rows after the initial state)."""
        return self.t.size - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @functools.cached_property
    def error(self) -> np.ndarray:
        """Tracking error ``q_des - q`` (N, n), rad."""
        err = self.q_des - self.q
        err.setflags(write=False)
        return err

    @functools.cached_property
    def rms_error(self) -> np.ndarray:
        """Root-mean-square tracking error per joint over all ticks (rad)."""
        return np.sqrt(np.mean(self.error**2, axis=0))

    @functools.cached_property
    def max_error(self) -> np.ndarray:
        """Largest absolute tracking error per joint (rad)."""
        return np.abs(self.error).max(axis=0)

    @functools.cached_property
    def saturation(self) -> np.ndarray:
        """Per joint, the fraction of ticks whose torque was at the effort limit (within 0.1 %)."""
        at_limit = np.abs(self.torque[1:]) >= 0.999 * self.effort_limits
        return at_limit.mean(axis=0) if at_limit.size else np.zeros(self.n_joints)

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration / self.wall_time if self.wall_time > 0 else float("inf")

    # ------------------------------------------------------------- contacts
    def contacts_of(self, kind: str) -> tuple[Contact, ...]:
        """The contacts of one kind: ``"obstacle"``, ``"self"`` or ``"ground"``."""
        return tuple(c for c in self.contacts if c.kind == kind)

    @property
    def collided(self) -> bool:
        """True if the arm touched an obstacle or itself (the ground does not count)."""
        return any(c.kind in ("obstacle", "self") for c in self.contacts)

    @property
    def first_contact_time(self) -> float | None:
        """Time of the first contact with an obstacle or with itself, or None."""
        times = [c.t_first for c in self.contacts if c.kind in ("obstacle", "self")]
        return min(times) if times else None

    def contact_time(self, obstacle: int) -> float | None:
        """Time the arm first touched ``obstacle`` (an id from ``add_sphere``/``add_box``), or None."""
        times = [c.t_first for c in self.contacts if c.kind == "obstacle" and c.body == obstacle]
        return min(times) if times else None

    # ---------------------------------------------------------------- misc
    def same_motion(self, other: ExecutionLog) -> bool:
        """True when both runs are bit-identical (every array, contact and clearance; not the wall time)."""
        arrays = ("t", "q_des", "qd_des", "qdd_des", "q", "qd", "torque")
        return (
            all(np.array_equal(getattr(self, a), getattr(other, a)) for a in arrays)
            and self.contacts == other.contacts
            and dict(self.clearance) == dict(other.clearance)
            and self.limit_violations == other.limit_violations
        )

    def summary(self) -> str:
        """A few lines for a terminal: tracking error, contacts, limits, speed."""
        deg = np.degrees
        lines = [
            f"{self.robot}, {self.control} control: {self.ticks} ticks of {self.servo_dt * 1e3:g} ms "
            f"({self.duration:.3f} s simulated in {self.wall_time * 1e3:.1f} ms, {self.realtime_factor:.0f}x real time)",
            "tracking error RMS (deg): "
            + ", ".join(f"{n} {v:.4f}" for n, v in zip(self.joint_names, deg(self.rms_error), strict=True)),
            "tracking error max (deg): "
            + ", ".join(f"{n} {v:.4f}" for n, v in zip(self.joint_names, deg(self.max_error), strict=True)),
        ]
        for c in self.contacts:
            pair = f"{c.link} / {c.other_link}" if c.other_link else f"{c.link} / body {c.body}"
            lines.append(f"contact ({c.kind}) {pair}: from {c.t_first:.3f} s to {c.t_last:.3f} s, {c.ticks} ticks")
        for body, d in self.clearance.items():
            lines.append(f"clearance to obstacle {body}: {d:.4f} m at {self.clearance_time[body]:.3f} s")
        for v in self.limit_violations:
            lines.append(
                f"{v.source} {v.quantity} of {v.joint} beyond its limit {v.limit:.4g}: "
                f"worst {v.worst:.4g}, {v.ticks} ticks from {v.t_first:.3f} s"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"ExecutionLog(robot={self.robot!r}, control={self.control!r}, ticks={self.ticks}, "
            f"rms_error={np.round(self.rms_error, 6).tolist()}, contacts={len(self.contacts)})"
        )
