"""The :class:`Simulator`: one PyBullet client, one arm, a floor and obstacles."""

from __future__ import annotations

import contextlib
import itertools
import os
import sys
import time
from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from ..planning import SERVO_PERIOD, Samples
from ..robots._bullet import connect_quietly
from ..validation import choice, in_range, integer, number, positive, vector
from ._arm import SimArm, resolve_robot, robot_label
from ._loop import CONTROL_MODES, ServoRun
from ._monitor import ContactMonitor, travel_bound
from ._servo import commands_for
from ._shapes import ObstacleBodies, ShapeCache
from .log import Contact, ExecutionLog
from .render import record as _record
from .render import render as _render
from .setpoints import check_servo_period, setpoints

__all__ = ["MODES", "GuiUnavailableError", "Prepared", "Simulator", "check_gui"]

MODES = ("direct", "gui")

_OBSTACLE_COLOR = (0.85, 0.25, 0.2, 1.0)
# At most one GUI connection per process is possible (PyBullet's rule).
_gui_open = False


class GuiUnavailableError(RuntimeError):
    """``mode="gui"`` where PyBullet cannot open a window."""


class Prepared(NamedTuple):
    """A checked program: its setpoints, what the motors will be sent, and the control mode."""

    samples: Samples
    commands: tuple
    control: str


def _gain(name: str, value) -> float:
    return in_range(name, value, 0.0, 1.0, low_open=True, what="a normalised PyBullet gain")


def check_gui() -> None:
    """Raise :class:`GuiUnavailableError` if ``mode="gui"`` cannot work here."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        # PyBullet would not raise here: it kills the process when X fails.
        raise GuiUnavailableError("mode='gui' needs a display, and DISPLAY is not set: use mode='direct' (headless)")
    if _gui_open:
        raise GuiUnavailableError("PyBullet allows one GUI window per process and one is open: use mode='direct'")


def _connect(mode: str) -> BulletClient:
    global _gui_open
    if mode == "direct":
        return connect_quietly(pybullet.DIRECT)
    check_gui()
    client = connect_quietly(pybullet.GUI)
    if client._client < 0:
        raise GuiUnavailableError("PyBullet could not open its GUI window: use mode='direct'")
    client.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
    _gui_open = True
    return client


class Simulator:
    """A simulated arm that executes planned programs at the servo period.

    Parameters
    ----------
    robot : str or robot model
        ``"planar2r"`` (Example 7.1's arm, :data:`~robotraj_gym.chapter.EXAMPLE_7_1_ARM`,
        its base 0.1 m above the floor), ``"kuka_iiwa"``, ``"panda"``,
        ``"xarm6"``, or a model object of :mod:`robotraj_gym.robots`
        (anything with ``urdf()``, ``joint_names`` and the limits).
    mode : ``"direct"`` or ``"gui"``
        Headless (default) or with PyBullet's window; ``"gui"`` without a
        display raises :class:`GuiUnavailableError`.
    servo_dt : float
        Servo period (s), the chapter's 5 ms.
    physics_substeps : int
        Physics steps per servo tick; the physics time step is
        ``servo_dt / physics_substeps`` (1 ms by default).
    control : ``"position"`` or ``"computed_torque"``
        Default for :meth:`execute`. ``"position"`` uses PyBullet's joint
        motors (``POSITION_CONTROL``) with at most the URDF effort limit as
        torque (``forces``) and the URDF velocity limit as ``maxVelocity``;
        the targets are compensated for being held over the substeps (see
        :mod:`robotraj_gym.sim._servo`). ``"computed_torque"`` sends torques
        from PyBullet's inverse dynamics,
        ``tau = ID(q, qd, qdd_des + Kd (qd_des - qd) + Kp (q_des - q))``,
        clipped to the effort limits (no velocity clamp).
    position_gain, velocity_gain : float
        PyBullet's normalised motor gains, in (0, 1]: the fraction of the
        position error and of the velocity error corrected per physics
        step. The defaults (0.002, 1) suit the 1 ms physics step; PyBullet's
        usual 0.1 makes the torque swing between the effort limits inside
        every servo period (measured in :mod:`robotraj_gym.sim._servo`).
    torque_gains : (Kp, Kd)
        Computed-torque gains in 1/s^2 and 1/s (400, 40: critically damped
        at 20 rad/s).
    self_collision : bool
        Let links of the arm collide with each other (and report it). Pairs
        that touch by construction are excluded (see ``SimArm``).
    gravity : float
        Magnitude (m/s^2), pointing down -z.
    realtime : bool, optional
        Pace :meth:`execute` to the wall clock; default on in ``"gui"``.

    Notes
    -----
    The simulator owns its PyBullet client (never PyBullet's implicit
    default client), so any number of them live in one process. The arm's
    rest state (at ``home``, velocities zero) is saved with ``saveState``;
    :meth:`reset` restores it instead of reloading anything. Obstacles
    share their shapes and reuse the bodies of removed ones
    (:class:`~robotraj_gym.sim.ObstacleBodies`), so episodes that replace
    them do not grow the process. Contacts and
    clearance are watched as :mod:`robotraj_gym.sim._monitor` explains
    (every tick, only when something can touch the arm).
    """

    def __init__(
        self,
        robot="planar2r",
        mode: str = "direct",
        *,
        servo_dt: float = SERVO_PERIOD,
        physics_substeps: int = 5,
        control: str = "position",
        position_gain: float = 0.002,
        velocity_gain: float = 1.0,
        torque_gains=(400.0, 40.0),
        self_collision: bool = True,
        gravity: float = 9.81,
        realtime: bool | None = None,
    ):
        self.mode = choice("mode", mode, MODES)
        self.servo_dt = check_servo_period(servo_dt)
        self.physics_substeps = integer("physics_substeps", physics_substeps, low=1)
        self.control = choice("control", control, CONTROL_MODES)
        kp_ct, kd_ct = vector("torque_gains", torque_gains, 2, positive=True).tolist()
        self.gains = {
            "position_gain": _gain("position_gain", position_gain),
            "velocity_gain": _gain("velocity_gain", velocity_gain),
            "torque_gains": (kp_ct, kd_ct),
        }
        self.self_collision = bool(self_collision)
        self.realtime = (mode == "gui") if realtime is None else bool(realtime)
        gravity = number("gravity", gravity)
        self.robot = resolve_robot(robot)
        self._owns_robot = self.robot is not robot  # made here from a name: closed with the simulator
        self.robot_name = robot_label(self.robot)
        self._client = _connect(self.mode)
        self._cid = self._client._client
        self._setup_world(gravity)
        self._obstacles: dict[int, str] = {}
        self._bodies = ObstacleBodies(self._client)
        self._state = self._client.saveState()
        self._changing = False  # inside obstacle_changes()

    def _setup_world(self, gravity: float) -> None:
        c = self._client
        c.setTimeStep(self.physics_dt)  # PyBullet's default is 1/240 s
        c.setGravity(0.0, 0.0, -gravity)
        # Same contact order whatever the history of added and removed bodies.
        c.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
        c.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.plane = c.loadURDF("plane.urdf")
        self.arm = SimArm(c, self.robot, self_collision=self.self_collision, floor=self.plane)

    # ------------------------------------------------------------ properties
    @property
    def client(self) -> BulletClient:
        """This simulator's own PyBullet client."""
        if self._client is None:
            raise RuntimeError("the simulator is closed")
        return self._client

    @property
    def physics_dt(self) -> float:
        """Physics time step (s): ``servo_dt / physics_substeps``."""
        return self.servo_dt / self.physics_substeps

    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    @property
    def joint_names(self) -> tuple:
        return tuple(self.robot.joint_names)

    @property
    def body(self) -> int:
        """The arm's PyBullet body id."""
        return self.arm.body

    @property
    def obstacles(self) -> tuple[int, ...]:
        """Ids of the obstacles, in the order they were added."""
        return tuple(self._obstacles)

    def __repr__(self) -> str:
        return (
            f"Simulator({self.robot_name!r}, mode={self.mode!r}, servo_dt={self.servo_dt:g}, "
            f"physics_substeps={self.physics_substeps}, obstacles={len(self._obstacles)})"
        )

    # ------------------------------------------------------------- obstacles
    def _rebase(self, change):
        """Apply ``change()`` to the world and save the new rest state.

        ``restoreState`` needs the same bodies as ``saveState`` saw, so every
        change of the obstacles re-saves the rest state (arm at home, at
        rest). The arm's current state is put back afterwards. Inside
        :meth:`obstacle_changes` the save happens once, at the end.
        """
        with self.obstacle_changes():
            return change()

    @contextlib.contextmanager
    def obstacle_changes(self):
        """Group obstacle changes (add, move, remove) so the rest state is saved once for all of them.

        Each change on its own re-saves PyBullet's state, about 2.6 ms with
        the iiwa loaded; an env that replaces several obstacles per episode
        pays that once inside this block.
        """
        if self._changing:  # inside an outer block: it saves
            yield
            return
        c = self.client
        states = c.getJointStates(self.arm.body, self.arm.joints)
        c.restoreState(self._state)
        self._changing = True
        try:
            yield
        finally:
            self._changing = False
            old, self._state = self._state, c.saveState()
            c.removeState(old)
            for index, s in zip(self.arm.joints, states, strict=True):
                c.resetJointState(self.arm.body, index, s[0], s[1])

    def _add_static(self, kind: str, sizes: list[float], position, orientation, color) -> int:
        position = vector("position", position, 3).tolist()
        orientation = (0.0, 0.0, 0.0, 1.0) if orientation is None else _unit_quaternion(orientation)
        rgba = vector("color", _OBSTACLE_COLOR if color is None else color, 4).tolist()
        body = self._rebase(lambda: self._bodies.add(kind, sizes, rgba, position, orientation))
        self._obstacles[body] = kind
        return body

    def add_sphere(self, position, radius: float, *, color=None) -> int:
        """A fixed sphere obstacle at ``position`` (m, world frame); returns its id.

        Parameters
        ----------
        position : array_like, shape (3,)
            Centre (m, world frame).
        radius : float
            Radius (m), positive; rounded to the nearest millimetre
            (:data:`~robotraj_gym.sim.SIZE_QUANTUM`), so the sphere differs
            from the one asked for by at most 0.5 mm (a radius under 0.5 mm
            becomes 1 mm); radii on the millimetre grid are kept exactly.
        color : sequence of four floats, optional
            RGBA in [0, 1]; a default red.

        Returns
        -------
        int
            The obstacle's body id.

        Notes
        -----
        Spheres of the same rounded radius and colour share one PyBullet
        collision shape and one visual shape (:class:`~robotraj_gym.sim.ShapeCache`),
        and a removed obstacle's body is parked and reused by the next
        obstacle with the same shapes (:class:`~robotraj_gym.sim.ObstacleBodies`):
        PyBullet frees neither used shapes nor all of a removed body, so
        adding and removing obstacles would otherwise grow the process.
        """
        radius = positive("radius", radius)
        return self._add_static("sphere", [radius], position, None, color)

    def add_box(self, position, half_extents, *, orientation=None, color=None) -> int:
        """A fixed box obstacle; returns its id.

        Parameters
        ----------
        position : array_like, shape (3,)
            Centre (m, world frame).
        half_extents : array_like, shape (3,)
            Half sizes (m), positive; each rounded to the nearest millimetre
            as in :meth:`add_sphere`.
        orientation : array_like, shape (4,), optional
            Quaternion x, y, z, w (normalised here); axis-aligned by default.
        color : sequence of four floats, optional
            RGBA in [0, 1]; a default red.

        Returns
        -------
        int
            The obstacle's body id.
        """
        half = vector("half_extents", half_extents, 3, positive=True).tolist()
        return self._add_static("box", half, position, orientation, color)

    @property
    def shape_cache(self) -> ShapeCache:
        """The obstacle shapes made on this simulator's client (``shape_cache.info()`` counts them)."""
        return self._bodies.shapes

    @property
    def obstacle_bodies(self) -> ObstacleBodies:
        """The obstacle bodies of this simulator's client, in use and parked (``obstacle_bodies.info()`` counts them)."""
        return self._bodies

    def move_obstacle(self, obstacle: int, position, orientation=None) -> None:
        """Move an obstacle (cheaper than removing it and adding another: one body changes instead of two)."""
        self._require_obstacle(obstacle)
        position = vector("position", position, 3).tolist()
        quat = (0.0, 0.0, 0.0, 1.0) if orientation is None else _unit_quaternion(orientation)
        self._rebase(lambda: self.client.resetBasePositionAndOrientation(obstacle, position, quat))

    def remove_obstacle(self, obstacle: int) -> None:
        """Remove an obstacle by id (its body is parked for reuse: see :class:`~robotraj_gym.sim.ObstacleBodies`)."""
        self._require_obstacle(obstacle)
        self._rebase(lambda: self._bodies.remove(obstacle))
        del self._obstacles[obstacle]

    def clear_obstacles(self) -> None:
        """Remove every obstacle."""
        for obstacle in list(self._obstacles):
            self.remove_obstacle(obstacle)

    def _require_obstacle(self, obstacle) -> None:
        if obstacle not in self._obstacles:
            raise ValueError(f"{obstacle!r} is not an obstacle of this simulator (obstacles: {list(self._obstacles)})")

    # ------------------------------------------------------------------ state
    def reset(self, q=None, qd=None) -> None:
        """Back to the rest state (``restoreState``: no reloading), every velocity zero.

        With ``q`` the arm is then placed at ``q`` (rad), at rest, or moving
        at ``qd`` (rad/s) when that is given too (as a saved joint state is
        put back).
        """
        target = None if q is None else vector("q", q, self.n_joints)
        if qd is not None and target is None:
            raise ValueError("reset(qd=...) needs q as well: a joint velocity without a position")
        speed = None if qd is None else vector("qd", qd, self.n_joints)
        self.client.restoreState(self._state)
        if target is not None:
            self.arm.go_to(target, speed)

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions (rad) and velocities (rad/s)."""
        return self.arm.state()

    def tool_position(self) -> np.ndarray:
        """World position (m) of the tool (end-effector) frame."""
        return self.arm.tool_position()

    # --------------------------------------------------------------- execute
    def execute(
        self, program, *, control: str | None = None, reset: bool = True, clearance: bool = True
    ) -> ExecutionLog:
        """Run ``program`` through the servo loop of chapter section 7.5.

        ``program`` is a :class:`~robotraj_gym.planning.Trajectory`, a list
        of them (back to back), a plan with a joint-space ``trajectory``
        (:class:`~robotraj_gym.planning.cartesian.CartesianPlan`) or
        :class:`~robotraj_gym.planning.Samples` on the servo grid (see
        :mod:`robotraj_gym.sim.setpoints`). With ``reset`` (default) the arm
        starts at rest at the program's first setpoint; without, it goes on
        from wherever it is.

        At every tick the setpoint for the coming servo period goes to the
        motors (``control``, default the simulator's), the physics advances
        one period, and the joint state is read; contacts and clearance are
        watched as :mod:`robotraj_gym.sim._monitor` describes. With
        ``clearance=False`` no distance is queried (``log.clearance`` stays
        empty, contacts are read every tick): for callers that know their
        geometry better, such as the 2R envs, which compute the clearance
        exactly from the measured joints; it saves about a tenth of a
        physics run near obstacles.

        Raises ``ValueError`` (before anything in the simulation changes) for
        a joint count that does not match the robot or non-finite setpoints.
        """
        started = time.perf_counter()
        prepared = self.prepare(program, control=control)
        if reset:
            self.reset(prepared.samples.q[0])
        if self.mode == "gui":
            self._draw_path(prepared.samples.q)
        run = self.start(prepared, clearance=clearance)
        self._advance(run, prepared.samples.t)
        return self.finish(run, started)

    def prepare(self, program, *, control: str | None = None) -> Prepared:
        """Setpoints and motor commands of ``program``: every check happens here, nothing changes."""
        control = choice("control", self.control if control is None else control, CONTROL_MODES)
        samples = setpoints(program, self.servo_dt, self.n_joints)
        commands = commands_for(control, samples, self.servo_dt, self.physics_substeps, self.gains)
        return Prepared(samples, commands, control)

    def start(self, prepared: Prepared, *, clearance: bool = True) -> ServoRun:
        """A run of a prepared program from the current state, not yet advanced (for :func:`record`)."""
        monitor = self.contact_monitor(prepared.samples, clearance=clearance) if self._contact_possible() else None
        return ServoRun(
            self._cid,
            self.arm,
            prepared.samples,
            prepared.commands,
            control=prepared.control,
            gains=self.gains,
            substeps=self.physics_substeps,
            monitor=monitor,
        )

    def contact_monitor(self, samples, *, clearance: bool = True) -> ContactMonitor:
        """A monitor for one run of ``samples`` on this simulator (its speed bound from their velocities)."""
        travel = travel_bound(samples.qd, self.arm.lever_arms, self.servo_dt)
        only_obstacles = not (self.arm.can_touch_floor or (self.self_collision and self.arm.can_self_collide))
        return ContactMonitor(
            self._cid,
            self.arm,
            self._obstacles,
            self.plane,
            travel=travel,
            only_obstacles=only_obstacles,
            clearance=clearance,
        )

    def _contact_possible(self) -> bool:
        """Whether anything can touch the arm: only then are contacts read every tick (about 1 us each)."""
        return bool(self._obstacles) or self.arm.can_touch_floor or (self.self_collision and self.arm.can_self_collide)

    def _advance(self, run: ServoRun, t: np.ndarray) -> None:
        if not self.realtime:
            run.advance(run.n_ticks)
            return
        chunk = max(1, round(1.0 / 60.0 / self.servo_dt))  # one screen refresh of ticks
        start = time.perf_counter()
        for stop in range(chunk, run.n_ticks + chunk, chunk):
            run.advance(stop)
            lag = start + t[min(stop, run.n_ticks) - 1] - time.perf_counter()
            if lag > 0:
                time.sleep(lag)

    def finish(self, run: ServoRun, started: float) -> ExecutionLog:
        """The :class:`ExecutionLog` of a finished run."""
        run.finish()
        s = run.samples
        rows = run.done
        q, qd, torque = run.arrays()
        t, q_des, qd_des, qdd_des = s.t[:rows], s.q[:rows], s.qd[:rows], s.qdd[:rows]
        contacts: tuple[Contact, ...] = ()
        clearance: Mapping[int, float] = MappingProxyType({})
        clearance_time: Mapping[int, float] = MappingProxyType({})
        if run.monitor is not None:
            contacts = run.monitor.contacts(t)
            clearance, clearance_time = run.monitor.clearance(t)
        return ExecutionLog(
            robot=self.robot_name,
            control=run.control,
            servo_dt=self.servo_dt,
            joint_names=self.joint_names,
            t=np.array(t),
            q_des=np.array(q_des),
            qd_des=np.array(qd_des),
            qdd_des=np.array(qdd_des),
            q=q,
            qd=qd,
            torque=torque,
            effort_limits=np.array(self.arm.effort),
            joint_limits=np.array(self.arm.joint_limits),
            velocity_limits=np.array(self.arm.max_velocity),
            contacts=contacts,
            clearance=clearance,
            clearance_time=clearance_time,
            wall_time=time.perf_counter() - started,
        )

    def _draw_path(self, q: np.ndarray) -> None:
        """The desired tool path as debug lines (they show in the GUI window only)."""
        c = self.client
        c.removeAllUserDebugItems()
        points = self.arm.tool_path(q[:: max(1, len(q) // 200)])
        for a, b in itertools.pairwise(points):
            c.addUserDebugLine(a.tolist(), b.tolist(), [0.1, 0.7, 0.2], 2.0)

    # ------------------------------------------------------------- rendering
    def render(self, width: int = 320, height: int = 240, camera=None) -> np.ndarray:
        """An RGB image ``(height, width, 3)`` uint8 of the scene, headless (see :mod:`robotraj_gym.sim.render`)."""
        return _render(self, width, height, camera)

    def record(self, program, path, **options) -> ExecutionLog:
        """Execute ``program`` and write a GIF (or MP4) of it to ``path`` (see :func:`robotraj_gym.sim.render.record`)."""
        return _record(self, program, path, **options)

    # ------------------------------------------------------------- lifetime
    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        global _gui_open
        if getattr(self, "_client", None) is not None:
            try:
                self._client.disconnect()
            except pybullet.error:
                pass
            if self.mode == "gui":
                _gui_open = False
            self._client = None
        close_model = getattr(getattr(self, "robot", None), "close", None)
        if getattr(self, "_owns_robot", False) and callable(close_model):
            close_model()

    def __enter__(self) -> Simulator:
        return self

    def __reduce__(self):
        # A field-by-field copy would share this PyBullet client, and its close() (or __del__)
        # would disconnect the original; the envs copy their world by rebuilding it.
        raise TypeError(
            "a Simulator owns a PyBullet client and cannot be copied or pickled; "
            "make a new Simulator (environments copy theirs by rebuilding it)"
        )

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _unit_quaternion(value) -> list[float]:
    quat = vector("orientation", value, 4)
    norm = float(np.linalg.norm(quat))
    if norm == 0.0:
        raise ValueError("orientation must be a non-zero quaternion (x, y, z, w)")
    return (quat / norm).tolist()
