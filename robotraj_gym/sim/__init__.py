"""Simulated arms that follow planned setpoints at the servo period (chapter section 7.5).

The chapter's controller fetches each segment of a program, turns it into
joint space, generates the desired position and velocity every
``dt ~ 0.005 s``, sends them to the servo loops and moves on. Here:

* :class:`Simulator` owns one PyBullet client with a floor, one arm (the
  planar 2R of Example 7.1, the KUKA iiwa, the Franka Panda or the xArm6)
  and obstacles (:meth:`~Simulator.add_sphere`, :meth:`~Simulator.add_box`);
  :meth:`~Simulator.reset` restores a saved state instead of reloading.
  Obstacle shapes are made once per size (rounded to :data:`SIZE_QUANTUM`)
  and colour and shared (:class:`ShapeCache`), and removed obstacle bodies
  are parked and reused (:class:`ObstacleBodies`): PyBullet frees neither,
  so adding and removing obstacles would otherwise grow the process on
  every episode.
* :meth:`Simulator.execute` runs a program (a
  :class:`~robotraj_gym.planning.Trajectory`, a list of them, or a
  :class:`~robotraj_gym.planning.cartesian.CartesianPlan`) through the servo
  loop and returns an :class:`ExecutionLog`: desired and measured joints,
  torques, tracking error, contacts, clearance, limit violations, wall time.
* :meth:`Simulator.render` and :meth:`Simulator.record` make headless
  pictures and GIFs (:mod:`robotraj_gym.sim.render`).

Example::

    from robotraj_gym import rad
    from robotraj_gym.planning import lspb
    from robotraj_gym.sim import Simulator

    with Simulator("planar2r") as sim:
        log = sim.execute(lspb(rad([10, 25]), rad([90, 60]), tf=1.5, acc=rad(200)))
        print(log.summary())
"""

from ._arm import PLANAR_BASE_HEIGHT, ROBOT_NAMES
from ._loop import CONTROL_MODES
from ._monitor import CLEARANCE_EVERY, CLEARANCE_RANGE, NEAR_CLEARANCE
from ._shapes import MAX_SPARE_BODIES, SIZE_QUANTUM, ObstacleBodies, ObstacleBodiesInfo, ShapeCache, ShapeCacheInfo
from .log import LIMIT_TOLERANCE, Contact, ExecutionLog, LimitViolation
from .render import Camera
from .setpoints import setpoints
from .simulator import MODES, GuiUnavailableError, Simulator, check_gui

__all__ = [
    "CLEARANCE_EVERY",
    "CLEARANCE_RANGE",
    "CONTROL_MODES",
    "LIMIT_TOLERANCE",
    "MAX_SPARE_BODIES",
    "MODES",
    "NEAR_CLEARANCE",
    "PLANAR_BASE_HEIGHT",
    "ROBOT_NAMES",
    "SIZE_QUANTUM",
    "Camera",
    "Contact",
    "ExecutionLog",
    "GuiUnavailableError",
    "LimitViolation",
    "ObstacleBodies",
    "ObstacleBodiesInfo",
    "ShapeCache",
    "ShapeCacheInfo",
    "Simulator",
    "check_gui",
    "setpoints",
]
