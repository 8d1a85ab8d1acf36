"""Cartesian straight lines, their hazard report, and the joint-space comparison.

Oracles: forward kinematics of the joint samples (straightness, ends), the
segment's own geometry (distance from the line), rotation-angle arithmetic
(geodesic orientation paths), a scalar LSPB on the line's length (timing),
and the chapter's three crafted 2R cases, each of which must be flagged for
exactly its own hazard.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robotraj_gym.chapter import FIG_7_2, FIG_7_3, FIG_7_4
from robotraj_gym.planning import (
    InfeasibleTrajectoryError,
    cartesian_line,
    compare_joint_cartesian,
    lspb,
)
from robotraj_gym.robots import Planar2R, WorkspaceError, load_arm


def segment_distance(points, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    u = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(points - (a + u[:, None] * (b - a)), axis=1)


def angle_between(r1: Rotation, r2: Rotation) -> np.ndarray:
    return (r1.inv() * r2).magnitude()


def case_robot(case):
    limits = case["joint_limits_deg"]
    return Planar2R(case["l1"], case["l2"], joint_limits=None if limits is None else np.radians(limits))


def plan_case(case, compare=False):
    robot = case_robot(case)
    planner = compare_joint_cartesian if compare else cartesian_line
    return planner(robot, case["start"], case["goal"], tf=case["tf"], acc=case["acc"], elbow=case["elbow"])


@pytest.fixture(scope="module")
def iiwa():
    arm = load_arm("kuka_iiwa")
    yield arm
    arm.close()


@pytest.fixture(scope="module")
def iiwa_move(iiwa):
    """A reachable 20 cm, 50 deg move of the iiwa's tool."""
    T0 = iiwa.fk(iiwa.home)
    T1 = iiwa.fk(iiwa.home + np.array([0.3, 0.2, -0.2, 0.3, 0.4, -0.3, 0.5]))
    return T0, T1


# ------------------------------------------------------------- straightness
def test_2r_line_is_straight_at_every_tick_and_hits_the_ends():
    robot = Planar2R(1.0, 0.8)
    p0, p1 = (1.5, 0.2), (0.3, 1.2)
    plan = cartesian_line(robot, p0, p1, tf=1.5, acc=4.0)
    tool = robot.fk(plan.joints.q)[:, :2]
    assert segment_distance(tool, p0, p1).max() < 1e-9
    np.testing.assert_allclose(tool[[0, -1]], [p0, p1], atol=1e-12)
    assert plan.feasible and plan.report.hazards == ()
    assert plan.report.max_line_deviation < 1e-9
    assert plan.joints.t[1] - plan.joints.t[0] == pytest.approx(0.005)


@pytest.mark.parametrize("orientation", ["rpy", "quaternion"])
def test_urdf_line_is_straight_and_orientations_at_the_ends_exact(iiwa, iiwa_move, orientation):
    T0, T1 = iiwa_move
    plan = cartesian_line(iiwa, T0, T1, tf=1.0, acc=(1.0, 4.0), orientation=orientation, dt=0.02)
    tool = iiwa.fk(plan.joints.q)
    assert segment_distance(tool[:, :3, 3], T0[:3, 3], T1[:3, 3]).max() < 1e-6
    asked = plan.cartesian.poses()
    np.testing.assert_allclose(asked[0], T0, atol=1e-12)
    np.testing.assert_allclose(asked[-1], T1, atol=1e-12)
    reached = Rotation.from_matrix(tool[:, :3, :3])
    assert angle_between(reached, plan.cartesian.orientation).max() < 1e-5
    assert plan.feasible and plan.report.hazards == ()


def test_quaternion_orientation_is_geodesic_where_rpy_is_not(iiwa, iiwa_move):
    T0, T1 = iiwa_move
    r0, r1 = Rotation.from_matrix(T0[:3, :3]), Rotation.from_matrix(T1[:3, :3])
    total = float(angle_between(r0, r1))
    excess = {}
    for mode in ("quaternion", "rpy"):
        path = cartesian_line(iiwa, T0, T1, tf=1.0, acc=(1.0, 4.0), orientation=mode, dt=0.02).cartesian.orientation
        to_goal = angle_between(path, r1)
        excess[mode] = float((angle_between(r0, path) + to_goal - total).max())
        if mode == "quaternion":
            assert np.all(np.diff(to_goal) <= 1e-12)  # angle to the goal never grows
    assert excess["quaternion"] < 1e-9
    assert excess["rpy"] > 1e-3  # the RPY path leaves the shortest arc


def test_the_three_angles_and_xyz_each_follow_the_chapters_lspb(iiwa, iiwa_move):
    T0, T1 = iiwa_move
    plan = cartesian_line(iiwa, T0, T1, tf=1.0, acc=(1.0, 4.0), orientation="rpy", dt=0.02)
    start = Rotation.from_matrix(T0[:3, :3]).as_euler("xyz")
    goal = Rotation.from_matrix(T1[:3, :3]).as_euler("xyz")
    goal = start + (goal - start + math.pi) % (2 * math.pi) - math.pi  # each angle the short way
    turn = np.abs(goal - start)
    # the angle that turns most gets acc; the others their share, so all three blend together
    expected = lspb(start, goal, tf=1.0, acc=4.0 * turn / turn.max())
    np.testing.assert_allclose(plan.cartesian.rpy, expected.position(plan.cartesian.t), atol=1e-12)
    np.testing.assert_allclose(expected.tb, expected.tb[0], rtol=1e-12)
    assert plan.axes == ("x", "y", "z", "roll", "pitch", "yaw")


# ------------------------------------------------------------------ timing
@pytest.mark.parametrize(
    "params",
    [{"tf": 2.0, "acc": 2.5}, {"tf": 2.0, "v_max": 1.3}, {"acc": 1.5, "v_max": 0.6}],
)
def test_the_line_is_an_lspb_along_its_length(params):
    robot = Planar2R()
    p0, p1 = np.array([1.2, -0.4]), np.array([0.2, 1.3])
    length = float(np.linalg.norm(p1 - p0))
    plan = cartesian_line(robot, p0, p1, **params)
    along = lspb(0.0, length, **params)  # the scalar oracle
    t = plan.cartesian.t
    assert plan.duration == pytest.approx(along.duration)
    travelled = np.linalg.norm(plan.cartesian.position - p0, axis=1)
    np.testing.assert_allclose(travelled, along.position(t)[:, 0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(plan.cartesian.velocity, axis=1), along.velocity(t)[:, 0], atol=1e-12)


def test_joint_trajectory_passes_through_every_ik_sample_with_its_jacobian_velocity():
    robot = Planar2R(1.0, 0.7)
    plan = cartesian_line(robot, (1.4, 0.3), (0.2, 1.1), tf=1.2, acc=6.0, dt=0.01)
    t, q, qd = plan.joints.t, plan.joints.q, plan.joints.qd
    np.testing.assert_allclose(plan.trajectory.position(t), q, atol=1e-12)
    np.testing.assert_allclose(plan.trajectory.velocity(t), qd, atol=1e-9)
    tool_velocity = np.einsum("kij,kj->ki", robot.jacobian(q), qd)
    np.testing.assert_allclose(tool_velocity, plan.cartesian.velocity, atol=1e-9)
    mid = 0.5 * (t[1:] + t[:-1])  # between ticks the Hermite stays near the line
    between = robot.fk(plan.trajectory.position(mid))[:, :2]
    assert segment_distance(between, (1.4, 0.3), (0.2, 1.1)).max() < 1e-5


# ------------------------------------------------------------- the hazards
def test_fig_7_2_near_the_singularity_flags_the_speed_spike_only():
    plan = plan_case(FIG_7_2)
    report = plan.report
    assert report.hazards == ("singularity",)
    assert report.velocity_excess is not None and report.velocity_excess.joint == 0
    assert report.peak_speed > 3 * plan.robot.velocity_limits[0]
    assert report.peak_speed_joint == 0
    assert report.peak_speed_time == pytest.approx(plan.duration / 2, abs=0.01)  # closest to the base
    # closest approach 0.1 m: |sin q2| = 0.1 * sqrt(1 - 0.1^2 / 4) for unit links
    assert report.min_manipulability == pytest.approx(0.1 * math.sqrt(1 - 0.0025), rel=1e-3)
    assert plan.feasible and report.branch_change is None


def test_fig_7_3_leaving_the_annulus_flags_the_workspace_only_and_does_not_crash():
    plan = plan_case(FIG_7_3)
    report = plan.report
    assert report.hazards == ("workspace",)
    assert not plan.feasible
    exit_ = report.workspace_exit
    radius = np.linalg.norm(plan.cartesian.position, axis=1)
    assert radius[exit_.index] < 0.5 <= radius[exit_.index - 1]  # first tick in the hole
    assert exit_.error == pytest.approx(0.5 - radius[exit_.index])
    assert exit_.n_outside == int((radius < 0.5).sum())
    assert np.isfinite(plan.joints.q).all() and np.isfinite(plan.trajectory.coefficients).all()
    with pytest.raises(InfeasibleTrajectoryError, match="leaves the workspace"):
        plan.require_feasible()


def test_fig_7_4_configuration_change_flags_the_branch_switch_only():
    plan = plan_case(FIG_7_4)
    report = plan.report
    assert report.hazards == ("branch",)
    change = report.branch_change
    assert (change.before, change.after) == ("up", "down")
    q1_limit = math.radians(FIG_7_4["joint_limits_deg"][0][1])
    assert plan.joints.q[change.index - 1, 0] == pytest.approx(q1_limit, abs=0.05)  # up branch at its limit
    assert change.jump > 1.0
    assert plan.feasible and report.velocity_excess is None


@pytest.mark.parametrize("case", [FIG_7_2, FIG_7_3, FIG_7_4], ids=["7.2", "7.3", "7.4"])
def test_joint_space_plan_of_each_case_has_no_hazard_but_leaves_the_line(case):
    comparison = plan_case(case, compare=True)
    cart, joint = comparison.cartesian, comparison.joint
    assert joint.report.hazards == ()
    assert joint.duration == pytest.approx(cart.duration)
    np.testing.assert_allclose(joint.joints.q[0], cart.joints.q[0])
    robot = cart.robot
    np.testing.assert_allclose(robot.fk(joint.joints.q[-1])[:2], case["goal"], atol=1e-12)
    assert joint.report.max_line_deviation > 0.1  # the rule of thumb's price
    assert "hazards" in comparison.table()


def test_a_safe_line_has_no_hazard_in_either_plan():
    comparison = compare_joint_cartesian(Planar2R(), (1.5, 0.3), (1.1, 1.0), tf=1.0, acc=5.0)
    assert comparison.cartesian.report.hazards == comparison.joint.report.hazards == ()


# --------------------------------------------------------------- bad input
class CountingArm(Planar2R):
    """A 2R that counts how often the planner asks it for per-tick IK."""

    ticks = 0

    def ik_track(self, pose, q_seed):
        CountingArm.ticks += 1
        return super().ik_track(pose, q_seed)


@pytest.mark.parametrize("start, goal", [((1.0, 0.2), (3.0, 0.0)), ((0.1, 0.0), (1.0, 0.2))])
def test_unreachable_end_pose_raises_before_any_work(start, goal):
    arm = CountingArm(1.0, 0.5)
    CountingArm.ticks = 0
    with pytest.raises(WorkspaceError) as info:
        cartesian_line(arm, start, goal, tf=1.0, acc=10.0)
    assert CountingArm.ticks == 0
    assert (info.value.inner_radius, info.value.outer_radius) == (0.5, 1.5)


def test_unreachable_urdf_pose_raises_workspace_error(iiwa, iiwa_move):
    T0, _ = iiwa_move
    far = T0.copy()
    far[:3, 3] = [0.0, 2.0, 0.5]
    with pytest.raises(WorkspaceError):
        cartesian_line(iiwa, T0, far, tf=1.0, acc=5.0)


def test_mismatched_shapes_are_value_errors_naming_the_argument(iiwa):
    robot = Planar2R()
    with pytest.raises(ValueError, match="pose1"):
        cartesian_line(robot, (1.0, 0.2), (1.0, 0.2, 0.3), tf=1.0, acc=5.0)
    with pytest.raises(ValueError, match="pose0"):
        cartesian_line(robot, [[1.0, 0.2]], (1.0, 0.5), tf=1.0, acc=5.0)
    with pytest.raises(ValueError, match="pose1"):
        cartesian_line(iiwa, np.eye(4), np.zeros(3), tf=1.0, acc=5.0)
    with pytest.raises(ValueError, match="acc"):
        cartesian_line(robot, (1.0, 0.2), (1.0, 0.5), tf=1.0, acc=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="pose0"):
        cartesian_line(robot, (math.nan, 0.2), (1.0, 0.5), tf=1.0, acc=5.0)
    with pytest.raises(ValueError, match="orientation"):
        cartesian_line(robot, (1.0, 0.2), (1.0, 0.5), tf=1.0, acc=5.0, orientation="euler")
    with pytest.raises(ValueError, match="dt"):
        cartesian_line(robot, (1.0, 0.2), (1.0, 0.5), tf=1.0, acc=5.0, dt=0.0)
    with pytest.raises(TypeError, match="robot interface"):
        cartesian_line(object(), (1.0, 0.2), (1.0, 0.5), tf=1.0, acc=5.0)


def test_too_small_acceleration_is_reported_for_the_whole_line():
    p0, p1 = (1.5, 0.0), (0.0, 1.5)
    length = math.hypot(1.5, 1.5)
    with pytest.raises(InfeasibleTrajectoryError) as info:
        cartesian_line(Planar2R(), p0, p1, tf=1.0, acc=1.0)
    assert info.value.bound == pytest.approx(4 * length)  # 4 L / tf^2
    assert info.value.kind == "minimum" and "straight line" in str(info.value)


def test_zero_length_move_stands_still():
    robot = Planar2R()
    still = cartesian_line(robot, (1.0, 0.5), (1.0, 0.5), acc=1.0, v_max=1.0)
    assert still.duration == 0.0 and still.joints.q.shape == (1, 2)
    held = cartesian_line(robot, (1.0, 0.5), (1.0, 0.5), tf=0.5, acc=1.0)
    assert held.duration == 0.5 and np.ptp(held.joints.q, axis=0).max() < 1e-12


# ----------------------------------------------------------------- figures
@pytest.mark.parametrize("name", ["7.1", "7.2", "7.3", "7.4"])
def test_cartesian_figures_draw_headless(name, tmp_path):
    from robotraj_gym.apps.figures import save_figure

    path = save_figure(name, tmp_path / f"{name}.png", dpi=50)
    assert path.stat().st_size > 10_000


# ------------------------------------------- joint limits, not the workspace
DOWN = Rotation.from_euler("x", math.pi)  # the tool pointing down


def _iiwa_line(y):
    from robotraj_gym.robots import pose

    return pose([0.35, y, 0.75], DOWN), pose([-0.35, y, 0.75], DOWN)


@pytest.mark.parametrize("y", [0.2, 0.1], ids=["y=0.2", "y=0.1 over the base axis"])
def test_the_iiwa_line_with_the_tool_down_is_in_reach_end_to_end(iiwa, y):
    """Once reported as leaving the workspace (y = 0.2: joint 6 at its limit while
    the residual was 1e-5) or as an IKError on the goal (y = 0.1): every tick is reached."""
    T0, T1 = _iiwa_line(y)
    plan = cartesian_line(iiwa, T0, T1, tf=2.0, acc=1.0)
    assert plan.feasible and plan.reached.all()
    assert "workspace" not in plan.report.hazards and plan.report.workspace_exit is None
    tool = iiwa.fk(plan.joints.q)
    assert segment_distance(tool[:, :3, 3], T0[:3, 3], T1[:3, 3]).max() < 1e-5
    lo, hi = iiwa.joint_limits.T
    assert ((plan.joints.q >= lo - 1e-12) & (plan.joints.q <= hi + 1e-12)).all()
    np.testing.assert_allclose(tool[-1], T1, atol=2e-5)


def limited_2r():
    """Unit links, the elbow kept between -150 and -10 deg: near the base (r < 2 cos 75 deg)
    the pose is in reach (the annulus has no hole) but not within the elbow's limits."""
    return Planar2R(1.0, 1.0, joint_limits=np.radians([[-180.0, 180.0], [-150.0, -10.0]]))


def test_a_line_past_a_joint_limit_reports_the_limit_not_the_workspace():
    plan = cartesian_line(limited_2r(), (0.8, 0.2), (-0.8, 0.2), tf=2.0, acc=5.0)
    report = plan.report
    assert report.hazards == ("joint_limit",) and report.workspace_exit is None
    hit = report.joint_limit
    assert hit.joint == 1 and hit.limit == pytest.approx(math.radians(-150.0)) and not hit.resolved
    radius = np.linalg.norm(plan.cartesian.position, axis=1)
    folded = 2.0 * math.cos(math.radians(75.0))  # the closest the limited elbow folds
    assert radius[hit.index] < folded <= radius[hit.index - 1]
    assert hit.n_unreached == int((radius < folded).sum()) == int((~plan.reached).sum())
    assert not plan.feasible
    with pytest.raises(InfeasibleTrajectoryError, match="joint limit") as info:
        plan.require_feasible()
    assert info.value.joint == 1
    assert "joint 2 is pinned" in report.summary()


def test_an_endpoint_outside_the_joint_limits_is_named():
    arm = Planar2R(1.0, 1.0, joint_limits=np.radians([[-30.0, 100.0], [-170.0, 170.0]]))
    with pytest.raises(WorkspaceError, match=r"^pose1 \(the goal\) \(-1.2, 0.6\)"):
        cartesian_line(arm, (1.2, 0.6), (-1.2, 0.6), tf=3.0, acc=2.0, elbow="up")
    with pytest.raises(WorkspaceError, match=r"^pose0 \(the start\)"):
        cartesian_line(arm, (-1.2, 0.6), (1.2, 0.6), tf=3.0, acc=2.0)


def test_a_goal_configuration_from_the_caller_is_used_as_it_is(iiwa, iiwa_move):
    T0, T1 = iiwa_move
    q_goal = iiwa.home + np.array([0.3, 0.2, -0.2, 0.3, 0.4, -0.3, 0.5])  # the fixture's goal configuration
    np.testing.assert_array_equal(iiwa.ik_endpoint(T1, q_seed=q_goal), q_goal)  # it reaches T1: kept exactly
    comparison = compare_joint_cartesian(iiwa, T0, T1, tf=1.0, acc=(1.0, 4.0), dt=0.02, q_goal=q_goal)
    np.testing.assert_allclose(comparison.joint.trajectory.position([comparison.joint.duration])[0], q_goal, atol=1e-12)


# ------------------------------------------------ rpy speed, angle by angle
def test_rpy_with_tf_and_v_max_plans_unequal_angle_changes(iiwa, iiwa_move):
    """One shared angular speed made this move infeasible for every v_max: the roll, pitch
    and yaw changes differ by more than 2x. Each angle now cruises at its share."""
    T0, T1 = iiwa_move
    start = Rotation.from_matrix(T0[:3, :3]).as_euler("xyz")
    goal = Rotation.from_matrix(T1[:3, :3]).as_euler("xyz")
    turn = np.abs((goal - start + math.pi) % (2 * math.pi) - math.pi)
    assert turn.max() > 2.0 * turn.min() > 0  # the case that was infeasible
    omega = 1.5 * turn.max() / 2.0  # the largest turn cruises at 1.5x its mean speed
    plan = cartesian_line(iiwa, T0, T1, tf=2.0, v_max=(0.12, omega), orientation="rpy", dt=0.02)
    path = plan.path
    np.testing.assert_allclose(path.tb[3:], path.tb[3], rtol=1e-12)  # the angles blend together
    np.testing.assert_allclose(np.abs(path.v_max[3:]), omega * turn / turn.max(), rtol=1e-12)
    rates = np.abs(plan.cartesian.rpy[1:] - plan.cartesian.rpy[:-1]) / 0.02
    assert rates.max(axis=0).max() <= omega * (1 + 1e-9)
    with pytest.raises(InfeasibleTrajectoryError, match="angular velocity") as info:
        cartesian_line(iiwa, T0, T1, tf=2.0, v_max=(0.12, 0.4 * turn.max()), orientation="rpy", dt=0.02)
    assert info.value.bound == pytest.approx(turn.max() / 2.0)  # the largest turn needs its mean speed
