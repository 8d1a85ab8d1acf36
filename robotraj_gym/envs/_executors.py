"""How an environment runs a trajectory: the executors.

An env picks one executor in its constructor, from ``physics`` (and, for
the 2R, ``collision_check``), and runs every trajectory of a step through
it; ``evaluate_actions`` uses the env's *ideal* executor, the one it would
have with ``physics=False``, so it never needs the dynamics.

=====================================  ==============================================================
executor                               what a run is
=====================================  ==============================================================
:class:`PhysicsExecutor`               the simulator's 5 ms servo loop with the arm's dynamics
                                       (:meth:`~robotraj_gym.sim.Simulator.execute`)
:class:`KinematicExecutor`             ideal tracking in PyBullet: every tick posed and collision
                                       checked (:func:`~robotraj_gym.sim.kinematic.execute_kinematic`)
:class:`PlanarAnalyticExecutor`        ideal tracking of the 2R checked with the exact box-circle
                                       geometry (:mod:`._planar`), no PyBullet; batched over runs
:class:`ArmAnalyticExecutor`           ideal tracking of a URDF arm checked with capsule bounds,
                                       PyBullet only on the ticks they cannot decide (:mod:`._arm_geometry`)
=====================================  ==============================================================

Every run gives a :class:`Run`: the :class:`~robotraj_gym.sim.ExecutionLog`,
the keys of its ``clearance`` entries in obstacle slot order, and the links
that may rest on the floor. An executor takes the scenario with each run
(the obstacles' geometry for the analytic one) and reads nothing of the env.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Sequence, Set
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..planning import SERVO_PERIOD, Trajectory
from ..sim import ExecutionLog, setpoints
from ..sim.kinematic import execute_kinematic
from ._arm_geometry import analytic_log as arm_analytic_log
from ._planar import analytic_log, link_clearance, with_planar_clearance
from ._world import SimWorld

if TYPE_CHECKING:
    from ..robots import Planar2R
    from ._arm_task import ArmTask
    from ._task import Scenario

__all__ = [
    "COLLISION_CHECKS",
    "ArmAnalyticExecutor",
    "Executor",
    "KinematicExecutor",
    "PhysicsExecutor",
    "PlanarAnalyticExecutor",
    "Run",
    "arm_executors",
    "planar_executors",
]

#: How a 2R env checks collisions without physics: the exact geometry, or PyBullet's kinematic run.
COLLISION_CHECKS = ("analytic", "pybullet")


class Run(NamedTuple):
    """One executed trajectory: its log, the obstacle keys of its clearances (slot order), the links allowed on the floor."""

    log: ExecutionLog
    keys: Sequence[int]
    grounded: Set[str]


class Executor(ABC):
    """Runs trajectories of one env's arm in a scenario."""

    #: "physics", "kinematic" or "analytic".
    kind: str
    #: Ideal tracking (no dynamics): what ``evaluate_actions`` may use.
    ideal: bool

    @abstractmethod
    def run(self, trajectory: Trajectory, scenario: Scenario, *, reset: bool = True) -> Run:
        """Execute ``trajectory``; ``reset=False`` goes on from the arm's current state (physics only)."""

    def run_many(self, trajectories: Sequence[Trajectory], scenario: Scenario) -> list[Run]:
        """Execute each of ``trajectories`` from the start, independently (batched where the executor can)."""
        return [self.run(t, scenario) for t in trajectories]


class PhysicsExecutor(Executor):
    """The servo loop with dynamics in the world's simulator.

    ``planar`` (a :class:`~robotraj_gym.robots.Planar2R`): clearances come
    from the exact 2R geometry on the measured joints instead of PyBullet's
    distance queries (:func:`._planar.with_planar_clearance`), contacts
    still from the physics.
    """

    kind, ideal = "physics", False

    def __init__(self, world: SimWorld, *, planar: Planar2R | None = None, grounded: frozenset[str] = frozenset()):
        self.world, self.planar, self.grounded = world, planar, grounded

    def run(self, trajectory: Trajectory, scenario: Scenario, *, reset: bool = True) -> Run:
        sim, keys = self.world.sim, self.world.obstacle_ids()
        if self.planar is None:
            return Run(sim.execute(trajectory, reset=reset), keys, self.grounded)
        log = sim.execute(trajectory, reset=reset, clearance=False)  # contacts from the physics
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        return Run(
            with_planar_clearance(log, keys, centers, radii, self.planar.l1, self.planar.l2), keys, self.grounded
        )


class KinematicExecutor(Executor):
    """Ideal tracking posed tick by tick in the world's simulator, PyBullet's collision checks."""

    kind, ideal = "kinematic", True

    def __init__(self, world: SimWorld, *, grounded: frozenset[str] = frozenset(), torques: bool = False):
        self.world, self.grounded, self.torques = world, grounded, torques

    def run(self, trajectory: Trajectory, scenario: Scenario, *, reset: bool = True) -> Run:
        log = execute_kinematic(self.world.sim, trajectory, torques=self.torques)
        return Run(log, self.world.obstacle_ids(), self.grounded)


class PlanarAnalyticExecutor(Executor):
    """Ideal tracking of the 2R, every tick checked with the exact geometry; no PyBullet (obstacle keys: slots)."""

    kind, ideal = "analytic", True

    def __init__(self, robot: Planar2R):
        self.robot = robot

    def run(self, trajectory: Trajectory, scenario: Scenario, *, reset: bool = True) -> Run:
        started = time.perf_counter()
        samples = setpoints(trajectory, SERVO_PERIOD, 2)
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        log = analytic_log(samples, centers, radii, self.robot, servo_dt=SERVO_PERIOD, wall_started=started)
        return Run(log, range(len(scenario.obstacles)), frozenset())

    def run_many(self, trajectories: Sequence[Trajectory], scenario: Scenario) -> list[Run]:
        # one geometry call for the ticks of every run: the distance arithmetic is batched
        started = time.perf_counter()
        samples = [setpoints(t, SERVO_PERIOD, 2) for t in trajectories]
        if not samples:
            return []
        centers, radii = scenario.extra["centers"], scenario.extra["radii"]
        q = np.concatenate([s.q for s in samples])
        distances = link_clearance(q, centers, radii, self.robot.l1, self.robot.l2)
        bounds = np.cumsum([0] + [len(s.t) for s in samples])
        keys = range(len(scenario.obstacles))
        return [
            Run(
                analytic_log(
                    s,
                    centers,
                    radii,
                    self.robot,
                    servo_dt=SERVO_PERIOD,
                    wall_started=started,
                    distances=distances[lo:hi],
                ),
                keys,
                frozenset(),
            )
            for s, lo, hi in zip(samples, bounds[:-1], bounds[1:], strict=True)
        ]


def planar_executors(
    world: SimWorld, robot: Planar2R, *, physics: bool, collision_check: str
) -> tuple[Executor, Executor]:
    """A 2R env's executor and its ideal one (the same object without physics).

    Without physics: the exact geometry (``collision_check="analytic"``) or
    PyBullet's kinematic run (``"pybullet"``). With physics the ideal one is
    what ``physics=False`` would have chosen.
    """
    ideal: Executor = PlanarAnalyticExecutor(robot) if collision_check == "analytic" else KinematicExecutor(world)
    return (PhysicsExecutor(world, planar=robot) if physics else ideal), ideal


class ArmAnalyticExecutor(Executor):
    """Ideal tracking of a URDF arm, every tick checked by the capsule bounds of ``task.geometry`` (keys: slots)."""

    kind, ideal = "analytic", True

    def __init__(self, task: ArmTask):
        self.task = task

    def run(self, trajectory: Trajectory, scenario: Scenario, *, reset: bool = True) -> Run:
        started = time.perf_counter()
        task = self.task
        sim = task.world.raw_sim
        samples = setpoints(trajectory, sim.servo_dt, sim.n_joints)
        shapes = task.shapes(scenario)
        log = arm_analytic_log(task.geometry, sim, samples, shapes, task.sim_of(scenario.obstacles), started)
        return Run(log, range(len(scenario.obstacles)), task.resting)


def arm_executors(task: ArmTask, *, physics: bool, collision_check: str) -> tuple[Executor, Executor]:
    """A URDF arm env's executor and its ideal one (the same object without physics).

    Without physics: the capsule checks (``collision_check="analytic"``) or
    PyBullet's kinematic run (``"pybullet"``); they agree on every contact.
    """
    world, grounded = task.world, task.resting
    ideal: Executor = (
        ArmAnalyticExecutor(task) if collision_check == "analytic" else KinematicExecutor(world, grounded=grounded)
    )
    return (PhysicsExecutor(world, grounded=grounded) if physics else ideal), ideal
