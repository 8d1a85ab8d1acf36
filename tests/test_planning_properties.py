"""Property tests for cubic, quintic and LSPB over random moves, durations and limits.

Every draw either yields a valid trajectory (endpoints, continuity, limits,
monotone rest-to-rest motion, no NaN) or, for LSPB, raises
InfeasibleTrajectoryError whose message contains the bound.
"""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from robotraj_gym.planning import InfeasibleTrajectoryError, cubic, lspb, quintic
from robotraj_gym.planning.errors import format_pair

# Example counts are multiples of the active hypothesis profile's (tests/conftest.py), so
# HYPOTHESIS_PROFILE=quick shortens these tests too.
EXAMPLES = settings.default.max_examples

N_JOINTS = st.integers(1, 7)
angle = st.floats(-200.0, 200.0, allow_nan=False, allow_infinity=False)
duration = st.floats(0.05, 20.0)
magnitude = st.floats(0.05, 500.0)


@st.composite
def moves(draw):
    n = draw(N_JOINTS)
    q0 = np.array(draw(st.lists(angle, min_size=n, max_size=n)))
    qf = np.array(draw(st.lists(angle, min_size=n, max_size=n)))
    # sometimes a joint that does not move
    still = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    qf = np.where(still & draw(st.booleans()), q0, qf)
    return q0, qf


def check_valid(traj, q0, qf, acc=None, v_max=None):
    scale = 1.0 + np.abs(np.concatenate([q0, qf])).max()
    assert np.isfinite(traj.coefficients).all()
    np.testing.assert_allclose(traj.position(0.0), q0, atol=1e-9 * scale)
    np.testing.assert_allclose(traj.position(traj.duration), qf, atol=1e-9 * scale)
    np.testing.assert_allclose(traj.velocity([0.0, traj.duration]), 0.0, atol=1e-8 * scale)
    # continuity of position and velocity at every inner breakpoint
    b = traj.breakpoints
    inner = b[1:-1]
    if inner.size:
        eps = 1e-9 * max(traj.duration, 1.0)
        for order, tol in ((0, 1e-6), (1, 1e-5)):
            left = traj.evaluate(np.maximum(inner - eps, 0), order)
            right = traj.evaluate(inner, order)
            slope = 1.0 + np.abs(traj.evaluate(inner, order + 1)).max()
            np.testing.assert_allclose(left, right, atol=tol * scale + 2 * eps * slope * scale)
    s = traj.sample(max(traj.duration / 400, 1e-4))
    assert np.isfinite(s.q).all() and np.isfinite(s.qd).all() and np.isfinite(s.qdd).all()
    # rest-to-rest: each joint moves monotonically towards its goal
    direction = np.sign(qf - q0)
    assert (np.diff(s.q, axis=0) * direction >= -1e-9 * scale).all()
    if v_max is not None:
        assert (np.abs(s.qd) <= np.asarray(v_max) * (1 + 1e-9) + 1e-9).all()
        assert (np.abs(traj.v_max) <= np.asarray(v_max) * (1 + 1e-9) + 1e-9).all()
    if acc is not None:
        assert (np.abs(s.qdd) <= np.asarray(acc) * (1 + 1e-9) + 1e-9).all()


def check_bound_in_message(err):
    asked, bound = format_pair(err.asked, err.bound)
    assert bound in str(err) and asked in str(err)
    assert err.joint is not None


@settings(max_examples=7 * EXAMPLES)
@given(moves(), duration, magnitude)
def test_lspb_tf_and_acc(move, tf, acc):
    q0, qf = move
    try:
        traj = lspb(q0, qf, tf=tf, acc=acc)
    except InfeasibleTrajectoryError as err:
        check_bound_in_message(err)
        assert err.bound > acc and err.quantity == "acceleration"
        return
    assert traj.duration == tf
    assert (acc >= 4 * np.abs(qf - q0) / tf**2 * (1 - 1e-12)).all()
    check_valid(traj, q0, qf, acc=acc)
    assert (traj.tb >= 0).all() and (traj.tb <= tf / 2 + 1e-12).all()


@settings(max_examples=6 * EXAMPLES)
@given(moves(), duration, st.floats(0.01, 200.0))
def test_lspb_tf_and_v_max(move, tf, v_max):
    q0, qf = move
    try:
        traj = lspb(q0, qf, tf=tf, v_max=v_max)
    except InfeasibleTrajectoryError as err:
        check_bound_in_message(err)
        assert err.quantity == "velocity"
        dist = np.abs(qf - q0)[err.joint]
        assert (v_max <= dist / tf * (1 + 1e-9)) or (v_max > 2 * dist / tf)
        return
    check_valid(traj, q0, qf, v_max=v_max)
    moving = qf != q0
    np.testing.assert_allclose(np.abs(traj.v_max[moving]), v_max, rtol=1e-9)


@settings(max_examples=6 * EXAMPLES)
@given(moves(), st.lists(magnitude, min_size=7, max_size=7), st.lists(st.floats(0.05, 200.0), min_size=7, max_size=7))
def test_lspb_minimum_time_respects_both_limits(move, accs, speeds):
    q0, qf = move
    n = q0.size
    acc, v_max = np.array(accs[:n]), np.array(speeds[:n])
    traj = lspb(q0, qf, acc=acc, v_max=v_max)  # always feasible
    if traj.duration == 0:
        assert (q0 == qf).all()
        return
    check_valid(traj, q0, qf, acc=acc, v_max=v_max)
    # some joint is at its limit for the whole blend: it is the one setting tf
    dist = np.abs(qf - q0)
    own = np.where(dist >= v_max**2 / acc, dist / v_max + v_max / acc, 2 * np.sqrt(dist / acc))
    assert traj.duration == np.float64(own.max())


@settings(max_examples=3 * EXAMPLES)
@given(moves(), duration)
def test_cubic_and_quintic_rest_to_rest(move, tf):
    q0, qf = move
    for planner in (cubic, quintic):
        traj = planner(q0, qf, tf)
        check_valid(traj, q0, qf)
        # both are symmetric about the midpoint in time
        scale = 1.0 + np.abs(np.concatenate([q0, qf])).max()
        np.testing.assert_allclose(traj.position(tf / 2), (q0 + qf) / 2, atol=1e-9 * scale)
    assume(True)
