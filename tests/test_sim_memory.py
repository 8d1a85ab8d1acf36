"""The process does not grow: resets restore a saved state, obstacles share shapes and reuse bodies.

PyBullet frees neither a shape a body has used nor all of a removed body
(see :mod:`robotraj_gym.sim._shapes`); before obstacles shared shapes and
parked bodies, each episode of an env with physics kept about 5.4 KB.
"""

import gc
import sys

import gymnasium as gym
import numpy as np
import pytest

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs._arm_task import CUBE_HALF_SIZES, SPHERE_RADII
from robotraj_gym.envs._world import Obstacle, SimWorld
from robotraj_gym.planning import lspb
from robotraj_gym.sim import MAX_SPARE_BODIES, SIZE_QUANTUM, Simulator

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/statm")

MB = 2**20


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


@pytest.mark.parametrize("with_obstacle", [False, True])
def test_a_thousand_reset_execute_cycles_grow_rss_by_less_than_5_mb(with_obstacle):
    with Simulator("planar2r") as sim:
        if with_obstacle:
            sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        program = lspb([0.0, 0.5], [0.2, 0.6], tf=0.05, acc=400.0)  # 10 ticks
        for _ in range(100):  # warm up allocators and caches
            sim.reset()
            sim.execute(program)
        before = rss_bytes()
        for _ in range(1000):
            sim.reset(np.array([0.1, 0.2]))
            log = sim.execute(program)
        grown = rss_bytes() - before
    assert log.ticks == 10
    assert grown < 5 * 2**20, f"RSS grew by {grown / 2**20:.2f} MB"


# ------------------------------------------------------------ shapes, bodies
def test_spheres_of_one_rounded_radius_share_their_shapes():
    with Simulator("planar2r") as sim:
        a = sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        b = sim.add_sphere([1.0, 1.0, 0.1], 0.1 + 0.4 * SIZE_QUANTUM)  # rounds to 0.1
        c = sim.add_sphere([1.0, -1.0, 0.1], 0.1, color=(0.1, 0.2, 0.9, 1.0))  # same collision shape
        d = sim.add_box([-1.0, 0.0, 0.1], [0.1, 0.1, 0.1])
        info = sim.shape_cache.info()
        radii = [sim.client.getVisualShapeData(body)[0][3][0] for body in (a, b, c)]
        extents = sim.client.getVisualShapeData(d)[0][3]
        aabb = sim.client.getAABB(b)
    assert (info.collision_shapes, info.visual_shapes, info.hits, info.misses) == (2, 3, 1, 3)
    assert radii == [0.1, 0.1, 0.1]  # exactly: sizes on the millimetre grid do not change
    assert np.allclose(extents, [0.2, 0.2, 0.2])  # PyBullet reports a box's full extents
    assert np.allclose(np.subtract(aabb[1], aabb[0]), 0.2, atol=2e-3)  # the collision shape too (AABB margin)


def test_continuous_radii_make_at_most_one_shape_per_millimetre():
    rng = np.random.default_rng(3)
    with Simulator("planar2r") as sim, sim.obstacle_changes():  # one save of the state for all
        for radius in rng.uniform(0.02, 0.4, 1000):
            sim.remove_obstacle(sim.add_sphere([0.0, -2.0, 0.1], radius))
        info = sim.obstacle_bodies.info()
        bodies = sim.client.getNumBodies()
    assert info.shapes.collision_shapes <= 381  # 0.020 .. 0.400 m in 1 mm steps
    assert info.shapes.hits >= 1000 - 381
    assert info.spare == MAX_SPARE_BODIES
    assert bodies == 2 + MAX_SPARE_BODIES  # the floor, the arm and the parked bodies


def test_a_removed_obstacle_is_parked_and_its_body_reused():
    with Simulator("planar2r") as sim:
        bodies = sim.client.getNumBodies()
        ball = sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        sim.remove_obstacle(ball)
        again = sim.add_sphere([0.0, 1.25, 0.1], 0.1)
        other = sim.add_sphere([0.0, 1.25, 0.1], 0.15)
        info = sim.obstacle_bodies.info()
        position = sim.client.getBasePositionAndOrientation(again)[0]
        assert sim.obstacles == (again, other)
        assert (again, info.made, info.reused, info.spare) == (ball, 2, 1, 0)
        assert np.allclose(position, [0.0, 1.25, 0.1])
        assert sim.client.getNumBodies() == bodies + 2
        with pytest.raises(ValueError, match="not an obstacle"):
            sim.remove_obstacle(12345)


def test_parked_bodies_touch_nothing_and_show_nowhere():
    sweep = lspb([0.0, 0.0], [np.pi, 0.0], tf=2.0, acc=4.0)  # link 2 sweeps through (0, 1.5)
    with Simulator("planar2r") as fresh:
        ball = fresh.add_sphere([0.0, 1.5, 0.1], 0.1)
        expected, picture = fresh.execute(sweep), fresh.render(80, 60)
        fresh.remove_obstacle(ball)
        empty, empty_picture = fresh.execute(sweep), fresh.render(80, 60)
    with Simulator("planar2r") as churned:
        with churned.obstacle_changes():
            for radius in (0.1, 0.15, 0.1, 0.2, 0.125):
                churned.remove_obstacle(churned.add_sphere([0.0, 1.5, 0.1], radius))
        assert not churned.execute(sweep).contacts  # four parked bodies, nothing in the way
        assert np.array_equal(churned.render(80, 60), empty_picture)
        churned.add_sphere([0.0, 1.5, 0.1], 0.1)
        log, churned_picture = churned.execute(sweep), churned.render(80, 60)
    assert expected.collided and not empty.collided
    assert np.array_equal(log.q, expected.q) and np.array_equal(log.torque, expected.torque)
    assert [c._replace(body=0) for c in log.contacts] == [c._replace(body=0) for c in expected.contacts]
    assert np.array_equal(churned_picture, picture)


# ----------------------------------------------------------------- env resets
def _grown_over_resets(env, rng, resets: int, warm_up: int) -> int:
    """RSS growth over ``resets`` resets with random obstacles of the env's radii, after ``warm_up`` of them."""
    radii = np.asarray(env.unwrapped.task.radii)
    most = env.unwrapped.max_obstacles

    def reset() -> None:
        m = int(rng.integers(1, most + 1))
        table = np.column_stack([rng.uniform(-1.6, 1.6, (m, 2)), rng.choice(radii, m)])
        env.reset(options={"obstacles": table.tolist()})

    env.reset(seed=0)
    env.step(env.action_space.sample())  # opens the simulator: from now on every reset syncs its obstacles
    for _ in range(warm_up):
        reset()
    gc.collect()
    before = rss_bytes()
    for _ in range(resets):
        reset()
    gc.collect()
    return rss_bytes() - before


def test_five_hundred_env_resets_with_physics_grow_rss_by_less_than_1_mb():
    env = gym.make("RoboTraj/ViaPoint2R-v0")  # physics=True, its default
    try:
        grown = _grown_over_resets(env, np.random.default_rng(0), resets=500, warm_up=200)
    finally:
        env.close()
    assert grown < 1 * MB, f"RSS grew by {grown / MB:.2f} MB over 500 resets"  # was about 2.8 MB


@pytest.mark.slow
def test_ten_thousand_env_resets_with_physics_grow_rss_by_at_most_2_mb():
    env = gym.make("RoboTraj/ViaPoint2R-v0")
    try:
        grown = _grown_over_resets(env, np.random.default_rng(1), resets=10_000, warm_up=300)
    finally:
        env.close()
    assert grown <= 2 * MB, f"RSS grew by {grown / MB:.2f} MB over 10,000 resets"  # was about 54 MB


@pytest.mark.slow
def test_the_arm_envs_obstacle_churn_does_not_grow_rss():
    """The arm env's obstacles (spheres and cubes of its sizes) replaced as its resets do, on the iiwa."""
    rng = np.random.default_rng(2)
    world = SimWorld("kuka_iiwa")

    def obstacles() -> list[Obstacle]:
        drawn = []
        for _ in range(int(rng.integers(1, 4))):
            centre = (*rng.uniform(-0.8, 0.8, 2), rng.uniform(0.2, 1.0))
            if rng.random() < 0.5:
                drawn.append(Obstacle("box", centre, (float(rng.choice(CUBE_HALF_SIZES)),) * 3))
            else:
                drawn.append(Obstacle("sphere", centre, (float(rng.choice(SPHERE_RADII)),)))
        return drawn

    try:
        world.sim  # noqa: B018 - makes the simulator
        for _ in range(200):
            world.set_obstacles(obstacles())
            world.sim  # noqa: B018 - the obstacles reach PyBullet when the simulator is used, as in a step
        gc.collect()
        before = rss_bytes()
        for _ in range(1500):
            world.set_obstacles(obstacles())
            world.sim  # noqa: B018
        gc.collect()
        grown = rss_bytes() - before
        info = world.sim.obstacle_bodies.info()
    finally:
        world.close()
    assert info.removed == 0 and info.shapes.collision_shapes == len(SPHERE_RADII) + len(CUBE_HALF_SIZES)
    assert grown < 1 * MB, f"RSS grew by {grown / MB:.2f} MB over 1500 obstacle changes"  # was about 8 MB
