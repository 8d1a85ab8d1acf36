"""The Trajectory type: shapes, clamping, sampling, chaining, and the evaluator
checked against scipy's PPoly as an independent oracle."""

import pickle

import numpy as np
import pytest
from scipy.interpolate import PPoly

from robotraj_gym.planning import Trajectory, cubic, lspb, quintic
from robotraj_gym.planning import trajectory as trajectory_module


def random_trajectory(rng, m=4, k=4, n=3):
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 1.0, m))])
    return Trajectory(breaks, rng.normal(size=(m, k, n)))


def scipy_oracle(traj):
    """The same piecewise polynomial built directly as scipy PPoly (descending powers)."""
    c = np.transpose(np.asarray(traj.coefficients)[:, ::-1, :], (1, 0, 2))
    return PPoly(c, traj.breakpoints)


@pytest.mark.parametrize("m", [1, 3, 40])  # 40 pieces for 257 times takes the gathered path
def test_evaluator_matches_scipy_ppoly_for_every_derivative(m):
    rng = np.random.default_rng(m)
    traj = random_trajectory(rng, m=m, k=6, n=2)
    oracle = scipy_oracle(traj)
    t = np.sort(rng.uniform(0, traj.duration, 257))
    for order, method in enumerate([traj.position, traj.velocity, traj.acceleration, traj.jerk]):
        np.testing.assert_allclose(method(t), oracle(t, nu=order), rtol=1e-10, atol=1e-10)


def test_unsorted_times_give_the_same_values_as_sorted():
    rng = np.random.default_rng(1)
    traj = random_trajectory(rng, m=5)
    t = rng.uniform(0, traj.duration, 100)
    order = np.argsort(t)
    np.testing.assert_allclose(traj.position(t)[order], traj.position(t[order]), rtol=0, atol=1e-12)


def test_shapes_scalar_array_and_one_joint():
    traj = lspb([10, 25], [90, 60], tf=1.5, acc=200)
    assert traj.position(0.75).shape == (2,)
    assert traj.position([0.1, 0.2, 0.3]).shape == (3, 2)
    assert traj.position(np.zeros((2, 5))).shape == (2, 5, 2)
    one = cubic(0.0, 1.0, 2.0)
    assert one.n_joints == 1
    assert one.position(1.0).shape == (1,)
    assert one.position([0.0, 1.0]).shape == (2, 1)


def test_outside_the_time_range_the_end_state_is_held_at_rest():
    traj = cubic([0.0, 1.0], [2.0, -1.0], 2.0, v0=[0.5, 0.0], vf=[0.3, 0.0])
    np.testing.assert_array_equal(traj.position(-1.0), traj.position(0.0))
    np.testing.assert_array_equal(traj.position(5.0), traj.position(2.0))
    for method in (traj.velocity, traj.acceleration, traj.jerk):
        np.testing.assert_array_equal(method([-0.1, 2.1]), np.zeros((2, 2)))
    # inside the range the end velocity is the planned one
    np.testing.assert_allclose(traj.velocity(2.0), [0.3, 0.0], atol=1e-12)


def test_sample_grid_includes_both_ends_and_matches_pointwise_evaluation():
    traj = lspb([10, 25], [90, 60], tf=1.5, acc=200)
    s = traj.sample(0.005)
    assert s.t.shape == (301,)
    assert s.q.shape == s.qd.shape == s.qdd.shape == (301, 2)
    assert s.t[0] == 0.0 and s.t[-1] == 1.5
    np.testing.assert_allclose(np.diff(s.t), 0.005, atol=1e-12)
    np.testing.assert_allclose(s.q, traj.position(s.t), atol=1e-12)
    np.testing.assert_allclose(s.qd, traj.velocity(s.t), atol=1e-12)
    np.testing.assert_allclose(s.qdd, traj.acceleration(s.t), atol=1e-9)


def test_sample_grid_for_a_duration_that_is_not_a_multiple_of_dt():
    traj = cubic(0.0, 1.0, 1.0012)
    t = traj.sample(0.005).t
    assert t[-1] == pytest.approx(1.0012) and t[-2] == pytest.approx(1.0)
    assert len(t) == 202


@pytest.mark.parametrize("dt", [0.0, -0.005, float("nan"), float("inf"), "fast"])
def test_sample_rejects_bad_periods(dt):
    with pytest.raises(ValueError, match="dt"):
        cubic(0.0, 1.0, 1.0).sample(dt)


def test_then_chains_segments_and_shifts_time():
    a = quintic([0.0, 0.0], [1.0, 2.0], 1.0, vf=[0.5, 0.0])
    b = quintic([1.0, 2.0], [3.0, 2.0], 2.0, v0=[0.5, 0.0])
    ab = a.then(b)
    assert ab.duration == pytest.approx(3.0)
    t = np.linspace(0, 3, 301)
    expected = np.where((t <= 1.0)[:, None], a.position(np.minimum(t, 1.0)), b.position(np.maximum(t - 1.0, 0.0)))
    np.testing.assert_allclose(ab.position(t), expected, atol=1e-12)


def test_then_mixes_degrees_by_padding():
    a = lspb(0.0, 1.0, tf=1.0, acc=8.0)
    b = cubic(1.0, 0.0, 1.0)
    ab = a.then(b)
    assert ab.degree == 3
    np.testing.assert_allclose(ab.position([0.5, 1.5]), [a.position(0.5), b.position(0.5)])


def test_then_refuses_a_jump_and_says_how_large():
    a = cubic(0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"position jumps from 1 to 1.5"):
        a.then(cubic(1.5, 2.0, 1.0))
    with pytest.raises(ValueError, match="velocity"):
        a.then(cubic(1.0, 2.0, 1.0, v0=1.0))
    with pytest.raises(ValueError, match="joints"):
        a.then(cubic([1.0, 0.0], [2.0, 0.0], 1.0))


def test_constructor_validates_shapes_and_values():
    with pytest.raises(ValueError, match="coefficients"):
        Trajectory([0.0, 1.0], np.zeros((2, 3, 1)))
    with pytest.raises(ValueError, match="start at 0"):
        Trajectory([1.0, 2.0], np.zeros((1, 3, 1)))
    with pytest.raises(ValueError, match="non-decreasing"):
        Trajectory([0.0, 2.0, 1.0], np.zeros((2, 3, 1)))
    with pytest.raises(ValueError, match="finite"):
        Trajectory([0.0, 1.0], np.full((1, 3, 1), np.nan))
    with pytest.raises(ValueError, match="t must be finite"):
        cubic(0.0, 1.0, 1.0).position(np.nan)


def test_facts_are_read_only_attributes():
    traj = lspb([10, 25], [90, 60], tf=1.5, acc=200)
    assert set(traj.facts) >= {"tb", "v_max", "acc", "tf"}
    with pytest.raises(ValueError):
        traj.tb[0] = 1.0
    with pytest.raises(ValueError):
        traj.coefficients[0, 0, 0] = 1.0
    with pytest.raises(AttributeError, match="not_a_fact"):
        traj.not_a_fact  # noqa: B018
    with pytest.raises(AttributeError):
        traj.tb = np.zeros(2)
    assert "tb" in dir(traj)


def test_pickle_round_trip_keeps_values_and_facts():
    traj = lspb([10, 25], [90, 60], tf=1.5, acc=200)
    back = pickle.loads(pickle.dumps(traj))
    np.testing.assert_array_equal(back.sample().q, traj.sample().q)
    np.testing.assert_array_equal(back.tb, traj.tb)


def test_to_ppoly_agrees_with_the_evaluator():
    traj = lspb([0.0, 1.0, 2.0], [3.0, -1.0, 2.5], tf=2.0, acc=[4.0, 3.0, 1.0])
    t = np.linspace(0, 2.0, 101)
    np.testing.assert_allclose(traj.to_ppoly()(t), traj.position(t), atol=1e-12)


def test_gathered_and_run_paths_of_the_evaluator_agree(monkeypatch):
    traj = lspb(np.zeros(4), [1.0, 2.0, 3.0, 4.0], acc=2.0, v_max=1.5)
    t = traj.sample_times()
    runs = traj.sample()
    monkeypatch.setattr(trajectory_module, "_TIMES_PER_RUN", 10**9)
    fresh = pickle.loads(pickle.dumps(traj))  # no cached coefficients
    gathered = fresh.sample()
    for a, b in zip(runs, gathered, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    assert len(t) == len(runs.t)


@pytest.mark.parametrize(
    ("duration", "dt"),
    [(3.0 + 1e-8, 1.0), (1.0 + 3e-7 * 0.005, 0.005), (2.0 - 1e-12, 0.5), (0.3 + 1e-9, 0.1), (7.0, 0.005)],
)
def test_sample_never_ends_with_a_step_below_a_millionth_of_dt(duration, dt):
    traj = cubic(0.0, 1.0, duration)
    t = traj.sample(dt).t
    steps = np.diff(t)
    assert t[0] == 0.0 and t[-1] == duration
    assert steps.min() >= 1e-6 * dt and steps.max() <= dt * (1 + 1e-6) + 1e-15
    np.testing.assert_allclose(steps[:-1], dt, rtol=1e-9)  # only the last step differs


def test_sample_of_a_trajectory_shorter_than_the_merge_threshold_keeps_both_ends():
    t = cubic(0.0, 1.0, 1e-9).sample(0.005).t
    assert t.tolist() == [0.0, 1e-9]
