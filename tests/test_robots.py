"""Robot models: the analytic 2R arm and the URDF arms, against independent oracles.

Oracles: forward kinematics closes every inverse-kinematics round trip;
finite differences of fk check every Jacobian; a second PyBullet client
checks the URDF arms' fk and the 2R's generated URDF; roboticstoolbox-python
checks the 2R and the Panda's flange where the models coincide.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pybullet_utils.bullet_client import BulletClient
from scipy.spatial.transform import Rotation

from robotraj_gym.robots import (
    ORIENTATION_TOL,
    POSITION_TOL,
    IKError,
    JointLimitWarning,
    Planar2R,
    WorkspaceError,
    load_arm,
)

TWO_PI = 2 * math.pi


def wrap(angle):
    return (np.asarray(angle) + math.pi) % TWO_PI - math.pi


# ----------------------------------------------------------------- Planar2R
lengths = st.floats(0.2, 2.0)
fractions = st.floats(0.001, 0.999)
angles = st.floats(-math.pi, math.pi)


@given(l1=lengths, l2=lengths, fraction=fractions, angle=angles, elbow=st.sampled_from(["up", "down"]))
def test_2r_fk_of_ik_is_the_target_on_both_branches(l1, l2, fraction, angle, elbow):
    arm = Planar2R(l1, l2)
    r = arm.inner_radius + fraction * (arm.outer_radius - arm.inner_radius)
    xy = r * np.array([math.cos(angle), math.sin(angle)])
    q = arm.ik(xy, elbow)
    np.testing.assert_allclose(arm.fk(q)[:2], xy, atol=1e-9 * (l1 + l2))
    assert arm.branch(q) in (elbow, None)


@given(q1=angles, q2=st.floats(0.01, math.pi - 0.01), sign=st.sampled_from([1, -1]))
def test_2r_ik_recovers_the_configuration_of_its_branch(q1, q2, sign):
    arm = Planar2R(1.0, 0.7)
    q = np.array([q1, sign * q2])
    back = arm.ik(arm.fk(q)[:2], "up" if sign < 0 else "down")
    np.testing.assert_allclose(wrap(back - q), 0.0, atol=1e-7)


def test_2r_ik_is_vectorised_and_fk_reports_the_tool_angle():
    arm = Planar2R()
    xy = np.array([[1.2, 0.5], [0.3, -1.1], [-0.8, 0.9]])
    q = arm.ik(xy, "down")
    assert q.shape == (3, 2)
    tool = arm.fk(q)
    np.testing.assert_allclose(tool[:, :2], xy, atol=1e-12)
    np.testing.assert_allclose(tool[:, 2], q.sum(axis=1))


def test_2r_jacobian_equals_finite_differences():
    arm = Planar2R(1.3, 0.6)
    rng = np.random.default_rng(1)
    h = 1e-6
    for q in rng.uniform(-math.pi, math.pi, (20, 2)):
        numeric = np.column_stack([(arm.fk(q + h * e)[:2] - arm.fk(q - h * e)[:2]) / (2 * h) for e in np.eye(2)])
        np.testing.assert_allclose(arm.jacobian(q), numeric, atol=1e-8)
    assert arm.jacobian(rng.uniform(size=(4, 3, 2))).shape == (4, 3, 2, 2)


def test_2r_manipulability_vanishes_stretched_and_folded():
    arm = Planar2R(1.0, 0.5)
    for q2 in (0.0, math.pi, -math.pi):
        q = [0.7, q2]
        assert arm.manipulability(q) == pytest.approx(0.0, abs=1e-12)
        assert abs(np.linalg.det(arm.jacobian(q))) == pytest.approx(0.0, abs=1e-12)
        assert arm.is_singular(q, 1e-9)
    q = [0.7, 1.0]
    assert arm.manipulability(q) == pytest.approx(abs(np.linalg.det(arm.jacobian(q))))
    assert arm.manipulability(q) == pytest.approx(0.5 * math.sin(1.0))
    assert not arm.is_singular(q, 1e-6)


@pytest.mark.parametrize("xy, side", [((3.0, 0.0), "beyond"), ((0.1, 0.2), "inside")])
def test_2r_unreachable_point_raises_workspace_error_with_the_numbers(xy, side):
    arm = Planar2R(1.0, 0.5)
    with pytest.raises(WorkspaceError) as info:
        arm.ik(xy)
    err = info.value
    assert err.distance == pytest.approx(math.hypot(*xy))
    assert (err.inner_radius, err.outer_radius) == (0.5, 1.5)
    assert side in str(err) and "0.5 <= r <= 1.5" in str(err)


def test_2r_boundary_points_are_reachable():
    arm = Planar2R(1.0, 0.5)
    np.testing.assert_allclose(arm.ik([1.5, 0.0]), [0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(arm.fk(arm.ik([0.0, 0.5]))[:2], [0.0, 0.5], atol=1e-12)


def test_2r_bad_input_is_a_value_error_naming_it():
    arm = Planar2R()
    with pytest.raises(ValueError, match="elbow"):
        arm.ik([1.0, 0.5], elbow="left")
    with pytest.raises(ValueError, match="xy"):
        arm.ik([1.0, 0.5, 0.2])
    with pytest.raises(ValueError, match="q must"):
        arm.fk([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="finite"):
        arm.fk([0.1, math.nan])
    with pytest.raises(ValueError, match="joint_limits"):
        Planar2R(joint_limits=[[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="l2"):
        Planar2R(1.0, -1.0)


def test_2r_rtb_planar2_agrees_on_the_tool_position():
    rtb = pytest.importorskip("roboticstoolbox")
    oracle = rtb.models.DH.Planar2()  # unit links, standard DH
    arm = Planar2R(1.0, 1.0)
    for q in np.random.default_rng(2).uniform(-math.pi, math.pi, (10, 2)):
        T = oracle.fkine(q).A
        np.testing.assert_allclose(arm.fk(q)[:2], T[:2, 3], atol=1e-12)
        np.testing.assert_allclose(arm.jacobian(q), oracle.jacob0(q)[:2], atol=1e-12)


def test_2r_endpoint_ik_respects_joint_limits():
    arm = Planar2R(1.0, 1.0, joint_limits=np.radians([[-30, 180], [-170, 170]]))
    goal = (-1.2, 0.6)  # elbow up needs q1 = 201 deg
    q = arm.ik_endpoint(goal)
    assert arm.branch(q) == "down"
    assert np.all(q >= arm.joint_limits[:, 0]) and np.all(q <= arm.joint_limits[:, 1])
    with pytest.raises(WorkspaceError, match="joint limits"):
        arm.ik_endpoint(goal, elbow="up")


def test_2r_endpoint_ik_takes_the_angles_nearest_the_seed():
    arm = Planar2R()
    q = arm.ik_endpoint((1.0, 0.1), q_seed=[-2.2, -2.0])
    assert arm.branch(q) == "up"
    assert abs(q[0] - -2.2) <= math.pi
    np.testing.assert_allclose(arm.fk(q)[:2], (1.0, 0.1), atol=1e-12)


def test_2r_tracking_outside_the_annulus_returns_the_nearest_best_effort():
    arm = Planar2R(1.0, 0.5)
    step = arm.ik_track([0.2, 0.0], [0.0, -3.0])
    assert not step.reached
    assert step.error == pytest.approx(0.3)
    np.testing.assert_allclose(arm.fk(step.q)[:2], [0.5, 0.0], atol=1e-9)
    inside = arm.ik_track([1.0, 0.4], step.q)
    assert inside.reached and inside.error < 1e-12


def test_2r_urdf_loads_in_pybullet_and_matches_the_analytic_fk(tmp_path):
    arm = Planar2R(
        1.1, 0.6, joint_limits=[[-2.0, 2.0], [-2.5, 2.5]], velocity_limits=(2.0, 3.0), link_masses=(2.0, 1.0)
    )
    path = arm.urdf(tmp_path / "arm.urdf")
    client = BulletClient(connection_mode=pybullet.DIRECT)
    try:
        body = client.loadURDF(str(path), useFixedBase=True)
        infos = [client.getJointInfo(body, j) for j in range(client.getNumJoints(body))]
        assert [i[1].decode() for i in infos] == ["joint1", "joint2", "tool_joint"]
        assert [i[2] for i in infos] == [pybullet.JOINT_REVOLUTE, pybullet.JOINT_REVOLUTE, pybullet.JOINT_FIXED]
        np.testing.assert_allclose([(i[8], i[9]) for i in infos[:2]], arm.joint_limits)
        np.testing.assert_allclose([i[11] for i in infos[:2]], arm.velocity_limits)
        np.testing.assert_allclose([i[10] for i in infos[:2]], arm.effort_limits)
        np.testing.assert_allclose([client.getDynamicsInfo(body, j)[0] for j in (0, 1)], arm.link_masses)
        for q in np.random.default_rng(3).uniform(-2, 2, (5, 2)):
            for j in (0, 1):
                client.resetJointState(body, j, q[j])
            tip = client.getLinkState(body, 2, computeForwardKinematics=1)[4]
            np.testing.assert_allclose(tip[:2], arm.fk(q)[:2], atol=1e-6)
            assert tip[2] == pytest.approx(0.0, abs=1e-7)
    finally:
        client.disconnect()


def test_2r_unlimited_joints_become_continuous_in_the_urdf():
    arm = Planar2R()
    assert 'type="continuous"' in arm.urdf_text()
    assert arm.urdf() == arm.urdf()  # written once, reused
    assert arm.urdf().read_text() == arm.urdf_text()


# --------------------------------------------------------------- URDF arms
ARM_NAMES = ["kuka_iiwa", "panda", "xarm6"]


@pytest.fixture(scope="module")
def arms():
    loaded = {name: load_arm(name) for name in ARM_NAMES}
    yield loaded
    for arm in loaded.values():
        arm.close()


def random_configs(arm, n, seed):
    lo, hi = arm.joint_limits.T
    return lo + (hi - lo) * np.random.default_rng(seed).uniform(0.1, 0.9, (n, arm.n_joints))


@pytest.fixture
def oracle_client():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


def test_arm_joint_tables(arms):
    assert arms["kuka_iiwa"].n_joints == 7 and arms["panda"].n_joints == 7 and arms["xarm6"].n_joints == 6
    iiwa = arms["kuka_iiwa"]
    np.testing.assert_allclose(iiwa.velocity_limits, 10.0)
    np.testing.assert_allclose(iiwa.effort_limits, 300.0)
    assert all("finger" not in name for name in arms["panda"].joint_names)
    assert set(arms["panda"].fixed_joints.values()) == {0.02}
    with pytest.raises(ValueError, match="unknown arm"):
        load_arm("ur5")


@pytest.mark.parametrize("name", ARM_NAMES)
def test_arm_limits_are_those_of_the_urdf(arms, oracle_client, name):
    arm = arms[name]
    body = oracle_client.loadURDF(str(arm.urdf()), useFixedBase=True)
    for k, index in enumerate(arm.joint_indices):
        info = oracle_client.getJointInfo(body, index)
        assert info[1].decode() == arm.joint_names[k]
        assert tuple(arm.joint_limits[k]) == (info[8], info[9])
        assert (arm.effort_limits[k], arm.velocity_limits[k]) == (info[10], info[11])


@pytest.mark.parametrize("name", ARM_NAMES)
def test_arm_fk_agrees_with_pybullet_link_state(arms, oracle_client, name):
    arm = arms[name]
    body = oracle_client.loadURDF(str(arm.urdf()), useFixedBase=True)
    for index, value in arm.fixed_joints.items():
        oracle_client.resetJointState(body, index, value)
    for q in random_configs(arm, 5, 4):
        for index, value in zip(arm.joint_indices, q, strict=True):
            oracle_client.resetJointState(body, index, value)
        state = oracle_client.getLinkState(body, arm.ee_link_index, computeForwardKinematics=1)
        T = arm.fk(q)
        np.testing.assert_allclose(T[:3, 3], state[4], atol=1e-7)
        np.testing.assert_allclose(T[:3, :3], Rotation.from_quat(state[5]).as_matrix(), atol=1e-6)
    assert arm.fk(random_configs(arm, 3, 5)).shape == (3, 4, 4)


@pytest.mark.parametrize("name", ARM_NAMES)
def test_arm_jacobian_equals_finite_differences_of_fk(arms, name):
    arm = arms[name]
    h = 1e-3  # PyBullet reports poses in single precision: keep h large
    for q in random_configs(arm, 3, 6):
        numeric = np.empty((6, arm.n_joints))
        for j, e in enumerate(np.eye(arm.n_joints)):
            plus, minus = arm.fk(q + h * e), arm.fk(q - h * e)
            numeric[:3, j] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            numeric[3:, j] = Rotation.from_matrix(plus[:3, :3] @ minus[:3, :3].T).as_rotvec() / (2 * h)
        np.testing.assert_allclose(arm.jacobian(q), numeric, atol=3e-4)


@pytest.mark.parametrize("name", ARM_NAMES)
def test_arm_ik_round_trip_to_the_stated_tolerances(arms, name):
    arm = arms[name]
    rng = np.random.default_rng(7)
    for q_true in random_configs(arm, 6, 8):
        target = arm.fk(q_true)
        q = arm.ik(target, q_true + rng.normal(0.0, 0.3, arm.n_joints))
        reached = arm.fk(q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < POSITION_TOL
        angle = Rotation.from_matrix(reached[:3, :3] @ target[:3, :3].T).magnitude()
        assert angle < ORIENTATION_TOL
        assert np.all(q >= arm.joint_limits[:, 0]) and np.all(q <= arm.joint_limits[:, 1])


def test_arm_ik_from_home_near_home(arms):
    arm = arms["kuka_iiwa"]
    target = arm.fk(arm.home + 0.2)
    reached = arm.fk(arm.ik(target))
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < POSITION_TOL


def test_arm_unreachable_pose_raises(arms):
    arm = arms["kuka_iiwa"]
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]
    with pytest.raises(WorkspaceError) as info:
        arm.ik(far)
    assert info.value.distance > info.value.outer_radius == pytest.approx(arm.reach)
    # inside the bounding sphere but not reachable: straight up at full stretch, tool pointing down
    stretched = arm.fk(np.zeros(7))
    stretched[:3, :3] = Rotation.from_euler("x", math.pi).as_matrix()
    with pytest.raises(IKError) as info:
        arm.ik(stretched)
    assert info.value.position_error > POSITION_TOL or info.value.orientation_error > ORIENTATION_TOL
    assert info.value.q.shape == (7,) and np.isfinite(info.value.q).all()


def test_arm_stretched_is_singular(arms):
    arm = arms["kuka_iiwa"]
    assert arm.is_singular(np.zeros(7))
    assert arm.manipulability(arm.home) > 1e-3


def test_arm_bad_input(arms):
    arm = arms["xarm6"]
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        arm.fk(np.zeros(7))
    with pytest.raises(ValueError, match="4 x 4"):
        arm.ik(np.eye(3))
    skew = np.eye(4)
    skew[0, 1] = 0.5
    with pytest.raises(ValueError, match="rigid"):
        arm.ik(skew)
    with pytest.raises(ValueError, match="elbow"):
        arm.ik_endpoint(np.eye(4), elbow="up")


def test_panda_flange_agrees_with_roboticstoolbox(arms):
    rtb = pytest.importorskip("roboticstoolbox")
    oracle = rtb.models.DH.Panda()
    arm = arms["panda"]
    for q in random_configs(arm, 5, 9):
        flange = oracle.fkine(q).A @ np.linalg.inv(oracle.tool.A)
        np.testing.assert_allclose(arm.fk(q, link="panda_link8"), flange, atol=1e-5)


def test_arms_in_one_process_do_not_share_a_client(arms):
    second = load_arm("kuka_iiwa")
    try:
        first = arms["kuka_iiwa"]
        qa, qb = first.home, first.home + 0.3
        Ta = first.fk(qa)
        second.fk(qb)
        np.testing.assert_array_equal(first.fk(qa), Ta)
        assert not np.allclose(second.fk(qb), Ta)
        assert first._client._client != second._client._client  # two physics servers
    finally:
        second.close()
    np.testing.assert_array_equal(arms["kuka_iiwa"].fk(arms["kuka_iiwa"].home), Ta)  # closing one leaves the other


# ------------------------------------------------- joint limits and global IK
def test_fk_outside_the_joint_limits_warns_and_inside_does_not(arms):
    import warnings

    arm = arms["xarm6"]
    q = arm.home.copy()
    q[2] = arm.joint_limits[2, 1] + 0.3  # joint 3 past its upper limit
    with pytest.warns(JointLimitWarning, match=r"joint 3 \(joint3\) at 0.49198"):
        arm.fk(q)
    limited = Planar2R(joint_limits=np.radians([[-90.0, 90.0], [-150.0, -10.0]]))
    with pytest.warns(JointLimitWarning, match="joint 2"):
        limited.fk([0.0, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm.fk(arm.home)
        limited.fk(limited.home)
        Planar2R().fk([10.0, -10.0])  # unlimited joints


def test_ik_outside_the_joint_limits_names_the_pinned_joint():
    """The iiwa's elbow angle is fixed by the shoulder-wrist distance: with joint 4
    held to +-0.5 rad, home's pose (joint 4 at -1.2) is in reach only past the limit."""
    arm = load_arm("kuka_iiwa")
    try:
        T = arm.fk(arm.home)
        limits = arm.joint_limits.copy()
        limits[3] = (-0.5, 0.5)
        arm.joint_limits = limits
        with pytest.raises(IKError) as info:
            arm.ik_endpoint(T, what="pose1 (the goal)")
        err = info.value
        assert err.joint == 3 and err.limit in (-0.5, 0.5) and err.what == "pose1 (the goal)"
        assert "pose1 (the goal)" in str(err) and "joint 4 (lbr_iiwa_joint_4) is pinned at its" in str(err)
        assert abs(err.q[3]) == pytest.approx(0.5)  # the best effort is at the limit
        assert abs(err.q_unlimited[3]) == pytest.approx(1.2, abs=1e-4)  # and the limit-free solve shows why
        with pytest.warns(JointLimitWarning):
            reached = arm.fk(err.q_unlimited)
        assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < POSITION_TOL
    finally:
        arm.close()


def test_endpoint_ik_is_global_and_keeps_the_solution_nearest_the_seed(arms):
    arm = arms["kuka_iiwa"]
    target = random_configs(arm, 1, 7)[0]
    T = arm.fk(target)
    far = arm.joint_limits[:, 0] + 1e-3  # every joint near its lower limit: a poor local start
    q = arm.ik_endpoint(T, q_seed=far)
    reached = arm.fk(q)
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < POSITION_TOL
    np.testing.assert_array_equal(arm.ik_endpoint(T, q_seed=target), target)  # a seed that reaches T is kept


def test_2r_tracking_says_why_a_tick_is_missed():
    arm = Planar2R(joint_limits=np.radians([[-180.0, 180.0], [-150.0, -10.0]]))
    inside = arm.ik_track([0.2, 0.0], arm.home)  # needs the elbow folded past -150 deg
    assert (inside.reached, inside.cause, inside.joint) == (False, "joint_limit", 1)
    outside = arm.ik_track([3.0, 0.0], arm.home)
    assert (outside.reached, outside.cause) == (False, "workspace")
    ok = arm.ik_track([1.0, 0.5], arm.home)
    assert ok.reached and ok.cause is None


def test_urdf_tracking_says_why_a_tick_is_missed(arms):
    arm = arms["kuka_iiwa"]
    T = arm.fk(arm.home)
    far = T.copy()
    far[:3, 3] = [0.0, 0.0, 2.0]  # beyond the reach
    step = arm.ik_track(far, arm.home)
    assert (step.reached, step.cause) == (False, "workspace")
    assert arm.ik_track(T, arm.home).cause is None
