"""Capsule models of the URDF arms (robotraj_gym.robots.capsules), with PyBullet as the oracle.

PyBullet runs in clients of the tests' own (the arm's URDF loaded as the
simulator loads it, fixed base at the origin, Panda's fingers held), so the
capsules are judged by the collision geometry PyBullet really uses:

* the batched forward kinematics against ``getLinkState`` link frames;
* the clearance of the outer capsules never exceeds PyBullet's
  ``getClosestPoints`` distance (so no collision is missed), the inner
  capsules' never falls below it by more than ``INNER_TOL``, on thousands
  of configurations with an obstacle at or near a link;
* the straight-move check against PyBullet sampled densely along the same move.

Tolerances (m):

* ``OUTER_TOL = 0``: outer clearance <= PyBullet's, with no allowance. The
  outer radii carry ``SAFETY`` (0.5 mm) beyond Bullet's 1 mm margin for
  PyBullet's single-precision poses and its penetration depth (EPA); the
  smallest gap measured was 0.5 mm, the fit itself touching the hull.
* ``INNER_TOL = 1e-3``: PyBullet <= inner clearance + 1 mm. Bullet rounds a
  box's edges by its 1 mm margin (up to 0.73 mm more clearance at a corner
  than the sharp box used here) and EPA's depth is approximate.
* How loose the bracket is, is measured and held under ceilings (median
  and 95th percentile of PyBullet minus outer, inner minus PyBullet).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pybullet
import pybullet_data
import pytest
from pybullet_utils.bullet_client import BulletClient
from scipy.spatial.transform import Rotation

from robotraj_gym.robots import load_arm
from robotraj_gym.robots.capsules import (
    BULLET_MARGIN,
    SAFETY,
    ArmCapsules,
    Obstacles,
    arm_capsules,
    capsule_clearance,
    segment_box_distance,
)
from robotraj_gym.validation import InvalidArgumentError

ARM_NAMES = ("kuka_iiwa", "panda", "xarm6")
OUTER_TOL = 0.0
INNER_TOL = 1e-3
N_POSES = 2000  # per arm, half spheres, half boxes
SPHERE_RADII = (0.06, 0.08, 0.1)
CUBE_HALF_SIZES = (0.05, 0.07)


class Peer:
    """The arm in a PyBullet client of its own, with one sphere or box to measure against."""

    def __init__(self, name: str):
        self.arm = load_arm(name)
        self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self.body = self.client.loadURDF(os.fspath(self.arm.urdf_path), useFixedBase=True)
        for index, value in self.arm.fixed_joints.items():
            self.client.resetJointState(self.body, index, value)
        self._obstacles: dict[tuple[str, float, int], int] = {}

    def pose(self, q) -> None:
        for index, value in zip(self.arm.joint_indices, np.asarray(q, dtype=float).tolist(), strict=True):
            self.client.resetJointState(self.body, index, value)

    def obstacle(self, kind: str, size: float, slot: int = 0) -> int:
        key = (kind, float(size), slot)
        if key not in self._obstacles:
            shape = (
                self.client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[size] * 3)
                if kind == "box"
                else self.client.createCollisionShape(pybullet.GEOM_SPHERE, radius=size)
            )
            self._obstacles[key] = self.client.createMultiBody(0.0, shape, -1, [10.0, 10.0, 10.0])
        return self._obstacles[key]

    def place(self, body: int, position, quaternion=(0.0, 0.0, 0.0, 1.0)) -> None:
        self.client.resetBasePositionAndOrientation(body, list(position), list(quaternion))

    def clearance(self, body: int, reach: float = 3.0) -> float:
        points = self.client.getClosestPoints(self.body, body, reach)
        return min(p[8] for p in points) if points else math.inf

    def park(self, body: int) -> None:
        self.place(body, (10.0, 10.0, 10.0))

    def close(self) -> None:
        self.client.disconnect()
        self.arm.close()


@pytest.fixture(scope="module", params=ARM_NAMES)
def peer(request):
    p = Peer(request.param)
    yield p
    p.close()


def _scenes(model: ArmCapsules, lo, hi, rng, n: int):
    """Random poses, each with one obstacle at a random capsule, from 6 cm inside its surface to 8 cm outside."""
    qs = rng.uniform(lo, hi, (n, model.n_joints))
    a, b = model.segments(qs)
    k = rng.integers(model.n_capsules, size=n)
    rows = np.arange(n)
    point = a[rows, k] + rng.uniform(0.0, 1.0, n)[:, None] * (b[rows, k] - a[rows, k])
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    is_box = np.arange(n) % 2 == 1
    size = np.where(is_box, rng.choice(CUBE_HALF_SIZES, n), rng.choice(SPHERE_RADII, n))
    centers = point + direction * (model.outer_radius[k] + size + rng.uniform(-0.06, 0.08, n))[:, None]
    quats = Rotation.random(n, random_state=int(rng.integers(2**31))).as_quat()
    quats[~is_box] = (0.0, 0.0, 0.0, 1.0)
    return qs, is_box, size, centers, quats


def _per_pose_clearance(model, qs, is_box, size, centers, quats, *, inner: bool):
    """Smallest capsule clearance of each pose to its own obstacle (vectorised over the poses)."""
    a, b = model.segments(qs, inner=inner)
    radius = model.radii(inner=inner)
    out = np.empty(len(qs))
    spheres = ~is_box
    d = b[spheres] - a[spheres]
    c = centers[spheres][:, None, :]
    t = np.clip(((c - a[spheres]) * d).sum(-1) / (d * d).sum(-1).clip(1e-300), 0.0, 1.0)
    dist = np.linalg.norm(a[spheres] + t[..., None] * d - c, axis=-1)
    out[spheres] = (dist - radius - size[spheres][:, None]).min(axis=1)
    rot = Rotation.from_quat(quats[is_box]).as_matrix()  # box to world
    la = np.einsum("nki,nij->nkj", a[is_box] - centers[is_box][:, None, :], rot)
    lb = np.einsum("nki,nij->nkj", b[is_box] - centers[is_box][:, None, :], rot)
    half = np.broadcast_to(size[is_box][:, None, None], la.shape)
    out[is_box] = (segment_box_distance(la, lb, half) - radius).min(axis=1)
    return out


def _one(is_box: bool, size: float, center, quat) -> Obstacles:
    rot = Rotation.from_quat(quat).as_matrix()[None]
    return Obstacles(np.array([is_box]), np.asarray(center, dtype=float)[None], np.full((1, 3), size), rot)


# ------------------------------------------------------------- kinematics
def test_fk_matches_pybullet_link_frames(peer):
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(7)
    lo, hi = peer.arm.joint_limits.T
    qs = rng.uniform(lo, hi, (200, peer.arm.n_joints))
    rot, pos = model.link_frames(qs)
    assert rot.shape == (200, len(model.link_names), 3, 3)
    links = list(range(peer.client.getNumJoints(peer.body)))
    worst_p = worst_r = 0.0
    for q, r, p in zip(qs, rot, pos, strict=True):
        peer.pose(q)
        for state, link in zip(
            peer.client.getLinkStates(peer.body, links, computeForwardKinematics=1), links, strict=True
        ):
            worst_p = max(worst_p, float(np.abs(np.asarray(state[4]) - p[link + 1]).max()))
            R = Rotation.from_quat(state[5]).as_matrix()
            worst_r = max(worst_r, float(np.abs(R - r[link + 1]).max()))
    # PyBullet reports single precision: about 6e-8 m at 1 m
    assert worst_p < 1e-6
    assert worst_r < 1e-5
    # the base sits at the origin, and one configuration gives the same frames as a stack of one
    np.testing.assert_allclose(pos[:, 0], 0.0)
    one_rot, one_pos = model.link_frames(qs[3])
    np.testing.assert_array_equal(one_pos, pos[3])
    np.testing.assert_array_equal(one_rot, rot[3])


def test_outer_capsules_contain_every_hull_vertex(peer):
    """Every vertex PyBullet collides lies inside its link's outer capsules, the margin to spare."""
    model = arm_capsules(peer.arm)
    client, body = peer.arm._bullet, peer.arm._body
    for link in range(-1, client.getNumJoints(body)):
        pieces = ArmCapsules._pieces(client, body, link)
        if not pieces:
            continue
        caps = [k for k, name in enumerate(model.capsule_links) if name == model.link_names[link + 1]]
        points = np.concatenate(pieces)
        a, b = model.outer_a[caps], model.outer_b[caps]
        d = b - a
        t = np.clip(np.einsum("pkj,kj->pk", points[:, None, :] - a, d) / np.einsum("kj,kj->k", d, d).clip(1e-300), 0, 1)
        dist = np.linalg.norm(points[:, None, :] - (a + t[..., None] * d), axis=-1) - model.outer_radius[caps]
        assert dist.min(axis=1).max() <= -(BULLET_MARGIN + SAFETY) + 1e-9, model.link_names[link + 1]


# -------------------------------------------------------------- clearance
def test_clearance_brackets_pybullet(peer):
    """outer <= PyBullet <= inner + INNER_TOL on N_POSES poses, a good share of them in contact."""
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(11)
    lo, hi = peer.arm.joint_limits.T
    qs, is_box, size, centers, quats = _scenes(model, lo, hi, rng, N_POSES)
    pb = np.empty(N_POSES)
    for i in range(N_POSES):
        body = peer.obstacle("box" if is_box[i] else "sphere", size[i])
        peer.place(body, centers[i], quats[i])
        peer.pose(qs[i])
        pb[i] = peer.clearance(body)
        peer.park(body)
    outer = _per_pose_clearance(model, qs, is_box, size, centers, quats, inner=False)
    inner = _per_pose_clearance(model, qs, is_box, size, centers, quats, inner=True)
    for i in range(0, N_POSES, 40):  # the batched kernel as the API gives it, pose by pose
        obstacle = _one(bool(is_box[i]), size[i], centers[i], quats[i])
        assert model.clearance(qs[i], obstacle).min() == pytest.approx(outer[i], abs=1e-12)
        assert model.clearance(qs[i], obstacle, inner=True).min() == pytest.approx(inner[i], abs=1e-12)
        assert bool(model.touches(qs[i], obstacle)[0]) == bool(outer[i] <= 0.0)
    touching = pb <= 0.0
    assert 0.3 < touching.mean() < 0.8  # the scenes reach both sides of contact
    assert np.mean(np.abs(pb) < 0.03) > 0.25  # and many are near it
    # no missed collision, and never more clearance than PyBullet
    assert (outer[touching] <= 0.0).all()
    assert (outer <= pb + OUTER_TOL).all(), float((outer - pb).max())
    # the inner capsules prove contact: PyBullet comes at least as close (up to the box rounding)
    assert (pb <= inner + INNER_TOL).all(), float((pb - inner).max())
    assert ((inner < -INNER_TOL) <= touching).all()
    # how loose the bracket is (m): measured 8-13 mm median below, 14-21 mm above
    below, above = pb - outer, inner - pb
    assert np.median(below) < 0.02 and np.percentile(below, 95) < 0.045
    assert np.median(above) < 0.03 and np.percentile(above, 95) < 0.06


def test_capsule_clearance_shapes_and_batches():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 5, 3))
    b = a + rng.normal(scale=0.2, size=(4, 5, 3))
    radius = rng.uniform(0.01, 0.05, 5)
    obstacles = Obstacles.from_shapes(
        [
            _Shape("sphere", (0.1, 0.2, 0.3), (0.05,)),
            _Shape("box", (0.0, -0.3, 0.1), (0.05, 0.1, 0.02), (0.0, 0.0, 0.3826834, 0.9238795)),
        ]
    )
    out = capsule_clearance(a, b, radius, obstacles)
    assert out.shape == (4, 5, 2)
    for n in range(4):
        for k in range(5):
            single = capsule_clearance(a[n, k][None], b[n, k][None], radius[k : k + 1], obstacles)
            np.testing.assert_allclose(single[0], out[n, k], rtol=0, atol=1e-12)
    # a sphere is a capsule of length zero: the distance of the centres less the radii
    np.testing.assert_allclose(
        capsule_clearance(a[:, :1], a[:, :1], radius[:1], obstacles)[:, 0, 0],
        np.linalg.norm(a[:, 0] - (0.1, 0.2, 0.3), axis=1) - radius[0] - 0.05,
        rtol=0,
        atol=1e-12,
    )


class _Shape:
    def __init__(self, kind, position, size, orientation=None):
        self.kind, self.position, self.size = kind, position, size
        if orientation is not None:
            self.orientation = orientation


def test_segment_box_distance_against_dense_sampling_and_pybullet_capsules():
    """Apart: the exact distance (dense sampling never finds less). Overlapping: PyBullet's capsule-box depth."""
    rng = np.random.default_rng(5)
    n = 2000
    a = rng.uniform(-0.25, 0.25, (n, 3))
    b = a + rng.normal(scale=0.12, size=(n, 3))
    b[:200, 1:] = a[:200, 1:]  # parallel to a box axis
    b[200:300] = a[200:300]  # points
    half = rng.uniform(0.02, 0.1, (n, 3))
    d = segment_box_distance(a, b, half)
    t = np.linspace(0.0, 1.0, 1001)
    p = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
    excess = p - np.clip(p, -half[:, None], half[:, None])
    dense = np.sqrt((excess**2).sum(-1)).min(axis=1)
    apart = dense > 0.0
    assert apart.mean() > 0.5 and (~apart).sum() > 60
    assert (d[apart] <= dense[apart] + 1e-12).all()
    assert np.abs(d[apart] - dense[apart]).max() < 2e-4  # the dense grid's own resolution
    assert (d[~apart] <= 1e-9).all()
    # overlapping and near: PyBullet's capsule against its box (Bullet rounds box edges by 1 mm)
    client = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        worst = 0.0
        checked = 0
        for i in np.flatnonzero(np.abs(d) < 0.05)[:400]:
            length = float(np.linalg.norm(b[i] - a[i]))
            if length < 1e-3:
                continue
            radius = 0.01
            cap = client.createCollisionShape(pybullet.GEOM_CAPSULE, radius=radius, height=length)
            box = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half[i].tolist())
            axis = (b[i] - a[i]) / length
            turn = Rotation.align_vectors([axis], [[0.0, 0.0, 1.0]])[0]  # capsule along its local z
            c_body = client.createMultiBody(0.0, cap, -1, ((a[i] + b[i]) / 2).tolist(), turn.as_quat().tolist())
            b_body = client.createMultiBody(0.0, box, -1, [0.0, 0.0, 0.0])
            points = client.getClosestPoints(c_body, b_body, 1.0)
            ours = d[i] - radius
            theirs = min(p[8] for p in points)
            worst = max(worst, abs(ours - theirs))
            assert ours <= theirs + 1e-4  # the sharp box is the larger one
            client.removeBody(c_body)
            client.removeBody(b_body)
            checked += 1
        assert checked > 100
        assert worst < 1.5e-3
    finally:
        client.disconnect()


def test_floor_clearance_brackets_pybullet_plane(peer):
    model = arm_capsules(peer.arm)
    plane = peer.client.loadURDF(os.path.join(pybullet_data.getDataPath(), "plane.urdf"))
    try:
        rng = np.random.default_rng(13)
        lo, hi = peer.arm.joint_limits.T
        qs = rng.uniform(lo, hi, (300, peer.arm.n_joints))
        outer = model.floor_clearance(qs)
        inner = model.floor_clearance(qs, inner=True)
        moving = np.array([name != model.link_names[0] and name != "link_base" for name in model.capsule_links])
        names = model.link_names
        index = {name: i - 1 for i, name in enumerate(names)}
        for q, o, n_ in zip(qs, outer, inner, strict=True):
            peer.pose(q)
            for link in sorted({model.capsule_links[k] for k in np.flatnonzero(moving)}):
                points = peer.client.getClosestPoints(peer.body, plane, 3.0, linkIndexA=index[link])
                theirs = min(p[8] for p in points)
                caps = [k for k, name in enumerate(model.capsule_links) if name == link]
                assert o[caps].min() <= theirs
                assert theirs <= n_[caps].min() + INNER_TOL
    finally:
        peer.client.removeBody(plane)


# ---------------------------------------------------------- straight move
def _env_like_move(arm, rng):
    """Start and goal as ViaPointArm draws them: home +- 0.6 rad, 0.15 rad inside the limits, 0.6-1.4 rad apart."""
    lo, hi = arm.joint_limits[:, 0] + 0.15, arm.joint_limits[:, 1] - 0.15
    home = np.clip(arm.home, lo, hi)
    start = np.clip(home + rng.uniform(-0.6, 0.6, home.size), lo, hi)
    for _ in range(50):
        goal = np.clip(home + rng.uniform(-0.6, 0.6, home.size), lo, hi)
        if 0.6 <= np.linalg.norm(goal - start) <= 1.4:
            break
    return start, goal


def _obstacles_near(model, start, goal, rng, count=3, touching=True):
    """Spheres and boxes around the links half-way: the first on a link (when ``touching``), the others beside."""
    a, b = model.segments(start + rng.uniform(0.25, 0.75) * (goal - start))
    shapes = []
    for i in range(count):
        k = int(rng.integers(model.n_capsules // 3, model.n_capsules))
        point = a[k] + rng.uniform() * (b[k] - a[k])
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        is_box = rng.random() < 0.5
        size = float(rng.choice(CUBE_HALF_SIZES if is_box else SPHERE_RADII))
        gap = rng.uniform(-0.06, 0.0) if touching and i == 0 else rng.uniform(0.08, 0.3)
        center = point + direction * (model.outer_radius[k] + size + gap)
        shapes.append(_Shape("box" if is_box else "sphere", tuple(center), (size,) * (3 if is_box else 1)))
    return shapes


def _pybullet_move(peer, model, start, goal, shapes, error=0.002):
    """PyBullet's smallest clearance per obstacle along the straight move, sampled so no pose moves more than 2 error."""
    travel = float(model.travel(start, goal).max())
    n = math.ceil(travel / (2 * error)) + 1
    bodies = [peer.obstacle(shape.kind, shape.size[0], slot) for slot, shape in enumerate(shapes)]
    best = np.full(len(shapes), math.inf)
    for body, shape in zip(bodies, shapes, strict=True):
        peer.place(body, shape.position)
    for s in np.linspace(0.0, 1.0, n):
        peer.pose(start + s * (goal - start))
        for i, body in enumerate(bodies):
            best[i] = min(best[i], peer.clearance(body, 1.0))
    for body in bodies:
        peer.park(body)
    return best, travel / (2 * (n - 1))


def test_straight_move_brackets_dense_pybullet(peer):
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(17)
    checked = blocked = 0
    touched, apart = [], []
    for i in range(8):
        start, goal = _env_like_move(peer.arm, rng)
        shapes = _obstacles_near(model, start, goal, rng, touching=i % 2 == 0)
        obstacles = Obstacles.from_shapes(shapes)
        move = model.straight_move(start, goal, obstacles)
        theirs, their_error = _pybullet_move(peer, model, start, goal, shapes)
        finite = np.isfinite(theirs)
        assert (move.lower[finite] <= theirs[finite] + OUTER_TOL).all()
        assert (theirs[finite] <= move.upper[finite] + INNER_TOL + their_error).all()
        assert (move.lower <= move.clearance).all() and (move.clearance - move.lower <= move.max_error + 1e-12).all()
        assert move.may_collide >= bool((theirs <= 0.0).any())
        checked += 1
        blocked += bool((theirs <= 0.0).any())
        touched += theirs[theirs <= 0.0].tolist()
        apart += theirs[theirs > 0.0].tolist()
    assert 0 < blocked < checked
    assert len(touched) >= 4 and len(apart) >= 4 and min(apart) < 0.05  # both sides, some of them close


def test_straight_move_bound_holds_on_a_dense_capsule_sweep():
    """``lower`` is a bound of the continuous minimum: a 20 000-pose sweep of the same capsules never goes below it."""
    arm = load_arm("kuka_iiwa")
    try:
        model = arm_capsules(arm)
        rng = np.random.default_rng(19)
        for _ in range(5):
            start, goal = _env_like_move(arm, rng)
            obstacles = Obstacles.from_shapes(_obstacles_near(model, start, goal, rng))
            move = model.straight_move(start, goal, obstacles, max_error=0.001)
            s = np.linspace(0.0, 1.0, 20001)
            sweep = model.clearance(start + s[:, None] * (goal - start), obstacles).min(axis=(0, 1))
            sweep_error = float(model.travel(start, goal).max()) / (2 * 20000)  # the sweep's own step
            assert (move.lower <= sweep + 1e-12).all()
            assert (sweep <= move.clearance + sweep_error).all()
            assert (move.clearance - sweep <= 0.001 + 1e-12).all()
            floor = model.floor_clearance(start + s[:, None] * (goal - start)).min(axis=0)
            assert (move.floor_lower <= floor + 1e-12).all()
    finally:
        arm.close()


def test_clearance_bound_is_exact_below_its_limit_and_a_lower_bound_above():
    """The batched check the generator places obstacles with: exact up to ``limit``, never above the exact value."""
    arm = load_arm("kuka_iiwa")
    try:
        model = arm_capsules(arm)
        rng = np.random.default_rng(23)
        start, goal = _env_like_move(arm, rng)
        obstacles = Obstacles.from_shapes(_obstacles_near(model, start, goal, rng, count=12))
        qs = start + np.linspace(0.0, 1.0, 7)[:, None] * (goal - start)
        exact = model.clearance(qs, obstacles)
        a, b = model.ends(qs)
        assert a.shape == b.shape == (3, 7, model.n_capsules)
        for limit in (0.0, 0.05, 0.2):
            bound = model.clearance_bound(qs, obstacles, limit)
            np.testing.assert_allclose(bound, model.clearance_bound_ends(a, b, obstacles, limit))
            assert (bound <= exact + 1e-12).all()
            near = exact <= limit
            np.testing.assert_allclose(bound[near], exact[near], atol=1e-12)
            assert (bound[~near] > limit - 1e-12).all() or not (~near).any()
    finally:
        arm.close()


def test_path_check_finds_every_contact_up_to_the_first_and_bounds_the_minimum(peer):
    """:meth:`ArmCapsules.path_check` against every tick evaluated: the same first contact, ``lower <= min <= best``."""
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(23)
    for _ in range(6):
        start, goal = _env_like_move(peer.arm, rng)
        obstacles = Obstacles.from_shapes(_obstacles_near(model, start, goal, rng, touching=rng.random() < 0.5))
        s = np.linspace(0.0, 1.0, int(rng.integers(200, 900)))[:, None]
        qs = start + (0.5 - 0.5 * np.cos(np.pi * s)) * (goal - start)  # ticks of a smooth move
        check = model.path_check(qs, obstacles, tol=0.002)
        every = model.clearance(qs, obstacles).min(axis=1)  # (N, M)
        floor = model.floor_clearance(qs)[:, model.moving]
        pairs = model.self_clearance(qs)
        assert (check.lower <= every.min(axis=0) + 1e-12).all()
        near = check.best < 0.1  # farther, a box keeps a cheap lower bound
        assert (every.min(axis=0)[near] <= check.best[near] + 1e-12).all()
        assert (check.best[near] - check.lower[near] <= 0.002 + 1e-12).all()
        touching = (every <= 0.0).any(axis=1) | (floor <= 0.0).any(axis=1)
        obstacle, floor_hit, _ = check.contact_ticks(np.flatnonzero(model.moving))
        found = check.ticks[obstacle | floor_hit]
        if touching.any():
            first = int(np.flatnonzero(touching)[0])
            assert found.size and int(found[0]) == first
            pair_first = np.flatnonzero((pairs[: first + 1] <= 0.0).any(axis=1))
            assert set(pair_first.tolist()) <= set(check.ticks.tolist())  # every possible self contact before it
        else:
            assert not found.size


def test_capsule_ends_follow_the_link_frames_for_few_and_many_poses(peer):
    """The segment ends (the compiled chain, :mod:`robots._kernels`) are the numpy link frames', for few and many poses."""
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(31)
    lo, hi = peer.arm.joint_limits[:, 0], peer.arm.joint_limits[:, 1]
    qs = rng.uniform(lo, hi, size=(150, model.n_joints))
    rot, pos = model.link_frames(qs)  # (N, L + 1, 3, 3), (N, L + 1, 3): checked against PyBullet above
    frame = model.capsule_link_index + 1
    many = model.all_ends(qs)
    for ends, local in zip(many, (model.outer_a, model.outer_b, model.inner_a, model.inner_b), strict=True):
        expected = np.einsum("nkij,kj->nki", rot[:, frame], local) + pos[:, frame]  # (N, K, 3)
        np.testing.assert_allclose(np.moveaxis(ends, 0, -1), expected, rtol=0, atol=1e-12)
    for i in range(0, len(qs), 37):  # one pose at a time: the other code path
        for one, every in zip(model.all_ends(qs[i : i + 1]), many, strict=True):
            np.testing.assert_allclose(one[:, 0], every[:, i], rtol=0, atol=1e-12)


def test_capsule_clearance_is_the_same_for_few_and_many_segments():
    """1800 segments at once or one pose at a time: the same values, and spheres within sampled distances."""
    rng = np.random.default_rng(5)
    a = rng.normal(scale=0.4, size=(300, 6, 3))  # 1800 segments
    b = a + rng.normal(scale=0.2, size=a.shape)
    radius = rng.uniform(0.01, 0.05, 6)
    obstacles = Obstacles.from_shapes(
        [
            _Shape("sphere", (0.1, 0.2, 0.3), (0.05,)),
            _Shape("box", (0.0, -0.3, 0.1), (0.05, 0.1, 0.02)),
            _Shape("sphere", (-0.2, 0.0, 0.1), (0.08,)),
            _Shape("sphere", (0.3, -0.1, -0.2), (0.1,)),
        ]
    )
    every = capsule_clearance(a, b, radius, obstacles)
    rows = np.stack([capsule_clearance(a[n], b[n], radius, obstacles) for n in range(len(a))])
    np.testing.assert_allclose(every, rows, rtol=0, atol=1e-12)
    # the spheres against the distance of sampled points of the segments (an upper bound, within the sampling)
    s = np.linspace(0.0, 1.0, 201)[:, None, None, None]
    points = a[None] + s * (b - a)[None]  # (S, N, K, 3)
    for j in (0, 2, 3):
        sampled = np.linalg.norm(points - obstacles.centers[j], axis=-1).min(axis=0) - radius - obstacles.sizes[j, 0]
        assert (every[..., j] <= sampled + 1e-12).all()
        assert (sampled - every[..., j] <= 0.01).all()


def _reference_clearance(a, b, radius, obstacles):
    """Capsule clearance ``(N, K, M)`` in plain numpy: boxes by the public ``segment_box_distance`` in each box's
    frame, spheres by the closest point of the segment; the compiled kernel's oracle."""
    out = np.empty((*a.shape[:2], len(obstacles)))
    for m in range(len(obstacles)):
        center, size = obstacles.centers[m], obstacles.sizes[m]
        if obstacles.is_box[m]:
            rot = obstacles.rotations[m]
            out[..., m] = segment_box_distance((a - center) @ rot, (b - center) @ rot, size) - radius
        else:
            d = b - a
            t = np.clip(((center - a) * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
            closest = a + t[..., None] * d
            out[..., m] = np.linalg.norm(closest - center, axis=-1) - radius - size[0]
    return out


def test_compiled_clearance_equals_a_plain_numpy_reference():
    """The compiled kernel against :func:`_reference_clearance` on random capsules, including point-like and
    axis-parallel segments and segments through boxes; with a limit, far boxes keep a lower bound (or ``fill``)."""
    from robotraj_gym.robots.capsules import _clearance3

    rng = np.random.default_rng(41)
    worst = 0.0
    inside = 0
    for trial in range(60):
        n, k = int(rng.integers(1, 30)), int(rng.integers(1, 12))
        a = rng.normal(scale=0.4, size=(n, k, 3))
        b = a + rng.normal(scale=rng.choice([0.0, 0.05, 0.4]), size=a.shape)
        b[..., 0] = np.where(rng.random((n, k)) < 0.3, a[..., 0], b[..., 0])  # parallel to a face
        radius = rng.uniform(0.0, 0.08, k)
        count = int(rng.integers(1, 5))
        rot = Rotation.random(count, random_state=trial).as_matrix()
        boxes = Obstacles.boxes(rng.normal(scale=0.3, size=(count, 3)), rng.uniform(0.05, 0.4, (count, 3)), rot)
        spheres = Obstacles.spheres(rng.normal(scale=0.3, size=(2, 3)), rng.uniform(0.05, 0.3, 2))
        obstacles = Obstacles(
            np.r_[boxes.is_box, spheres.is_box],
            np.r_[boxes.centers, spheres.centers],
            np.r_[boxes.sizes, spheres.sizes],
            np.r_[boxes.rotations, spheres.rotations],
        )
        expected = _reference_clearance(a, b, radius, obstacles)
        got = capsule_clearance(a, b, radius, obstacles)
        worst = max(worst, float(np.abs(got - expected).max()))
        inside += int((expected < -radius[:, None]).sum())  # segments that cross an obstacle: penetration depths
        limit = rng.uniform(-0.05, 0.2, len(obstacles))
        ends = (np.moveaxis(a, -1, 0), np.moveaxis(b, -1, 0))
        bounded = _clearance3(*ends, radius, obstacles, limit)
        exact = expected <= limit
        np.testing.assert_allclose(bounded[exact], expected[exact], rtol=0, atol=1e-12)
        assert (bounded <= expected + 1e-12).all()  # above the limit, a lower bound
        filled = _clearance3(*ends, radius, obstacles, limit, fill=9.0)
        assert set(np.unique(filled[filled != bounded])) <= {9.0}
    assert worst <= 1e-12, worst
    assert inside > 50  # the penetration branch was exercised


def test_path_check_with_the_ends_given_is_the_same(peer):
    """:meth:`ArmCapsules.path_check` with every tick's segment ends given indexes them: the same check."""
    model = arm_capsules(peer.arm)
    rng = np.random.default_rng(29)
    start, goal = _env_like_move(peer.arm, rng)
    obstacles = Obstacles.from_shapes(_obstacles_near(model, start, goal, rng))
    s = np.linspace(0.0, 1.0, 300)[:, None]
    qs = start + (0.5 - 0.5 * np.cos(np.pi * s)) * (goal - start)
    plain = model.path_check(qs, obstacles, tol=0.002)
    given = model.path_check(qs, obstacles, tol=0.002, ends=model.all_ends(qs)[:2])
    np.testing.assert_array_equal(plain.ticks, given.ticks)
    for field in ("outer", "floor", "pairs", "lower", "best"):
        np.testing.assert_allclose(getattr(given, field), getattr(plain, field), rtol=0, atol=1e-12)


# ------------------------------------------------------------- arguments
def test_bad_arguments_raise_typed_errors_that_name_them():
    arm = load_arm("xarm6")
    try:
        model = arm_capsules(arm)
        assert arm_capsules(arm) is model  # built once per URDF
        with pytest.raises(InvalidArgumentError, match=r"obstacles\[0\]\.kind"):
            Obstacles.from_shapes([_Shape("cone", (0, 0, 0), (0.1,))])
        with pytest.raises(InvalidArgumentError, match=r"obstacles\[1\]\.size"):
            Obstacles.from_shapes([_Shape("sphere", (0, 0, 1), (0.1,)), _Shape("box", (0, 0, 1), (0.1, -0.1, 0.1))])
        with pytest.raises(InvalidArgumentError, match=r"obstacles\[0\]\.position"):
            Obstacles.from_shapes([_Shape("sphere", (0, 0, math.nan), (0.1,))])
        with pytest.raises(InvalidArgumentError, match="q_goal"):
            model.straight_move(arm.home, arm.home[:3], Obstacles.from_shapes([]))
        with pytest.raises(InvalidArgumentError, match="max_error"):
            model.straight_move(arm.home, arm.home, Obstacles.from_shapes([]), max_error=0.0)
        with pytest.raises(InvalidArgumentError, match=r"radii\[1\]"):
            Obstacles.spheres([[0, 0, 1], [0, 0, 2]], [0.1, -0.1])
        with pytest.raises(InvalidArgumentError, match="one radius per centre"):
            Obstacles.spheres([[0, 0, 1], [0, 0, 2]], [0.1])
        with pytest.raises(InvalidArgumentError, match="rotations"):
            Obstacles.boxes([[0, 0, 1]], [[0.1, 0.1, 0.1]], np.eye(2)[None])
        two = Obstacles.spheres([[0, 0, 1], [0, 0, 2]], [0.1, 0.2])
        assert len(two) == 2 and len(two.subset([1])) == 1 and two.subset([1]).sizes[0, 0] == 0.2
        empty = model.straight_move(arm.home, arm.home + 0.1, Obstacles.from_shapes([]))
        assert empty.clearance.shape == (0,) and not empty.may_collide
    finally:
        arm.close()
