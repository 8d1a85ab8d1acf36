"""Via-point planners: cubic_via, quintic_via, lspb_via (issue B).

Expected values come from outside the code under test: Craig's equations
transcribed in plain scalar Python below (docs/reference.md,
``#lspb-through-via-points-section-74``), numbers
worked by hand, scipy's CubicSpline, and roboticstoolbox's mstraj where its
scheme overlaps Craig's.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from robotraj_gym.planning import (
    InfeasibleTrajectoryError,
    cubic_via,
    heuristic_velocities,
    lspb,
    lspb_via,
    quintic_via,
    spline_velocities,
)
from robotraj_gym.planning.errors import format_pair

CONTRACT = {"points": [[10], [35], [25], [10]], "durations": [2, 1, 3], "acc": 50}


# ----------------------------------------------------------- reference helpers
def craig_reference(q, t_d, acc):
    """Craig's via-point LSPB for one joint, transcribed with scalar math from docs/reference.md,
    ``#lspb-through-via-points-section-74``.

    Returns (tb, v, t_linear) as lists. Needs at least 3 points.
    """
    n = len(q)
    v = [0.0] * (n - 1)
    tb = [0.0] * n
    for j in range(1, n - 2):  # interior segments
        v[j] = (q[j + 1] - q[j]) / t_d[j] if t_d[j] else 0.0  # zero length only where nothing moves
    # first segment
    d = q[1] - q[0]
    a1 = math.copysign(acc[0], d) if d else 0.0
    tb[0] = t_d[0] - math.sqrt(t_d[0] ** 2 - 2.0 * d / a1) if d else 0.0
    v[0] = d / (t_d[0] - tb[0] / 2.0) if d else 0.0
    # last segment
    d = q[-1] - q[-2]
    an = math.copysign(acc[-1], -d) if d else 0.0
    tb[-1] = t_d[-1] - math.sqrt(t_d[-1] ** 2 + 2.0 * d / an) if d else 0.0
    v[-1] = d / (t_d[-1] - tb[-1] / 2.0) if d else 0.0
    for k in range(1, n - 1):  # interior blends
        dv = v[k] - v[k - 1]
        ak = math.copysign(acc[k], dv)
        tb[k] = dv / ak
    t_lin = [t_d[j] - tb[j] / 2.0 - tb[j + 1] / 2.0 for j in range(n - 1)]
    t_lin[0] = t_d[0] - tb[0] - tb[1] / 2.0
    t_lin[-1] = t_d[-1] - tb[-1] - tb[-2] / 2.0
    return tb, v, t_lin


def poly_at(c, tau, order=0):
    """Value of the ascending-power polynomial c (k, n) or its derivative at local time tau."""
    total = np.zeros(c.shape[1])
    for m in range(order, c.shape[0]):
        total = total + math.perm(m, order) * c[m] * tau ** (m - order)
    return total


def junction_gaps(traj, order):
    """|left limit - right value| of derivative ``order`` at every inner breakpoint: (m-1, n)."""
    b, c = traj.breakpoints, traj.coefficients
    gaps = [np.abs(poly_at(c[i], b[i + 1] - b[i], order) - poly_at(c[i + 1], 0.0, order)) for i in range(len(c) - 1)]
    return np.array(gaps).reshape(-1, traj.n_joints)


def pseudo_durations(t_d):
    """Segment durations with pass_through, as lspb_via documents them: each segment lends a
    quarter of its time to the line through the via point at either end (the whole
    quarter-less-one at the first and last segments, which have only one via end)."""
    out = []
    last = len(t_d) - 1
    for k, d in enumerate(t_d):
        if k > 0:
            out.append(d / 4)  # via k's line, after it
        out.append(d * (1 - (k > 0) / 4 - (k < last) / 4))
        if k < last:
            out.append(d / 4)  # via k+1's line, before it
    return np.array(out)


def scale_of(values):
    return 1.0 + float(np.max(np.abs(values)))


def as_2d(points):
    q = np.asarray(points, dtype=float)
    return q[:, None] if q.ndim == 1 else q


def per_point(acc, p, n):
    return np.broadcast_to(np.asarray(acc, dtype=float), (p, n)) if np.ndim(acc) < 2 else np.asarray(acc, float)


# ----------------------------------------------------- LSPB property checker
def assert_lspb_via(traj, points, durations, acc, pass_through=False):
    """Every property the issue asks of lspb_via, checked on the trajectory itself."""
    q = as_2d(points)
    p, n = q.shape
    t_d = np.asarray(durations, float)
    acc = per_point(acc, p, n)
    total = float(np.sum(t_d))
    pos_scale = scale_of(q)
    plan_q, plan_t = traj.points, traj.point_times
    P = plan_q.shape[0]
    assert traj.tb.shape == (P, n) and traj.t_linear.shape == (P - 1, n) and traj.v.shape == (P - 1, n)
    assert (3 * p - 4 if pass_through and p > 2 else p) == P
    assert traj.via_times.shape == (p,)
    np.testing.assert_allclose(traj.via_times, np.concatenate([[0], np.cumsum(t_d)]), rtol=1e-12, atol=1e-12)
    assert traj.duration == pytest.approx(total, rel=1e-12)
    assert (traj.tb >= 0).all() and (traj.t_linear >= 0).all()

    samples = traj.sample(max(total / 400, 1e-3))
    assert np.isfinite(samples.q).all() and np.isfinite(samples.qd).all() and np.isfinite(samples.qdd).all()

    # ends at rest, on the first and last points
    np.testing.assert_allclose(traj.position(0.0), q[0], atol=1e-9 * pos_scale)
    np.testing.assert_allclose(traj.position(total), q[-1], atol=1e-9 * pos_scale)
    # Times carry a rounding of about 1e-16 T, and merge_joint_pieces treats breakpoints
    # closer than 1e-12 T as one instant (a blend narrower than that merges away), so a
    # velocity can be off by |a| times that much
    time_slack = 2e-12 * max(total, 1.0) * acc.max()
    vel_scale = scale_of(traj.v)
    np.testing.assert_allclose(traj.velocity(0.0), 0.0, atol=1e-9 * vel_scale + time_slack)
    np.testing.assert_allclose(traj.velocity(total), 0.0, atol=1e-9 * vel_scale + time_slack)

    # position and velocity continuous at every breakpoint
    if traj.n_pieces > 1:
        merged_away = time_slack
        assert junction_gaps(traj, 0).max() <= 1e-9 * pos_scale
        assert junction_gaps(traj, 1).max() <= 1e-9 * vel_scale + merged_away

    plan_acc = np.concatenate([acc[:1], np.repeat(acc[1:-1], 3, axis=0), acc[-1:]]) if p != P else acc
    plan_td = pseudo_durations(t_d) if p != P else t_d
    np.testing.assert_allclose(np.diff(plan_t), plan_td, rtol=1e-9, atol=1e-12 * max(total, 1.0))
    for j in range(n):
        # blends: acceleration exactly +-|a_k| with the sign of the velocity change
        v_pad = np.concatenate([[0.0], traj.v[:, j], [0.0]])
        for k, (start, end) in enumerate(traj.blend_intervals[:, :, j]):
            if end - start > 1e-9 * max(total, 1.0):
                inside = start + (end - start) * np.array([0.2, 0.5, 0.8])
                expected = math.copysign(plan_acc[k, j], v_pad[k + 1] - v_pad[k])
                np.testing.assert_allclose(traj.acceleration(inside)[:, j], expected, rtol=1e-12)
        # linear segments: zero acceleration, velocity v; interior ones (q_{k+1} - q_k) / t_d
        ends = traj.blend_intervals[:, :, j]
        for k in range(P - 1):
            start, end = ends[k, 1], ends[k + 1, 0]
            if end - start > 1e-9 * max(total, 1.0):
                inside = start + (end - start) * np.array([0.2, 0.5, 0.8])
                np.testing.assert_allclose(traj.acceleration(inside)[:, j], 0.0, atol=1e-12 * plan_acc[:, j].max())
                np.testing.assert_allclose(traj.velocity(inside)[:, j], traj.v[k, j], rtol=1e-9, atol=1e-12)
                if 0 < k < P - 2:
                    chord = (plan_q[k + 1, j] - plan_q[k, j]) / plan_td[k]
                    np.testing.assert_allclose(traj.v[k, j], chord, rtol=1e-9, atol=1e-12 * vel_scale)
        # Craig's equations, evaluated independently
        if P >= 3:
            tb, v, t_lin = craig_reference(list(plan_q[:, j]), list(plan_td), list(plan_acc[:, j]))
            np.testing.assert_allclose(traj.tb[:, j], tb, rtol=1e-7, atol=1e-9 * max(total, 1.0))
            np.testing.assert_allclose(traj.v[:, j], v, rtol=1e-7, atol=1e-9 * vel_scale)
            np.testing.assert_allclose(
                traj.t_linear[:, j], np.maximum(t_lin, 0.0), rtol=1e-7, atol=1e-9 * max(total, 1.0)
            )

    # via error: what the trajectory really misses the interior points by
    if p > 2:
        miss = np.abs(traj.position(traj.via_times[1:-1]) - q[1:-1]).max()
        assert traj.via_error == pytest.approx(miss, rel=1e-6, abs=1e-9 * pos_scale)
        if pass_through:
            assert miss <= 1e-9 * pos_scale
    else:
        assert traj.via_error == 0.0


def assert_bound_is_tight(err, points, t_d, acc, pass_through=False):
    """The reported acceleration works for the joint it names and anything just below it does not."""
    assert format_pair(err.asked, err.bound)[1] in str(err)
    assert err.quantity == "acceleration" and err.kind == "minimum" and err.bound > err.asked
    q = as_2d(points)
    j = err.joint
    acc_j = per_point(acc, *q.shape)[:, j : j + 1]
    scale = err.bound / err.asked
    lspb_via(q[:, j], durations=t_d, acc=acc_j * scale * (1 + 1e-9), pass_through=pass_through)
    with pytest.raises(InfeasibleTrajectoryError):
        lspb_via(q[:, j], durations=t_d, acc=acc_j * scale * (1 - 1e-6), pass_through=pass_through)


# ------------------------------------------------------------------ contract
def test_contract_example_matches_craig_by_hand():
    tr = lspb_via(**CONTRACT)
    # Craig's equations with the numbers in: first segment 10 -> 35 in 2 s at 50
    t1 = 2 - math.sqrt(2**2 - 2 * 25 / 50)
    v12 = 25 / (2 - t1 / 2)
    v23 = (25 - 35) / 1
    t4 = 3 - math.sqrt(3**2 + 2 * (10 - 25) / 50)  # a_4 = +50: it decelerates a downward move
    v34 = (10 - 25) / (3 - t4 / 2)
    t2 = abs(v23 - v12) / 50
    t3 = abs(v34 - v23) / 50
    np.testing.assert_allclose(tr.tb[:, 0], [t1, t2, t3, t4], rtol=1e-12)
    np.testing.assert_allclose(tr.v[:, 0], [v12, v23, v34], rtol=1e-12)
    np.testing.assert_allclose(tr.t_linear[:, 0], [2 - t1 - t2 / 2, 1 - t2 / 2 - t3 / 2, 3 - t4 - t3 / 2], rtol=1e-12)
    assert tr.via_error == pytest.approx(max(50 * t2**2 / 8, 50 * t3**2 / 8), rel=1e-12)
    assert tr.position(0.0)[0] == 10 and tr.position(tr.duration)[0] == pytest.approx(10, abs=1e-12)
    assert tr.velocity(0.0)[0] == 0 and tr.velocity(tr.duration)[0] == pytest.approx(0, abs=1e-12)
    assert tr.duration == 6
    assert_lspb_via(tr, **CONTRACT)


def test_contract_shapes_and_one_joint_list():
    tr = lspb_via([10, 35, 25, 10], durations=[2, 1, 3], acc=50)
    ref = lspb_via(**CONTRACT)
    assert tr.n_joints == 1 and tr.tb.shape == (4, 1) and tr.t_linear.shape == (3, 1) and tr.v.shape == (3, 1)
    np.testing.assert_array_equal(tr.tb, ref.tb)
    np.testing.assert_array_equal(tr.via_times, [0, 2, 3, 6])


def test_via_error_is_the_corner_cut_and_positive():
    tr = lspb_via(**CONTRACT)
    assert tr.via_error > 0.1  # the chapter: the path does not pass through the via points
    miss = np.abs(tr.position([2.0, 3.0])[:, 0] - [35, 25])
    assert tr.via_error == pytest.approx(miss.max(), rel=1e-12)


def test_pass_through_hits_every_via_point():
    tr = lspb_via(**CONTRACT, pass_through=True)
    np.testing.assert_allclose(tr.position(tr.via_times)[:, 0], [10, 35, 25, 10], atol=1e-9)
    assert tr.via_error <= 1e-9
    assert_lspb_via(tr, **CONTRACT, pass_through=True)


def test_pass_through_construction():
    q = np.array([0.0, 10.0, 30.0, 20.0])
    t_d = np.array([2.0, 2.0, 4.0])
    tr = lspb_via(q, durations=t_d, acc=100, pass_through=True)
    # point 1: slopes 5 and 10, same sign -> line of slope 7.5 through (2, 10), leads 0.5 s and 0.5 s
    # point 2: slopes 10 and -2.5 change sign -> the arm passes point 2 at rest
    expected_points = [0, 10 - 7.5 * 0.5, 10, 10 + 7.5 * 0.5, 30, 30, 30, 20]
    expected_times = [0, 1.5, 2, 2.5, 3.5, 4, 5, 8]
    np.testing.assert_allclose(tr.points[:, 0], expected_points, rtol=1e-12)
    np.testing.assert_allclose(tr.point_times, expected_times, rtol=1e-12)
    np.testing.assert_allclose(tr.tb[[2, 5], 0], 0.0, atol=1e-12)  # the real points have no blend
    np.testing.assert_allclose(tr.velocity([2.0, 4.0])[:, 0], [7.5, 0.0], atol=1e-9)
    assert_lspb_via(tr, q, t_d, 100, pass_through=True)


def test_two_points_is_the_single_segment_lspb():
    tr = lspb_via([[10, 25], [90, 60]], durations=[1.5], acc=200)
    ref = lspb([10, 25], [90, 60], tf=1.5, acc=200)
    np.testing.assert_allclose(tr.tb[0], [0.347, 0.128], atol=5e-4)  # Example 7.1
    np.testing.assert_allclose(tr.tb[0], ref.tb, rtol=1e-12)
    t = np.linspace(0, 1.5, 301)
    np.testing.assert_allclose(tr.position(t), ref.position(t), atol=1e-9)
    assert_lspb_via(tr, [[10, 25], [90, 60]], [1.5], 200)


def test_two_points_with_different_end_accelerations():
    # rising at a0 and stopping at a1: D = V t - V^2 (1/a0 + 1/a1) / 2, solved by hand for V
    a0, a1, D, T = 100.0, 300.0, 30.0, 1.0  # harmonic mean 150 >= 4 D / T^2 = 120
    h = (1 / a0 + 1 / a1) / 2
    V = (T - math.sqrt(T * T - 4 * h * D)) / (2 * h)
    tr = lspb_via([0.0, D], durations=[T], acc=[[a0], [a1]])
    np.testing.assert_allclose(tr.v[0, 0], V, rtol=1e-12)
    np.testing.assert_allclose(tr.tb[:, 0], [V / a0, V / a1], rtol=1e-12)
    assert_lspb_via(tr, [0.0, D], [T], [[a0], [a1]])


def test_joints_blend_for_their_own_durations():
    q = np.array([[0.0, 0.0, 5.0], [30.0, -10.0, 5.0], [10.0, 20.0, 5.0], [40.0, 0.0, 5.0]])
    t_d = [1.5, 1.0, 2.0]
    acc = [400.0, 150.0, 10.0]
    tr = lspb_via(q, durations=t_d, acc=acc)
    assert abs(tr.tb[1, 0] - tr.tb[1, 1]) > 0.1  # each moving joint blends for its own time
    np.testing.assert_allclose(tr.tb[:, 2], 0.0)
    np.testing.assert_allclose(tr.position(np.linspace(0, 4.5, 50))[:, 2], 5.0)
    assert_lspb_via(tr, q, t_d, acc)


def test_acceleration_per_point_and_joint():
    q = np.array([[0.0, 0.0], [20.0, 5.0], [-5.0, 15.0], [10.0, 0.0], [0.0, 0.0]])
    acc = np.array([[80, 40], [200, 60], [150, 90], [300, 50], [60, 30.0]])
    t_d = [1.0, 1.2, 1.0, 1.5]
    tr = lspb_via(q, durations=t_d, acc=acc)
    assert_lspb_via(tr, q, t_d, acc)
    np.testing.assert_allclose(np.abs(tr.acc), acc * (tr.tb > 0))


def test_repeated_points_stay_still():
    q = [0.0, 10.0, 10.0, 10.0, 0.0]
    tr = lspb_via(q, durations=[1, 1, 1, 1], acc=100)
    assert_lspb_via(tr, q, [1, 1, 1, 1], 100)
    np.testing.assert_allclose(tr.v[1:3, 0], 0.0)


def test_interior_segments_agree_with_rtb_mstraj():
    rtb = pytest.importorskip("roboticstoolbox")
    # rtb blends with fixed-duration quintics (tacc) where Craig uses parabolas of
    # duration |dv|/|a|, and its first/last segments move at dq/tseg; but both put
    # interior segments on the line through (T_k, q_k), (T_k+1, q_k+1), and rtb
    # arrives at the same via times.
    q = np.array([[10.0, 0.0], [35.0, 3.0], [25.0, -2.0], [40.0, 1.0], [10.0, 0.0]])
    t_d = [2.0, 1.5, 1.5, 2.0]
    dt = 0.005
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = rtb.mstraj(q, dt=dt, tacc=0.4, tsegment=t_d)
    ours = lspb_via(q, durations=t_d, acc=300.0)
    np.testing.assert_allclose(ref.arrive, ours.via_times[1:], atol=1e-12)
    for k in (1, 2):
        # well inside segment k, away from both kinds of blend
        inside = (ref.t > ours.via_times[k] + 0.25) & (ref.t < ours.via_times[k + 1] - 0.25)
        np.testing.assert_allclose(ref.qd[inside], np.broadcast_to(ours.v[k], ref.qd[inside].shape), rtol=1e-9)
        # rtb's sample i holds the state of t_i + dt (its linear part starts one tick in)
        np.testing.assert_allclose(ref.q[inside], ours.position(ref.t[inside] + dt), atol=1e-9)


def test_planners_leave_the_callers_arrays_alone():
    q, t, d = np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0])
    v, a = np.zeros((3, 1)), np.zeros((3, 1))
    trajectories = [cubic_via(q, t, v), quintic_via(q, t, v, a), lspb_via(q, durations=d, acc=10.0)]
    for arr in (q, t, d, v, a):
        assert arr.flags.writeable
    q[1] = 5.0
    t[2] = 9.0
    assert [tr.position(1.0)[0] for tr in trajectories[:2]] == [1.0, 1.0] and trajectories[0].duration == 2.0
    assert trajectories[2].points[1, 0] == 1.0


# ------------------------------------------------------------- infeasibility
def test_infeasible_interior_segment_names_segment_joint_and_bound():
    # velocities 0, 10, -10, 0 do not depend on acc: blends 10/a, 20/a, 10/a at points 1-3;
    # segment 1 holds 5/a + 10/a <= 1 s, so the smallest acceleration is 15 exactly
    q = [0.0, 0.0, 10.0, 0.0, 0.0]
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via(q, durations=[1, 1, 1, 1], acc=10.0)
    err = info.value
    assert err.segment == 1 and err.joint == 0
    assert err.bound == pytest.approx(15.0, rel=1e-9)
    assert "segment 1" in str(err) and "joint 0" in str(err) and "15" in str(err)
    assert_bound_is_tight(err, q, [1, 1, 1, 1], 10.0)


def test_infeasible_first_segment_too_short_for_its_acceleration():
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via(**{**CONTRACT, "acc": 10})
    err = info.value
    assert err.segment == 0 and err.joint == 0
    # covering 25 in 2 s from rest needs at least 2*25/2^2 = 12.5, and the blend at point 1 more
    assert "12.5" in str(err) and err.bound > 12.5
    assert_bound_is_tight(err, CONTRACT["points"], CONTRACT["durations"], 10)


def test_infeasible_symmetric_peak_bound_by_hand():
    # 0 -> 10 -> 0 in 1 s + 1 s: t_1 = 1 - sqrt(1 - 20/a), the peak blend lasts 2 t_1, and
    # segment 0 holds t_1 + t_1 <= 1 s, so sqrt(1 - 20/a) >= 1/2: a >= 80/3
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via([0.0, 10.0, 0.0], durations=[1, 1], acc=5.0)
    assert info.value.bound == pytest.approx(80 / 3, rel=1e-9)
    assert "2*10/1^2 = 20" in str(info.value)  # the first segment cannot even be covered at 5
    tr = lspb_via([0.0, 10.0, 0.0], durations=[1, 1], acc=80 / 3 * (1 + 1e-12))
    np.testing.assert_allclose(tr.t_linear[:, 0], 0.0, atol=1e-6)


def test_infeasible_names_the_right_joint():
    q = np.array([[0.0, 0.0], [1.0, 50.0], [0.0, 0.0]])
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via(q, durations=[1, 1], acc=[100.0, 100.0])
    assert info.value.joint == 1
    assert_bound_is_tight(info.value, q, [1, 1], [100.0, 100.0])


def test_infeasible_pass_through_reports_the_users_segment():
    q = [0.0, 10.0, 30.0, 20.0]
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via(q, durations=[2, 2, 4], acc=8.0, pass_through=True)
    err = info.value
    assert 0 <= err.segment <= 2 and f"segment {err.segment}" in str(err)
    assert_bound_is_tight(err, q, [2, 2, 4], 8.0, pass_through=True)


def test_two_point_infeasible_bound_is_eq_7_6_minimum():
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb_via([10.0, 90.0], durations=[1.5], acc=100.0)
    assert info.value.bound == pytest.approx(4 * 80 / 1.5**2, rel=1e-9)  # 142.2


# --------------------------------------------------------------------- v_max
def test_v_max_timing_slowest_joint_sets_each_segment():
    q = np.array([[0.0, 0.0], [4.0, 1.0], [6.0, 7.0], [2.0, 6.0], [0.0, 0.0]])
    speed = np.array([2.0, 1.0])
    tr = lspb_via(q, v_max=speed, acc=1e4)
    D = np.abs(np.diff(q, axis=0))
    # interior segments: exactly the slowest joint's cruise time; blends are negligible at this acc
    np.testing.assert_allclose(tr.durations[1:-1], (D / speed).max(axis=1)[1:-1], rtol=1e-12)
    assert (np.abs(tr.v) <= speed * (1 + 1e-12)).all()
    assert np.isclose(np.abs(tr.v), speed).any(axis=1).all()  # each segment has a joint at its limit
    assert_lspb_via(tr, q, tr.durations, 1e4)


def test_v_max_lengthens_segments_whose_blends_would_overlap():
    q = [0.0, 1.0, 0.0, 1.0, 0.0]
    tr = lspb_via(q, v_max=1.0, acc=0.5)  # turning around needs 4 s per blend at this acceleration
    assert (tr.durations > 1.0).all()
    assert_lspb_via(tr, q, tr.durations, 0.5)
    s = tr.sample()
    assert np.abs(s.qd).max() <= 1.0 + 1e-9


def test_v_max_with_pass_through_respects_the_speed():
    q = np.array([[0.0, 0.0], [3.0, 1.0], [1.0, 4.0], [5.0, 2.0]])
    tr = lspb_via(q, v_max=[1.0, 0.5], acc=2.0, pass_through=True)
    assert_lspb_via(tr, q, tr.durations, 2.0, pass_through=True)
    assert (np.abs(tr.v) <= np.array([1.0, 0.5]) * (1 + 1e-9)).all()


def test_v_max_all_points_equal_is_a_standstill():
    tr = lspb_via([[1.0, 2.0]] * 3, v_max=1.0, acc=1.0)
    assert tr.duration == 0.0
    np.testing.assert_allclose(tr.position(0.0), [1.0, 2.0])
    assert np.isfinite(tr.sample().q).all()


# --------------------------------------------------------------------- cubic
def test_cubic_via_hits_every_point_and_is_c1():
    q = np.array([[0.0, 1.0], [10.0, -2.0], [4.0, 3.0], [8.0, 3.0]])
    t = [0.0, 1.0, 2.5, 4.0]
    tr = cubic_via(q, t)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-12)
    assert junction_gaps(tr, 0).max() < 1e-12 and junction_gaps(tr, 1).max() < 1e-12
    np.testing.assert_allclose(tr.velocity([0.0, 4.0]), 0.0, atol=1e-12)


def test_cubic_heuristic_sign_rule_by_hand():
    # slopes 10, 10, -10, -5: mean at point 1, zero at the turn (point 2), mean at point 3
    v = heuristic_velocities([0, 10, 20, 10, 5], [0, 1, 2, 3, 4])
    np.testing.assert_allclose(v[:, 0], [0, 10, 0, -7.5, 0])
    # a zero slope counts as a change of sign
    v = heuristic_velocities([0, 10, 10, 20], [0, 1, 2, 3])
    np.testing.assert_allclose(v[:, 0], [0, 0, 0, 0])


def test_cubic_continuous_is_scipy_clamped_spline():
    rng = np.random.default_rng(7)
    q = rng.normal(size=(7, 3)) * 20
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, 6))])
    tr = cubic_via(q, t, "continuous")
    ref = CubicSpline(t, q, bc_type="clamped")
    grid = np.linspace(0, t[-1], 777)
    for order in (0, 1, 2):
        np.testing.assert_allclose(tr.evaluate(grid, order), ref(grid, order), atol=1e-9 * scale_of(q))
    assert junction_gaps(tr, 2).max() < 1e-9 * scale_of(q)


def test_cubic_continuous_with_end_velocities():
    q = np.array([0.0, 2.0, -1.0, 3.0])
    t = [0.0, 1.0, 2.0, 3.5]
    tr = cubic_via(q, t, "continuous", v0=1.5, vf=-2.0)
    ref = CubicSpline(t, q, bc_type=((1, 1.5), (1, -2.0)))
    grid = np.linspace(0, 3.5, 200)
    np.testing.assert_allclose(tr.position(grid)[:, 0], ref(grid), atol=1e-12)
    np.testing.assert_allclose(spline_velocities(q, t, 1.5, -2.0)[:, 0], ref(t, 1), atol=1e-12)


def test_cubic_explicit_velocities():
    v = np.array([[0.0], [3.0], [-1.0]])
    tr = cubic_via([0, 2, 1], [0, 1, 3], v)
    np.testing.assert_allclose(tr.velocity([0.0, 1.0, 3.0]), v, atol=1e-12)


def test_fig_7_5_structure_acceleration_jumps_only_at_5_s():
    from robotraj_gym.chapter import FIG_7_5

    tr = cubic_via(FIG_7_5["points"], FIG_7_5["times"])
    assert FIG_7_5["times"][1] == 5.0 and tr.n_pieces == 2
    eps = 1e-9
    left, right = tr.acceleration([5 - eps, 5 + eps])[:, 0]
    assert abs(right - left) > 1.0  # a visible jump
    # elsewhere the acceleration is linear in time, so continuous
    for t0 in (1.0, 2.5, 4.0, 6.0, 7.0):
        a = tr.acceleration([t0 - eps, t0 + eps])[:, 0]
        assert abs(a[1] - a[0]) < 1e-6
    assert junction_gaps(tr, 0).max() < 1e-12 and junction_gaps(tr, 1).max() < 1e-12
    # by hand: cubic segment ends with acceleration -6 D/T^2 + (2 v0 + 4 vf)/T, starts with 6 D/T^2 - (4 v0 + 2 vf)/T
    (q0, q1, q2), (t0, t1, t2) = FIG_7_5["points"], FIG_7_5["times"]
    s1, s2 = (q1 - q0) / (t1 - t0), (q2 - q1) / (t2 - t1)
    vv = (s1 + s2) / 2 if s1 * s2 > 0 else 0.0
    T1, T2 = t1 - t0, t2 - t1
    assert left == pytest.approx(-6 * (q1 - q0) / T1**2 + 4 * vv / T1, rel=1e-9)
    assert right == pytest.approx(6 * (q2 - q1) / T2**2 - 4 * vv / T2, rel=1e-9)


# ------------------------------------------------------------------- quintic
def test_quintic_via_acceleration_continuous_zero_at_points():
    q = np.array([[0.0], [10.0], [4.0], [8.0]])
    t = [0.0, 1.0, 2.5, 4.0]
    tr = quintic_via(q, t)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-12)
    for order in (0, 1, 2):
        assert junction_gaps(tr, order).max() < 1e-10
    np.testing.assert_allclose(tr.acceleration(t), 0.0, atol=1e-10)
    np.testing.assert_allclose(tr.velocity(t)[:, 0], heuristic_velocities(q, t)[:, 0], atol=1e-12)


def test_quintic_continuous_accelerations_make_jerk_continuous():
    rng = np.random.default_rng(3)
    q = rng.normal(size=(6, 2)) * 5
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 2.0, 5))])
    tr = quintic_via(q, t, "continuous", "continuous")
    for order in (0, 1, 2, 3):
        assert junction_gaps(tr, order).max() < 1e-9 * scale_of(tr.jerk(t))
    np.testing.assert_allclose(tr.acceleration([0.0, t[-1]]), 0.0, atol=1e-10)
    np.testing.assert_allclose(tr.velocity(t), spline_velocities(q, t), atol=1e-9)


def test_quintic_explicit_accelerations():
    a = np.array([[0.0], [5.0], [-3.0], [0.0]])
    t = [0.0, 1.0, 2.0, 3.0]
    tr = quintic_via([0, 1, 3, 2], t, accelerations=a)
    np.testing.assert_allclose(tr.acceleration(t), a, atol=1e-10)


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: cubic_via([[0.0], [np.nan]], [0, 1]), "points"),
        (lambda: cubic_via([0.0], [0]), "at least 2 points"),
        (lambda: cubic_via([0, 1, 2], [0, 1]), "times"),
        (lambda: cubic_via([0, 1, 2], [0, 2, 2]), "strictly increasing"),
        (lambda: cubic_via([0, 1, 2], [1, 2, 3]), "start at 0"),
        (lambda: cubic_via([0, 1, 2], [0, 1, 2], "smooth"), "velocities"),
        (lambda: cubic_via([0, 1, 2], [0, 1, 2], np.zeros((2, 1))), "velocities"),
        (lambda: cubic_via([0, 1, 2], [0, 1, 2], np.zeros((3, 1)), v0=1.0), "v0"),
        (lambda: cubic_via([0, 1, 2], [0, 1, 2], v0=[1.0, 2.0]), "v0"),
        (lambda: quintic_via([0, 1, 2], [0, 1, 2], accelerations="smooth"), "accelerations"),
        (lambda: quintic_via([0, 1, 2], [0, 1, 2], accelerations=np.zeros(2)), "accelerations"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1], v_max=1, acc=1), "exactly one"),
        (lambda: lspb_via([0, 1, 2], acc=1), "exactly one"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 0], acc=1), "durations"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1, 1], acc=1), "durations"),
        (lambda: lspb_via([0, 1, 2], durations=[1, np.inf], acc=1), "durations"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1], acc=0), "acc"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1], acc=-5), "acc"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1], acc=[1, 2]), "acc"),
        (lambda: lspb_via([0, 1, 2], durations=[1, 1], acc=np.nan), "acc"),
        (lambda: lspb_via([0, 1, 2], v_max=0.0, acc=1), "v_max"),
    ],
)
def test_bad_input_is_a_value_error_naming_the_argument(call, match):
    with pytest.raises(ValueError, match=match) as info:
        call()
    assert not isinstance(info.value, InfeasibleTrajectoryError)


# ------------------------------------------------------------------- figures
@pytest.mark.parametrize("name", ["7.5", "7.11"])
def test_chapter_figures_draw(name):
    from matplotlib.figure import Figure

    from robotraj_gym.apps.figures import figure, list_figures

    assert name in [n for n, _ in list_figures()]
    fig = figure(name)
    assert isinstance(fig, Figure) and fig.axes


# ------------------------------------------------------------ property tests
# Random via points, durations and accelerations: either a trajectory with
# every property above or an InfeasibleTrajectoryError whose bound is in its
# message and really is the edge of feasibility. Never NaN. About 1600
# examples in all with the default profile.
from hypothesis import event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

# Example counts are multiples of the active hypothesis profile's (tests/conftest.py), so
# HYPOTHESIS_PROFILE=quick shortens these tests too.
EXAMPLES = settings.default.max_examples

_positions = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)
_durations = st.floats(0.05, 5.0)
_log_acc = st.floats(-1.0, 4.0)


@st.composite
def via_problems(draw, max_points=7, max_joints=4):
    p = draw(st.integers(2, max_points))
    n = draw(st.integers(1, max_joints))
    q = draw(hnp.arrays(float, (p, n), elements=_positions))
    durations = draw(hnp.arrays(float, (p - 1,), elements=_durations))
    shape = draw(st.sampled_from([(), (n,), (p, n)]))
    acc = 10.0 ** draw(hnp.arrays(float, shape, elements=_log_acc))
    return q, durations, acc


@st.composite
def timed_points(draw, max_points=8, max_joints=4):
    p = draw(st.integers(2, max_points))
    n = draw(st.integers(1, max_joints))
    q = draw(hnp.arrays(float, (p, n), elements=_positions))
    steps = draw(hnp.arrays(float, (p - 1,), elements=_durations))
    return q, np.concatenate([[0.0], np.cumsum(steps)])


def heuristic_reference(q, t):
    """Craig's sign rule, one point and joint at a time."""
    v = np.zeros_like(q)
    for k in range(1, len(q) - 1):
        for j in range(q.shape[1]):
            before = (q[k, j] - q[k - 1, j]) / (t[k] - t[k - 1])
            after = (q[k + 1, j] - q[k, j]) / (t[k + 1] - t[k])
            if (before > 0 and after > 0) or (before < 0 and after < 0):
                v[k, j] = (before + after) / 2
    return v


@settings(max_examples=6 * EXAMPLES)
@given(via_problems(), st.booleans())
def test_property_lspb_via_valid_or_reports_its_bound(problem, pass_through):
    q, t_d, acc = problem
    try:
        tr = lspb_via(q, durations=t_d, acc=acc, pass_through=pass_through)
    except InfeasibleTrajectoryError as err:
        event("infeasible")
        assert_bound_is_tight(err, q, t_d, acc, pass_through)
        return
    event("feasible")
    assert_lspb_via(tr, q, t_d, acc, pass_through)


@settings(max_examples=3 * EXAMPLES)
@given(via_problems(), hnp.arrays(float, st.integers(1, 1), elements=st.floats(0.05, 50.0)), st.booleans())
def test_property_lspb_via_v_max_always_feasible_within_limits(problem, speed, pass_through):
    q, _, acc = problem
    speed = float(speed[0])
    tr = lspb_via(q, v_max=speed, acc=acc, pass_through=pass_through)
    assert_lspb_via(tr, q, tr.durations, acc, pass_through)
    assert np.abs(tr.v).max() <= speed * (1 + 1e-9)
    s = tr.sample(max(tr.duration / 500, 1e-3))
    assert np.abs(s.qd).max() <= speed * (1 + 1e-9)
    assert np.abs(s.qdd).max() <= np.max(acc) * (1 + 1e-9)
    # interior segments never go faster than the slowest joint's cruise time allows
    D = np.abs(np.diff(q, axis=0))
    assert (tr.durations[1:-1] >= (D / speed).max(axis=1)[1:-1] * (1 - 1e-12)).all()


@settings(max_examples=4 * EXAMPLES)
@given(timed_points(), st.sampled_from(["heuristic", "continuous"]))
def test_property_cubic_via(problem, rule):
    q, t = problem
    tr = cubic_via(q, t, rule)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-9 * scale_of(q))
    v = tr.via_velocities
    assert np.isfinite(tr.sample(t[-1] / 300).qdd).all()
    if tr.n_pieces > 1:
        assert junction_gaps(tr, 0).max() <= 1e-9 * scale_of(q)
        assert junction_gaps(tr, 1).max() <= 1e-9 * scale_of(v)
    if rule == "heuristic":
        np.testing.assert_allclose(v, heuristic_reference(q, t), rtol=1e-12, atol=1e-12 * scale_of(v))
    else:
        ref = CubicSpline(t, q, bc_type="clamped")
        grid = np.linspace(0.0, t[-1], 97)
        for order in (0, 1, 2):
            values = ref(grid, order)
            np.testing.assert_allclose(tr.evaluate(grid, order), values, atol=1e-8 * scale_of(values))


@settings(max_examples=3 * EXAMPLES)
@given(timed_points(), st.sampled_from(["heuristic", "continuous"]), st.sampled_from([None, "continuous"]))
def test_property_quintic_via(problem, rule, accelerations):
    q, t = problem
    tr = quintic_via(q, t, rule, accelerations)
    np.testing.assert_allclose(tr.position(t), q, atol=1e-9 * scale_of(q))
    np.testing.assert_allclose(tr.velocity(t), tr.via_velocities, atol=1e-9 * scale_of(tr.via_velocities))
    assert np.isfinite(tr.sample(t[-1] / 300).qdd).all()
    if accelerations is None:
        assert (tr.via_accelerations == 0).all()
    if tr.n_pieces > 1:
        orders = (0, 1, 2, 3) if accelerations == "continuous" else (0, 1, 2)
        for order in orders:
            values = tr.evaluate(np.linspace(0.0, t[-1], 200), order)
            assert junction_gaps(tr, order).max() <= 1e-8 * scale_of(values)


def _feasible_plan(q, t_d, acc):
    """Craig's plan (the planner's internals) for a problem, or None where it is infeasible."""
    from robotraj_gym.planning import via_lspb

    acc_mag = via_lspb._acceleration_magnitudes(acc, *q.shape)
    plan = via_lspb._craig_plan(q, t_d, acc_mag)
    if via_lspb._violations(plan, t_d).any():
        return None
    np.maximum(plan.t_linear, 0.0, out=plan.t_linear)
    times = np.concatenate([[0.0], np.cumsum(t_d)])
    return plan, times, acc_mag


@settings(max_examples=4 * EXAMPLES)
@given(via_problems())
def test_property_breakpoints_need_no_reordering_when_every_line_is_spaced(problem):
    """lspb_via skips sorting the breakpoints (and clipping them to the duration) when every
    line lasts at least _SPACED of the duration: there the computed breakpoints must already be
    in order and within the duration, the same numbers as sorted and clipped ones."""
    from robotraj_gym.planning import via_lspb

    q, t_d, acc = problem
    planned = _feasible_plan(q, t_d, acc)
    if planned is None:
        event("infeasible")
        return
    plan, times, acc_mag = planned
    spaced = float(plan.t_linear.min()) > via_lspb._SPACED * times[-1]
    event(f"spaced={spaced}")
    fixed = via_lspb._pieces(q, times, plan, acc_mag, spaced=False)
    as_computed = via_lspb._pieces(q, times, _feasible_plan(q, t_d, acc)[0], acc_mag, spaced=True)
    flat = as_computed[0].reshape(-1, q.shape[1])
    if spaced:
        assert (np.diff(flat, axis=0) >= 0.0).all() and (flat <= times[-1]).all()
        for mine, reference in zip(as_computed, fixed, strict=True):
            np.testing.assert_array_equal(mine, reference)
    np.testing.assert_array_equal(as_computed[1][2:], fixed[1][2:])  # the coefficient rows never depend on it


def test_touching_blends_keep_their_breakpoints_in_order():
    """At the smallest feasible acceleration the blends touch (a line of length ~0): rounding
    must not put a blend's end after the next one's start."""
    q = np.array([[0.0, 1.0], [1.3, -0.7], [0.2, 0.9], [2.0, 2.0]])
    t_d = np.array([1.0, 0.7, 1.3])
    bound = 1.0
    for _ in range(q.shape[1] + 1):  # each error names one joint's smallest acceleration
        try:
            tr = lspb_via(q, durations=t_d, acc=bound)
            break
        except InfeasibleTrajectoryError as err:
            bound = err.bound
    assert tr.t_linear.min() < 1e-6 * tr.duration
    jb = tr.joint_breakpoints
    assert (np.diff(jb, axis=0) >= 0.0).all() and jb.max() <= tr.duration
    s = tr.sample(0.001)
    assert np.abs(s.qdd).max() <= bound * (1 + 1e-9)
