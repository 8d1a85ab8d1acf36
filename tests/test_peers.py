"""Peers as oracles: roboticstoolbox-python for trapezoidal and quintic profiles,
Ruckig for minimum-time durations under velocity and acceleration limits."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotraj_gym.planning import lspb, quintic

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    rtb = pytest.importorskip("roboticstoolbox")
ruckig = pytest.importorskip("ruckig")

# Example counts are multiples of the active hypothesis profile's (tests/conftest.py), so
# HYPOTHESIS_PROFILE=quick shortens these tests too.
EXAMPLES = settings.default.max_examples

angle = st.floats(-3.0, 3.0)


@settings(max_examples=3 * EXAMPLES // 2)
@given(angle, angle, st.floats(0.2, 10.0), st.floats(1.05, 1.95))
def test_lspb_tf_and_v_max_equals_rtb_trapezoidal(q0, qf, tf, speed_factor):
    if abs(qf - q0) < 1e-6:
        return
    speed = speed_factor * abs(qf - q0) / tf  # inside rtb's and the chapter's feasible range
    t = np.linspace(0, tf, 201)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = rtb.trapezoidal(q0, qf, t, speed)
    ours = lspb(q0, qf, tf=tf, v_max=speed)
    np.testing.assert_allclose(ours.position(t)[:, 0], ref.q, atol=1e-9)
    np.testing.assert_allclose(ours.velocity(t)[:, 0], ref.qd, atol=1e-8)
    # rtb samples acceleration at breakpoints from one side; compare away from them
    away = np.min(np.abs(t[:, None] - ours.breakpoints[None, :]), axis=1) > 1e-9
    np.testing.assert_allclose(ours.acceleration(t)[away, 0], ref.qdd[away], atol=1e-7)


def test_lspb_default_rtb_speed_for_seven_joints_matches_mtraj():
    q0, qf = np.linspace(-1, 0.5, 7), np.linspace(0.8, -0.4, 7) + np.arange(7) * 0.3
    t = np.linspace(0, 1.5, 301)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = rtb.mtraj(rtb.trapezoidal, q0, qf, t)
    ours = lspb(q0, qf, tf=1.5, v_max=1.5 * np.abs(qf - q0) / 1.5).sample(0.005)
    np.testing.assert_allclose(ours.q, ref.q, atol=1e-9)
    np.testing.assert_allclose(ours.qd, ref.qd, atol=1e-8)


@settings(max_examples=3 * EXAMPLES // 2)
@given(angle, angle, st.floats(0.2, 10.0), angle, angle)
def test_quintic_equals_rtb_quintic(q0, qf, tf, v0, vf):
    t = np.linspace(0, tf, 101)
    ref = rtb.quintic(q0, qf, t, v0, vf)
    ours = quintic(q0, qf, tf, v0=v0, vf=vf)
    np.testing.assert_allclose(ours.position(t)[:, 0], ref.q, atol=1e-9)
    np.testing.assert_allclose(ours.velocity(t)[:, 0], ref.qd, atol=1e-8)
    np.testing.assert_allclose(ours.acceleration(t)[:, 0], ref.qdd, atol=1e-7)


def test_quintic_equals_rtb_jtraj_for_seven_joints():
    rng = np.random.default_rng(7)
    q0, qf = rng.uniform(-2, 2, 7), rng.uniform(-2, 2, 7)
    t = np.linspace(0, 2.5, 501)
    ref = rtb.jtraj(q0, qf, t)
    ours = quintic(q0, qf, 2.5)
    np.testing.assert_allclose(ours.position(t), ref.q, atol=1e-9)
    np.testing.assert_allclose(ours.velocity(t), ref.qd, atol=1e-8)
    np.testing.assert_allclose(ours.acceleration(t), ref.qdd, atol=1e-7)


def ruckig_duration(q0, qf, v_max, a_max):
    n = len(q0)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(q0)
    inp.target_position = list(qf)
    inp.max_velocity = list(v_max)
    inp.max_acceleration = list(a_max)
    inp.max_jerk = [float("inf")] * n
    traj = ruckig.Trajectory(n)
    result = ruckig.Ruckig(n).calculate(inp, traj)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished)
    return traj.duration


@settings(max_examples=2 * EXAMPLES)
@given(
    st.integers(1, 7).flatmap(
        lambda n: st.tuples(
            st.lists(angle, min_size=n, max_size=n),
            st.lists(angle, min_size=n, max_size=n),
            st.lists(st.floats(0.1, 5.0), min_size=n, max_size=n),
            st.lists(st.floats(0.1, 20.0), min_size=n, max_size=n),
        )
    )
)
def test_minimum_time_lspb_duration_equals_ruckig(case):
    q0, qf, v_max, a_max = case
    if np.allclose(q0, qf, atol=1e-9):
        return
    ours = lspb(q0, qf, acc=a_max, v_max=v_max)
    assert ours.duration == pytest.approx(ruckig_duration(q0, qf, v_max, a_max), abs=1e-6)
