"""ViaPointArm's capsule checks against PyBullet's kinematic runs, on the env's own episodes.

For each arm (iiwa, Panda, xArm6) a set of episodes is drawn with
``RoboTraj/ViaPointArm-v0`` (``physics=False``), and two things are timed
in interleaved rounds (``_timing``), per episode, then the median over the
episodes:

1. **classify**: deciding whether the reference straight move is blocked
   or free, by the capsule bounds (``task.geometry.classify`` of the
   reference move's setpoints, what a reset does) against PyBullet's
   kinematic run of the same move with the obstacles in place
   (``task.classified_pybullet``, what resets did before issue K).
2. **run**: checking one random action's trajectory, by the env's analytic
   executor (``env.ideal_executor``, the capsule verdict) against the
   kinematic executor in PyBullet (``collision_check="pybullet"``); the
   trajectory is planned once, outside the clock.

Run:  python benchmarks/bench_arm_geometry.py [arm ...]  (a few minutes)
"""

from __future__ import annotations

import copy
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gymnasium as gym
from _timing import Row, compare, markdown_table

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs._executors import KinematicExecutor
from robotraj_gym.planning import SERVO_PERIOD
from robotraj_gym.sim import setpoints

ARMS = ("kuka_iiwa", "panda", "xarm6")
EPISODES = 12
MARGIN = 0.03  # the generator's decision margin (m)


def _median_row(case: str, peer_name: str, pairs: list[Row]) -> Row:
    """One row of medians over the episodes' rows."""
    return Row(case, statistics.median(r.ours for r in pairs), peer_name, statistics.median(r.peer for r in pairs), 1.0)


def rows_for(arm: str) -> list[Row]:
    env = gym.make("RoboTraj/ViaPointArm-v0", robot=arm, physics=False).unwrapped
    task = env.task
    kinematic = KinematicExecutor(env.world, grounded=task.resting)
    rng = np.random.default_rng(0)
    classify, run = [], []
    for seed in range(EPISODES):
        env.reset(seed=seed)
        scenario = env.scenario
        straight = task.reference.straight(scenario.start, scenario.goal)
        reference = task.reference.plan(straight, scenario.start, scenario.goal).trajectory
        if reference is None:
            continue
        q = setpoints(reference, SERVO_PERIOD, task.robot.n_joints).q
        shapes, sim_of = task.shapes(scenario), task.sim_of(scenario.obstacles)

        def capsules(q=q, shapes=shapes, sim_of=sim_of):
            task.geometry.classify(q, shapes, sim_of, MARGIN)

        def pybullet(scenario=scenario):
            task.classified_pybullet(copy.copy(scenario))

        classify.append(compare("classify", capsules, "PyBullet", pybullet, 1.0, 5))
        action = rng.uniform(-1.0, 1.0, size=env.action_space.shape).astype(np.float32)
        trajectory = env.plan(action, scenario.start, scenario.goal).trajectory
        if trajectory is None:
            continue
        run.append(
            compare(
                "run",
                lambda t=trajectory, s=scenario: env.ideal_executor.run(t, s),
                "PyBullet",
                lambda t=trajectory, s=scenario: kinematic.run(t, s),
                1.0,
                5,
            )
        )
    env.close()
    return [
        _median_row(f"{arm}: classify the straight move (capsules)", "PyBullet kinematic run", classify),
        _median_row(f"{arm}: check a random action's run (analytic executor)", "kinematic executor", run),
    ]


def main() -> None:
    arms = tuple(sys.argv[1:]) or ARMS
    print(markdown_table([row for arm in arms for row in rows_for(arm)]))


if __name__ == "__main__":
    main()
