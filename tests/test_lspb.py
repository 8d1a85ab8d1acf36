"""LSPB for one segment: Example 7.1, eqs. 7.1-7.9, the three ways to give limits, and bad input."""

import math
import re

import numpy as np
import pytest

from robotraj_gym.chapter import EXAMPLE_7_1
from robotraj_gym.planning import InfeasibleTrajectoryError, lspb


def eq_7_6(theta_i, theta_f, tf, acc):
    """The chapter's eq. 7.6 exactly as printed, with the sign of acc following the motion."""
    a = math.copysign(acc, theta_f - theta_i)
    return tf / 2 - math.sqrt(a**2 * tf**2 - 4 * a * (theta_f - theta_i)) / (2 * abs(a))


@pytest.fixture
def example():
    return lspb(EXAMPLE_7_1["q0"], EXAMPLE_7_1["qf"], tf=EXAMPLE_7_1["tf"], acc=EXAMPLE_7_1["acc"])


def test_example_7_1_matches_the_chapter(example):
    # The chapter prints tb to 3 decimals and vmax to 1 decimal (eqs. 7.10-7.13).
    np.testing.assert_allclose(example.tb, [0.347, 0.128], atol=5e-4)
    np.testing.assert_allclose(example.v_max, [69.4, 25.5], atol=0.05)
    # The contract, to 1e-3.
    np.testing.assert_allclose(example.tb, [0.3469, 0.1275], atol=1e-3)
    np.testing.assert_allclose(example.v_max, [69.38, 25.50], atol=1e-3 * 100)


def test_example_7_1_blend_times_equal_eq_7_6_as_printed(example):
    for j in range(2):
        expected = eq_7_6(EXAMPLE_7_1["q0"][j], EXAMPLE_7_1["qf"][j], 1.5, 200.0)
        assert example.tb[j] == pytest.approx(expected, abs=1e-12)
        assert example.v_max[j] == pytest.approx(200.0 * expected, abs=1e-9)  # eq. 7.3


def test_example_7_1_endpoints_exact_and_at_rest(example):
    np.testing.assert_allclose(example.position(0.0), [10, 25], atol=1e-9)
    np.testing.assert_allclose(example.position(1.5), [90, 60], atol=1e-9)
    np.testing.assert_allclose(example.velocity([0.0, 1.5]), 0.0, atol=1e-9)


def test_phases_follow_eqs_7_7_to_7_9(example):
    tf = 1.5
    for j in range(2):
        qi, qf, tb, a = EXAMPLE_7_1["q0"][j], EXAMPLE_7_1["qf"][j], example.tb[j], example.acc[j]
        t1 = np.linspace(0, tb, 20)
        t2 = np.linspace(tb, tf - tb, 20)
        t3 = np.linspace(tf - tb, tf, 20)
        np.testing.assert_allclose(example.position(t1)[:, j], qi + 0.5 * a * t1**2, atol=1e-9)
        np.testing.assert_allclose(example.position(t2)[:, j], qi + 0.5 * a * tb**2 + a * tb * (t2 - tb), atol=1e-9)
        np.testing.assert_allclose(example.position(t3)[:, j], qf - 0.5 * a * (tf - t3) ** 2, atol=1e-9)


def test_acceleration_is_exactly_plus_acc_zero_minus_acc(example):
    for j in range(2):
        tb = example.tb[j]
        inside = lambda lo, hi: np.linspace(lo, hi, 12)[1:-1]  # noqa: E731
        assert np.all(example.acceleration(inside(0, tb))[:, j] == 200.0)
        assert np.all(example.acceleration(inside(tb, 1.5 - tb))[:, j] == 0.0)
        assert np.all(example.acceleration(inside(1.5 - tb, 1.5))[:, j] == -200.0)


def test_symmetry_about_the_halfway_point(example):
    # eqs. 7.1-7.2: theta(t_h) is the midpoint, and theta(t) + theta(tf - t) = theta_i + theta_f
    np.testing.assert_allclose(example.position(0.75), [50.0, 42.5], atol=1e-9)
    t = np.linspace(0, 1.5, 77)
    np.testing.assert_allclose(example.position(t) + example.position(1.5 - t), [[100.0, 85.0]] * 77, atol=1e-9)


def test_position_and_velocity_continuous_at_every_breakpoint(example):
    c, b = example.coefficients, example.breakpoints
    for i in range(len(b) - 2):
        width = b[i + 1] - b[i]
        powers = width ** np.arange(c.shape[1])
        left_q = powers @ c[i]
        left_v = (np.arange(1, c.shape[1]) * powers[:-1]) @ c[i, 1:]
        np.testing.assert_allclose(left_q, c[i + 1, 0], atol=1e-9)
        np.testing.assert_allclose(left_v, c[i + 1, 1], atol=1e-9)


def test_negative_moves_use_negative_acceleration():
    traj = lspb([90.0], [10.0], tf=1.5, acc=200.0)
    assert traj.acc[0] == -200.0 and traj.v_max[0] < 0
    assert traj.tb[0] == pytest.approx(eq_7_6(90, 10, 1.5, 200), abs=1e-12)


def test_a_joint_that_does_not_move_stays_still():
    for traj in (
        lspb([1.0, 2.0], [1.0, 3.0], tf=1.0, acc=10.0),
        lspb([1.0, 2.0], [1.0, 3.0], tf=1.0, v_max=1.5),
        lspb([1.0, 2.0], [1.0, 3.0], acc=10.0, v_max=1.5),
    ):
        s = traj.sample(0.01)
        assert np.all(s.q[:, 0] == 1.0) and np.all(s.qd[:, 0] == 0.0) and np.all(s.qdd[:, 0] == 0.0)
        assert traj.tb[0] == 0.0 and traj.v_max[0] == 0.0 and traj.acc[0] == 0.0
        assert np.isfinite(s.q).all()


def test_no_motion_at_all_with_limits_is_a_zero_duration_plan():
    traj = lspb([1.0, 2.0], [1.0, 2.0], acc=1.0, v_max=1.0)
    assert traj.duration == 0.0
    s = traj.sample()
    assert s.t.tolist() == [0.0] and s.q.tolist() == [[1.0, 2.0]]


def test_tf_and_v_max_gives_the_requested_cruise_speed():
    traj = lspb([0.0, 0.0], [2.0, -3.0], tf=2.0, v_max=[1.5, 2.0])
    np.testing.assert_allclose(traj.v_max, [1.5, -2.0])
    np.testing.assert_allclose(traj.tb, [2.0 - 2.0 / 1.5, 2.0 - 3.0 / 2.0])
    np.testing.assert_allclose(traj.velocity(1.0), [1.5, -2.0])


def test_minimum_time_trapezoid_and_triangle():
    # joint 0: 4 rad at V=1, A=2 -> trapezoid, tf = 4/1 + 1/2 = 4.5; joint 1 short: re-planned for 4.5 s
    traj = lspb([0.0, 0.0], [4.0, 0.1], acc=2.0, v_max=1.0)
    assert traj.tf == pytest.approx(4.5)
    assert traj.tb[0] == pytest.approx(0.5)
    assert abs(traj.acc[1]) == 2.0 and abs(traj.v_max[1]) < 1.0
    # triangular: 0.5 rad at V=1, A=2 never reaches V: tf = 2 sqrt(0.5/2) = 1
    tri = lspb(0.0, 0.5, acc=2.0, v_max=1.0)
    assert tri.tf == pytest.approx(1.0)
    assert tri.tb[0] == pytest.approx(0.5)
    assert tri.v_max[0] == pytest.approx(1.0)


def test_infeasible_acceleration_message_has_the_numbers():
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb(10, 90, tf=1.5, acc=100)
    err = info.value
    assert "acceleration 100 is below the minimum 4*|80|/1.5^2 = 142.2 for joint 0" in str(err)
    assert err.asked == 100 and err.bound == pytest.approx(4 * 80 / 1.5**2) and err.joint == 0
    assert err.kind == "minimum" and err.nearest_feasible == err.bound
    assert isinstance(err, ValueError)


def test_infeasible_velocity_both_ways():
    with pytest.raises(InfeasibleTrajectoryError, match=re.escape("above |D|/tf = 53.33")) as low:
        lspb(10, 90, tf=1.5, v_max=30)
    assert low.value.kind == "minimum" and low.value.quantity == "velocity"
    with pytest.raises(InfeasibleTrajectoryError, match=re.escape("at most 2*|D|/tf = 106.7")) as high:
        lspb([0, 10], [0, 90], tf=1.5, v_max=300)
    assert high.value.kind == "maximum" and high.value.joint == 1


def test_acceleration_exactly_at_the_bound_is_a_triangle():
    traj = lspb(0.0, 1.0, tf=2.0, acc=1.0)  # 4 * 1 / 2^2 = 1
    assert traj.tb[0] == pytest.approx(1.0)
    assert traj.position(1.0)[0] == pytest.approx(0.5)


def test_messages_print_distinct_numbers_when_close():
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb(0.0, 1.0, tf=2.0, acc=0.99999)
    message = str(info.value)
    assert "acceleration 0.99999 is below the minimum" in message and "= 1 " in message


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(q0=[0, np.nan], qf=[1, 1], tf=1, acc=10), "q0 must be finite"),
        (dict(q0=0, qf=np.inf, tf=1, acc=10), "qf must be finite"),
        (dict(q0=0, qf=1, tf=0, acc=10), "tf must be finite and > 0"),
        (dict(q0=0, qf=1, tf=-1, acc=10), "tf must be finite and > 0"),
        (dict(q0=0, qf=1, tf=np.nan, acc=10), "tf must be finite and > 0"),
        (dict(q0=0, qf=1, tf=1, acc=0), "acc is a magnitude"),
        (dict(q0=0, qf=1, tf=1, acc=-5), "acc is a magnitude"),
        (dict(q0=[0, 0], qf=[1, 1], tf=1, acc=[10, -1]), "acc is a magnitude"),
        (dict(q0=[0, 0], qf=[1, 1], tf=1, acc=[10, 10, 10]), "acc must be a scalar or have shape \\(2,\\)"),
        (dict(q0=[0, 0], qf=[1, 1, 1], tf=1, acc=10), "same number of joints"),
        (dict(q0=0, qf=1, tf=1, v_max=np.nan), "v_max"),
        (dict(q0=0, qf=1, tf=1), "exactly two"),
        (dict(q0=0, qf=1, tf=1, acc=10, v_max=2), "exactly two"),
        (dict(q0=[[0, 1]], qf=[[1, 1]], tf=1, acc=10), "1-D"),
    ],
)
def test_bad_input_is_a_value_error_naming_the_argument(kwargs, match):
    q0, qf = kwargs.pop("q0"), kwargs.pop("qf")
    with pytest.raises(ValueError, match=match):
        lspb(q0, qf, **kwargs)


# ------------------------------------------------------------ extreme values
def test_acceleration_near_the_float_maximum_gives_finite_correct_blends():
    # acc tb was acc * (1 + sqrt(...)) first: 2e308 overflowed and tb came out 0, a jump at tf
    traj = lspb(0.0, 1e300, tf=1.0, acc=1e308)
    expected_tb = 2.0 * 1e-8 / (1.0 + math.sqrt(1.0 - 4e-8))  # (D/a) / (tf (1 + sqrt(1 - 4 D / (a tf^2))) / 2)
    assert traj.tb[0] == pytest.approx(expected_tb, rel=1e-14)
    assert traj.v_max[0] == pytest.approx(1e308 * expected_tb, rel=1e-14)  # eq. 7.3
    t = np.linspace(0.0, 1.0, 1001)
    s = traj.sample(0.001)
    assert np.isfinite(s.q).all() and np.isfinite(s.qd).all() and np.isfinite(s.qdd).all()
    assert s.q[0, 0] == 0.0 and s.q[-1, 0] == pytest.approx(1e300, rel=1e-14)
    assert np.all(np.diff(traj.position(t)[:, 0]) > 0.0)  # no jump: every tick moves forward by about v dt
    np.testing.assert_allclose(np.diff(traj.position(t)[100:-100, 0]), traj.v_max[0] * 1e-3, rtol=1e-9)
    assert np.abs(s.qdd).max() <= 1e308


def test_blend_time_has_no_overflow_for_huge_distances_and_accelerations():
    # 4 D / tf computed first overflowed for D near the float maximum, reporting a feasible move infeasible
    traj = lspb(0.0, 1e308, tf=2.0, acc=1.7e308)
    x = 4.0 * (1e308 / 1.7e308) / 4.0
    assert traj.tb[0] == pytest.approx((1.0 - math.sqrt(1.0 - x)) * 2.0 / 2.0, rel=1e-12)
    assert np.isfinite(traj.sample(0.01).q).all()


def test_blends_at_the_minimum_acceleration_never_overlap():
    # at acc = 4 D / tf^2 rounding could put tb a hair above tf / 2
    for tf in (0.0546875, 0.1, 1.3, 7.77):
        traj = lspb(0.0, 1.0, tf=tf, acc=4.0 / tf**2)
        b = traj.joint_breakpoints[:, 0]
        assert np.all(np.diff(b) >= 0.0) and traj.tb[0] <= tf / 2
