"""Servo ticks per second of ``Simulator.execute`` against a bare PyBullet loop.

The bare loop is what any PyBullet script does per 5 ms servo tick: set the
joint motors (one ``setJointMotorControlArray``), step the physics
``physics_substeps`` times, read the joint states (one ``getJointStates``).
It runs in the simulator's own client, on the same arm (same URDF,
self-collision, substeps and 1 ms physics step), from the same
``restoreState`` reset, sending the same motor targets; its setpoints are
made before the clock starts. ``execute`` is timed whole: sampling the
program, computing the targets, the reset, the loop with its contact
watch, and building the log.

Both sides run in interleaved rounds (ours, bare, ours, bare, ...) and the
table reports medians. Target: at least 90 % of the bare loop's tick rate
for the 2R and the iiwa. The rows below the line are for information: a
run with an obstacle (contacts every tick, clearance queries), the same
with the parked bodies of 12 removed obstacles in the world (see
:class:`robotraj_gym.sim.ObstacleBodies`: a parked body, like any body,
costs a little per physics step), computed-torque control, and the other
arms.

Run:  python benchmarks/bench_sim.py
"""

from __future__ import annotations

import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import calls_for, per_call

from robotraj_gym import rad
from robotraj_gym.planning import lspb
from robotraj_gym.sim import Simulator

TARGET = 0.90
ROUNDS = 25
DURATION = 2.0  # s of simulated motion per run: 401 servo ticks


@dataclass
class Row:
    case: str
    ticks: int
    ours: float  # median seconds per run
    bare: float
    target: float | None

    @property
    def ratio(self) -> float:
        return self.bare / self.ours

    def cells(self) -> list[str]:
        met = "" if self.target is None else ("yes" if self.ratio >= self.target else "NO")
        goal = "" if self.target is None else f">= {self.target:.0%}"
        return [
            self.case,
            f"{self.ticks / self.ours:,.0f}",
            f"{self.ticks / self.bare:,.0f}",
            f"{self.ratio:.1%}",
            goal,
            met,
            f"{self.ticks * 0.005 / self.ours:,.0f}",
        ]


def move(sim: Simulator):
    """A 2 s LSPB over a good part of every joint's range, from home, touching nothing."""
    home = np.asarray(sim.robot.home, dtype=float)
    swing = np.resize(rad([60.0, 45.0, -50.0, 40.0, -50.0, 35.0, 70.0]), sim.n_joints)
    return lspb(home, home + swing, tf=DURATION, acc=4.0 * np.abs(swing) / DURATION**2 * 1.5)


def bare_loop(sim: Simulator, program):
    """The bare tick loop on ``sim``'s client, with the targets ``execute`` would send."""
    prepared = sim.prepare(program)
    targets, velocities = prepared.commands
    start = prepared.samples.q[0]
    cid, body, joints = sim.client._client, sim.body, sim.arm.joints
    forces = sim.arm.effort
    kp = [sim.gains["position_gain"]] * sim.n_joints
    kd = [sim.gains["velocity_gain"]] * sim.n_joints
    substeps = range(sim.physics_substeps)
    set_motors, step, read = pybullet.setJointMotorControlArray, pybullet.stepSimulation, pybullet.getJointStates
    mode = pybullet.POSITION_CONTROL

    def run():
        sim.reset(start)
        for k in range(1, len(targets)):
            set_motors(body, joints, mode, targets[k], velocities[k], forces, kp, kd, cid)
            for _ in substeps:
                step(cid)
            read(body, joints, cid)

    return run


def compare(case: str, sim: Simulator, program, target: float | None, **execute_options) -> Row:
    ticks = sim.prepare(program).samples.t.size - 1
    log = sim.execute(program, **execute_options)
    assert not log.contacts, f"{case}: the benchmark move should touch nothing, got {log.contacts}"

    def ours():
        sim.execute(program, **execute_options)

    bare = bare_loop(sim, program)
    n_ours, n_bare = calls_for(ours, 0.03), calls_for(bare, 0.03)
    ours_t, bare_t = [], []
    for _ in range(ROUNDS):
        ours_t.append(per_call(ours, n_ours))
        bare_t.append(per_call(bare, n_bare))
    return Row(case, ticks, statistics.median(ours_t), statistics.median(bare_t), target)


def rows() -> list[Row]:
    found = []
    for robot in ("planar2r", "kuka_iiwa"):
        with Simulator(robot) as sim:
            found.append(compare(f"{robot}, no obstacle", sim, move(sim), TARGET))
    found.append(None)
    with Simulator("planar2r") as sim:
        sim.add_sphere([0.0, 2.5, 0.1], 0.1)  # near the path, never touched
        found.append(compare("planar2r, 1 obstacle (contacts + clearance)", sim, move(sim), None))
    with Simulator("planar2r") as sim:
        with sim.obstacle_changes():
            for radius in 0.03 + 0.005 * np.arange(12):  # 12 sizes, none 0.1 m: 12 parked bodies
                sim.remove_obstacle(sim.add_sphere([0.0, 2.5, 0.1], radius))
        sim.add_sphere([0.0, 2.5, 0.1], 0.1)
        found.append(compare("planar2r, 1 obstacle + 12 parked bodies", sim, move(sim), None))
    with Simulator("kuka_iiwa") as sim:
        sim.add_sphere([0.6, 0.6, 0.3], 0.1)
        found.append(compare("kuka_iiwa, 1 obstacle (contacts + clearance)", sim, move(sim), None))
    for robot in ("planar2r", "kuka_iiwa"):
        with Simulator(robot) as sim:
            found.append(compare(f"{robot}, computed torque", sim, move(sim), None, control="computed_torque"))
    for robot in ("panda", "xarm6"):
        with Simulator(robot) as sim:
            found.append(compare(f"{robot}, no obstacle", sim, move(sim), None))
    return found


def markdown_table(found: list) -> str:
    header = ["case", "execute (ticks/s)", "bare loop (ticks/s)", "ratio", "target", "met", "simulated s per wall s"]
    lines = ["| " + " | ".join(header) + " |", "|---|---:|---:|---:|---:|:-:|---:|"]
    for row in found:
        if row is None:
            lines.append("| *for information* | | | | | | |")
        else:
            lines.append("| " + " | ".join(row.cells()) + " |")
    return "\n".join(lines)


def main() -> int:
    found = rows()
    print(markdown_table(found))
    required = [r for r in found if r is not None and r.target is not None]
    return 0 if all(r.ratio >= r.target for r in required) else 1


if __name__ == "__main__":
    sys.exit(main())
