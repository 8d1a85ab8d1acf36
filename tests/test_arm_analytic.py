"""ViaPointArm's capsule checks (envs/_arm_geometry.py) against PyBullet's kinematic run.

The guarantee of the analytic executor (``physics=False``,
``collision_check="analytic"``) is a *conservative* one:

* it never misses a contact :func:`~robotraj_gym.sim.kinematic.execute_kinematic`
  of the same trajectory reports (obstacle, floor, self), and its first
  contact is never later than PyBullet's;
* it may report a contact PyBullet does not (the outer capsules touch an
  obstacle or the floor while the meshes are still apart): counted, and
  only where PyBullet's clearance is below ``CLEARANCE_TOL``;
* its clearance per obstacle is never above PyBullet's and at most
  ``CLEARANCE_TOL`` below it, where PyBullet's is between ``-DEEP`` and
  the monitor's exact range (0.1 m).

The generator's classification of the reference straight move is
PyBullet's: the reference run in PyBullet gives the same ``blocked`` and a
decided verdict on every episode, and a reported witness succeeds in it.
"""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs._common import outcome_from_log
from robotraj_gym.sim.kinematic import execute_kinematic

ARMS = ("kuka_iiwa", "panda", "xarm6")
#: The analytic clearance is at most this much (m) below PyBullet's (outer capsules' looseness).
CLEARANCE_TOL = 0.05
#: ... and never above it by more than PyBullet's own rounding (m).
ABOVE_TOL = 1e-6
#: Both checked where PyBullet's clearance is between -DEEP and the monitor's exact range (0.1 m).
DEEP = 0.03


def _pybullet_run(env, trajectory):
    world = env.world
    world.set_obstacles(env.scenario.obstacles)
    log = execute_kinematic(world.sim, trajectory)
    return outcome_from_log(log, world.obstacle_ids(), acc_ref=env.acc, grounded_links=env.task.resting), log


def _compare(env, action):
    """(analytic outcome, PyBullet outcome) of one action, or None when it cannot be planned."""
    s = env.scenario
    trajectory = env.plan(action, s.start, s.goal).trajectory
    if trajectory is None:
        return None
    run = env.executor.run(trajectory, s)
    ours = outcome_from_log(run.log, run.keys, acc_ref=env.acc, grounded_links=run.grounded)
    theirs, log = _pybullet_run(env, trajectory)
    return ours, theirs, run.log, log


def _agreement(name, n_episodes, seed0):
    env = gym.make("RoboTraj/ViaPointArm-v0", robot=name, physics=False).unwrapped
    env.action_space.seed(seed0)
    counts = {"runs": 0, "collided": 0, "early": 0}
    gaps = []
    for i in range(n_episodes):
        env.reset(seed=seed0 + i)
        for action in (env.action_space.sample(), env.straight_action()):
            got = _compare(env, action)
            if got is None:
                continue
            ours, theirs, log, their_log = got
            counts["runs"] += 1
            counts["collided"] += theirs.collided
            if theirs.collided:  # never a missed contact, never a later first one
                assert ours.collided, (name, seed0 + i, theirs.first_contact)
                t_ours = min(c.t_first for c in log.contacts if c.kind != "ground" or c.link not in env.task.resting)
                t_theirs = min(
                    c.t_first for c in their_log.contacts if c.kind != "ground" or c.link not in env.task.resting
                )
                assert t_ours <= t_theirs + 1e-9, (name, seed0 + i, ours.first_contact, theirs.first_contact)
            elif ours.collided:
                counts["early"] += 1  # a contact of the outer capsules the meshes do not make
                pb = min(theirs.clearances, default=np.inf)
                counts["early_max_clearance"] = max(counts.get("early_max_clearance", -np.inf), float(pb))
                assert pb < CLEARANCE_TOL or any(c.kind != "obstacle" for c in log.contacts), (name, seed0 + i, pb)
            for ob, pb in zip(ours.clearances, theirs.clearances, strict=True):
                if -DEEP < pb < 0.1:  # deeper, PyBullet's penetration depth (EPA) is approximate
                    assert ob <= pb + ABOVE_TOL, (name, seed0 + i, ob, pb)
                    gaps.append(pb - ob)
    env.close()
    return counts, np.array(gaps)


@pytest.mark.parametrize("name", ARMS)
def test_analytic_executor_never_misses_a_pybullet_contact(name):
    counts, gaps = _agreement(name, 6, 500)
    assert counts["runs"] >= 8
    if gaps.size:
        assert gaps.max() <= CLEARANCE_TOL, gaps.max()


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_analytic_executor_never_misses_a_pybullet_contact_on_many_episodes(name):
    counts, gaps = _agreement(name, 150, 10_000)
    assert counts["runs"] >= 200 and counts["collided"] > 0
    assert gaps.max() <= CLEARANCE_TOL, gaps.max()
    print(name, counts, "clearance gap median, max (m):", float(np.median(gaps)), float(gaps.max()))


def _classification_agrees(name, seeds):
    env = gym.make("RoboTraj/ViaPointArm-v0", robot=name, physics=False).unwrapped
    blocked = 0
    for seed in seeds:
        env.reset(seed=seed)
        s = env.scenario
        pb = env.task.classified_pybullet(s)
        assert pb.blocked == s.blocked, (name, seed)
        assert pb.extra["decided"] == s.extra["decided"], (name, seed)
        if s.extra["decided"]:  # by the margin
            clear = np.asarray(pb.line_clearance)
            assert np.all((clear <= -0.03) | (clear >= 0.03)), (name, seed, clear)
        if s.witness is not None:  # a reported witness really succeeds in PyBullet
            trajectory = env.plan(s.witness, s.start, s.goal).trajectory
            outcome, _ = _pybullet_run(env, trajectory)
            assert not outcome.collided, (name, seed, outcome.first_contact)
        blocked += bool(s.blocked)
    env.close()
    return blocked


@pytest.mark.parametrize("name", ARMS)
def test_generator_classification_is_pybullets(name):
    _classification_agrees(name, range(4))


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_generator_classification_is_pybullets_on_many_seeds(name):
    blocked = _classification_agrees(name, range(100, 160))
    assert 0 < blocked < 60


def test_env_passes_check_env_and_the_analytic_check_is_the_default():
    env = gym.make("RoboTraj/ViaPointArm-v0", physics=False, robot="xarm6")
    assert env.unwrapped.collision_check == "analytic"
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    with pytest.raises(ValueError, match="collision_check"):
        gym.make("RoboTraj/ViaPointArm-v0", physics=False, collision_check="exact")


def test_speed_capped_model_and_the_capsules_copy():
    env = gym.make("RoboTraj/ViaPointArm-v0", physics=False, robot="xarm6").unwrapped
    task = env.task
    capped = copy.deepcopy(task.robot)  # no recursion through __getattr__
    np.testing.assert_array_equal(capped.velocity_limits, task.robot.velocity_limits)
    geometry = pickle.loads(pickle.dumps(task.geometry))
    q = np.asarray(task.model.home, dtype=float)
    np.testing.assert_allclose(geometry.link_positions(q), task.geometry.link_positions(q))
    env.close()


def test_link_pair_table_never_exceeds_pybullets_distance():
    """The iiwa's links 5 and 7 (the capsules cannot separate them): the table bound is below PyBullet's distance.

    Poses anywhere in the limits and, more of them, where the two links come
    close (joint 6 near its limits); the table rules out most poses where
    PyBullet finds the links apart, and none where they touch.
    """
    from robotraj_gym.sim.kinematic import link_pair_distances

    env = gym.make("RoboTraj/ViaPointArm-v0", robot="kuka_iiwa", physics=False).unwrapped
    try:
        geometry = env.task.geometry
        assert geometry._pairs and all(table is not None for table in geometry._tables)
        lo, hi = np.asarray(env.task.model.joint_limits, dtype=float).T
        rng = np.random.default_rng(41)
        qs = rng.uniform(lo, hi, size=(1500, len(lo)))
        close = rng.uniform(1.6, hi[5], size=500) * rng.choice([-1.0, 1.0], size=500)
        qs[:500, 5] = close
        distance = link_pair_distances(env.world.raw_sim, qs, geometry._pairs, 0.2)
        bound = geometry._table_lower(qs)
        assert (bound <= distance + 1e-9).all()
        assert not (bound[distance <= 0.0] > 0.0).any()
        apart = distance > 0.02
        assert apart.any() and (bound[apart] > 0.0).mean() > 0.95
        # the same table for every env of the arm, and poses beyond the limits are not bounded
        again = gym.make("RoboTraj/ViaPointArm-v0", robot="kuka_iiwa", physics=False).unwrapped
        assert again.task.geometry._tables[0] is geometry._tables[0]
        again.close()
        beyond = np.tile(np.asarray(env.task.model.home, dtype=float), (1, 1))
        beyond[0, 5] = hi[5] + 0.2
        assert np.isneginf(geometry._table_lower(beyond)).all()
    finally:
        env.close()
