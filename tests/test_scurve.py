"""Jerk-limited S-curves: Ruckig as the oracle for durations and profiles, the limits, continuity,
synchronisation, stretching to a given tf, and bad input."""

import math
import re

import numpy as np
import pytest
import ruckig
from hypothesis import given, settings
from hypothesis import strategies as st

from robotraj_gym.planning import (
    InfeasibleTrajectoryError,
    SCurveTrajectory,
    Trajectory,
    lspb,
    scurve,
    scurve_minimum_time,
    scurve_via,
)
from robotraj_gym.validation import InvalidArgumentError

EXAMPLES = settings.default.max_examples
# Limits hold up to rounding of the products that build the coefficients.
LIMIT_RTOL = 1e-9


# ---------------------------------------------------------------- the oracle
def ruckig_plan(q0, qf, v_max, acc, jerk, tf=None):
    """Ruckig's time-synchronised rest-to-rest trajectory under the same limits (and minimum duration tf)."""
    n = len(q0)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(q0)
    inp.target_position = list(qf)
    inp.max_velocity = list(v_max)
    inp.max_acceleration = list(acc)
    inp.max_jerk = list(jerk)
    inp.synchronization = ruckig.Synchronization.Time
    if tf is not None:
        inp.minimum_duration = tf
    traj = ruckig.Trajectory(n)
    assert ruckig.Ruckig(n).calculate(inp, traj) == ruckig.Result.Working
    return traj


def ruckig_positions(traj, times):
    return np.array([traj.at_time(t)[0] for t in times])


def assert_same_profiles(ours, theirs, q0, qf, jerk, atol):
    """Positions equal Ruckig's for every joint whose Ruckig profile runs at the jerk limit.

    A joint given far more time than it needs (tf thousands of times its jerk
    time) can be slowed down by several profiles; there Ruckig sometimes
    lowers the jerk instead of the cruise velocity. The duration is the same,
    the profile is not, so such joints are counted, not compared. Returns
    (compared, skipped).
    """
    full_jerk = np.array([abs(abs(p.j[0]) - j) <= 1e-9 * j for p, j in zip(theirs.profiles[0], jerk, strict=True)])
    full_jerk |= qf == q0
    times = np.linspace(0.0, theirs.duration, 41)
    scale = 1.0 + np.abs(qf - q0).max()
    np.testing.assert_allclose(
        ours.position(times)[:, full_jerk], ruckig_positions(theirs, times)[:, full_jerk], atol=atol * scale
    )
    return int(full_jerk.sum()), int((~full_jerk).sum())


def random_move(rng):
    """1-7 joints with limits over two to three decades and distances from 1e-4 to 30: many moves
    reach neither v_max nor acc, many reach only one, some joints do not move at all."""
    n = int(rng.integers(1, 8))
    q0 = rng.uniform(-3.0, 3.0, n)
    dist = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-4.0, 1.5, n)
    dist[rng.random(n) < 0.05] = 0.0
    v_max = 10.0 ** rng.uniform(-1.0, 1.0, n)
    acc = 10.0 ** rng.uniform(-1.0, 1.5, n)
    jerk = 10.0 ** rng.uniform(-1.0, 2.5, n)
    return q0, q0 + dist, v_max, acc, jerk


def regime(traj):
    """Per joint: whether the fastest-joint-like profile reaches its cruise (T_v > 0) and a plateau (T_c > 0)."""
    phases = traj.phase_durations
    return phases[3] > 1e-12 * traj.duration, phases[1] > 1e-12 * traj.duration


# ------------------------------------------------------- Ruckig: durations
def test_durations_equal_ruckigs_on_1000_random_moves():
    rng = np.random.default_rng(2024)
    seen = {"no cruise": 0, "no plateau": 0, "neither": 0, "both": 0, "still joint": 0}
    for _ in range(1000):
        q0, qf, v_max, acc, jerk = random_move(rng)
        ours = scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk)
        theirs = ruckig_plan(q0, qf, v_max, acc, jerk)
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-6, rel=0)
        # each joint's own minimum time too, and the slowest sets the synchronised duration
        alone = scurve_minimum_time(np.abs(qf - q0), v_max, acc, jerk)
        np.testing.assert_allclose(alone, theirs.independent_min_durations, atol=1e-6, rtol=0)
        assert ours.duration == alone.max()
        # the fastest profile of the slowest joint: what regime it was in
        slowest = int(alone.argmax())
        alone_traj = scurve(q0[slowest], qf[slowest], v_max=v_max[slowest], acc=acc[slowest], jerk=jerk[slowest])
        cruise, plateau = (bool(x[0]) for x in regime(alone_traj))
        key = {(True, True): "both", (False, True): "no cruise", (True, False): "no plateau"}.get(
            (cruise, plateau), "neither"
        )
        seen[key] += 1
        seen["still joint"] += int((qf == q0).any())
    # the sample covers every regime, including moves too short to reach v_max, acc, or either
    assert min(seen.values()) >= 20, seen


def test_profiles_equal_ruckigs_not_only_durations():
    # Ruckig picks, for a joint given more than its minimum time, the profile that keeps
    # the jerk at its limit and lowers the cruise velocity; so does scurve, to rounding.
    rng = np.random.default_rng(7)
    counts = np.zeros(2, dtype=int)
    for _ in range(150):
        q0, qf, v_max, acc, jerk = random_move(rng)
        ours = scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk)
        theirs = ruckig_plan(q0, qf, v_max, acc, jerk)
        counts += assert_same_profiles(ours, theirs, q0, qf, jerk, atol=1e-9)
    assert counts[1] <= 0.02 * counts.sum(), counts


def test_synchronised_durations_have_no_blocked_intervals():
    # A rest-to-rest joint can take any duration above its minimum, so Ruckig's time
    # synchronisation never skips a blocked interval: it lands on the largest minimum.
    rng = np.random.default_rng(11)
    for _ in range(200):
        q0, qf, v_max, acc, jerk = random_move(rng)
        theirs = ruckig_plan(q0, qf, v_max, acc, jerk)
        assert theirs.duration == pytest.approx(max(theirs.independent_min_durations), abs=1e-9)


def test_stretched_to_tf_equals_ruckig_with_that_minimum_duration():
    rng = np.random.default_rng(5)
    counts = np.zeros(2, dtype=int)
    for _ in range(150):
        q0, qf, v_max, acc, jerk = random_move(rng)
        shortest = scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk).duration
        tf = max(shortest, 1e-3) * 10.0 ** rng.uniform(0.0, 1.5)
        ours = scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk, tf=tf)
        theirs = ruckig_plan(q0, qf, v_max, acc, jerk, tf=tf)
        assert ours.duration == tf
        assert theirs.duration == pytest.approx(tf, abs=1e-9)
        counts += assert_same_profiles(ours, theirs, q0, qf, jerk, atol=1e-8)
    assert counts[1] <= 0.02 * counts.sum(), counts


# ------------------------------------------------------ properties of a plan
limit = st.floats(0.05, 50.0)
moves = st.integers(1, 7).flatmap(
    lambda n: st.tuples(
        st.lists(st.floats(-5.0, 5.0), min_size=n, max_size=n),
        st.lists(
            st.one_of(st.just(0.0), st.floats(-20.0, 20.0).filter(lambda d: abs(d) > 1e-6)), min_size=n, max_size=n
        ),
        st.lists(limit, min_size=n, max_size=n),
        st.lists(limit, min_size=n, max_size=n),
        st.lists(st.floats(0.05, 500.0), min_size=n, max_size=n),
    )
)
stretch = st.one_of(st.none(), st.floats(1.0, 20.0))


def plan(move, factor):
    q0, dist, v_max, acc, jerk = (np.array(x, dtype=float) for x in move)
    qf = q0 + dist
    tf = None
    if factor is not None:
        tf = max(scurve_minimum_time(np.abs(dist), v_max, acc, jerk).max(), 1e-3) * factor
    return q0, qf, v_max, acc, jerk, scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk, tf=tf)


def joint_pieces(traj):
    """Every joint's own breakpoints (m+1, n) and cubic coefficients (m, 4, n): the form the plan is built
    in (merged onto shared breakpoints, pieces closer than the merge tolerance are joined)."""
    return traj.joint_breakpoints, traj.joint_coefficients


def piece_ends(traj):
    """Per-joint pieces: widths (m, n), and position, velocity, acceleration at the start and end of each."""
    b, c = joint_pieces(traj)
    w = np.diff(b, axis=0)
    c0, c1, c2, c3 = (c[:, i] for i in range(4))
    starts = (c0, c1, 2.0 * c2)
    ends = (c0 + w * (c1 + w * (c2 + w * c3)), c1 + w * (2.0 * c2 + 3.0 * w * c3), 2.0 * c2 + 6.0 * w * c3)
    return w, c, starts, ends


def per_piece_extremes(traj):
    """|v|, |a|, |jerk| maxima of every joint from its piece coefficients, exactly: on a cubic piece the
    jerk is constant, the acceleration linear (extreme at an end) and the velocity quadratic
    (extreme at an end or at its vertex)."""
    w, c, starts, ends = piece_ends(traj)
    c2, c3 = c[:, 2], c[:, 3]
    jerk = np.abs(6.0 * c3).max(axis=0)
    acc = np.maximum(np.abs(starts[2]), np.abs(ends[2])).max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.clip(np.where(c3 != 0.0, -c2 / (3.0 * c3), 0.0), 0.0, w)
    at_vertex = np.abs(c[:, 1] + vertex * (2.0 * c2 + 3.0 * vertex * c3))
    vel = np.maximum.reduce([np.abs(starts[1]), np.abs(ends[1]), at_vertex]).max(axis=0)
    return vel, acc, jerk


@settings(max_examples=EXAMPLES)
@given(moves, stretch)
def test_no_limit_exceeded_in_the_coefficients_or_on_dense_samples(move, factor):
    _q0, _qf, v_max, acc, jerk, traj = plan(move, factor)
    # A breakpoint near tf is known to about eps * tf: a piece's end can sit that much late,
    # where its acceleration (velocity) has moved on by jerk (acceleration) times that.
    late = 4.0 * np.finfo(float).eps * traj.duration
    slack = (acc * late, jerk * late, 0.0)
    for peak, bound, extra in zip(per_piece_extremes(traj), (v_max, acc, jerk), slack, strict=True):
        assert (peak <= bound * (1.0 + LIMIT_RTOL) + extra).all()
    t = np.linspace(0.0, traj.duration, 1000)
    for order, bound in ((1, v_max), (2, acc), (3, jerk)):
        assert (np.abs(traj.evaluate(t, order)) <= bound * (1.0 + LIMIT_RTOL)).all()


@settings(max_examples=EXAMPLES)
@given(moves, stretch)
def test_position_velocity_acceleration_continuous_endpoints_at_rest(move, factor):
    q0, qf, _v, acc, jerk, traj = plan(move, factor)
    _w, _c, starts, ends = piece_ends(traj)
    scale = 1.0 + np.abs(np.concatenate([q0, qf])).max()
    # rounding grows with tf: a breakpoint near tf carries an error of about eps * tf
    slack = 1.0 + traj.duration
    tolerances = (1e-12 * scale * slack, 1e-12 * (1.0 + acc.max()) * slack, 1e-12 * (1.0 + jerk.max()) * slack)
    for k, tol in enumerate(tolerances):
        np.testing.assert_allclose(ends[k][:-1], starts[k][1:], atol=tol, rtol=0)
    np.testing.assert_allclose(traj.position(0.0), q0, atol=1e-12 * scale, rtol=0)
    np.testing.assert_allclose(traj.position(traj.duration), qf, atol=1e-10 * scale, rtol=0)
    for order in (1, 2):
        np.testing.assert_allclose(traj.evaluate([0.0, traj.duration], order), 0.0, atol=tolerances[order])


@settings(max_examples=EXAMPLES)
@given(moves, stretch)
def test_every_joint_moves_until_tf_and_the_slowest_at_its_minimum_time(move, factor):
    q0, qf, v_max, acc, jerk, traj = plan(move, factor)
    tf = traj.duration
    np.testing.assert_allclose(traj.phase_durations.sum(axis=0), tf, rtol=1e-12)
    np.testing.assert_array_equal(joint_pieces(traj)[0][-1], tf)
    moving = qf != q0
    # a joint that arrived early would be still at qf just before tf; every moving joint is not
    before = traj.position(tf * (1.0 - 1e-3))
    assert (np.abs(before - qf)[moving] > 0.0).all()
    assert (traj.position(np.linspace(0.0, tf, 50))[:, ~moving] == q0[~moving]).all()
    minimum = scurve_minimum_time(np.abs(qf - q0), v_max, acc, jerk)
    if factor is None:
        assert tf == minimum.max()
    # every joint moves monotonically from q0 to qf (no overshoot)
    q = traj.position(np.linspace(0.0, tf, 400))
    steps = np.diff(q, axis=0) * np.sign(qf - q0)
    assert (steps >= -1e-12 * (1.0 + np.abs(q).max())).all()


@settings(max_examples=EXAMPLES)
@given(moves)
def test_facts_describe_the_profile(move):
    q0, qf, v_max, acc, jerk, traj = plan(move, None)
    assert isinstance(traj, SCurveTrajectory) and isinstance(traj, Trajectory)
    assert tuple(traj.facts) == ("tf", "phase_durations", "v_peak", "a_peak", "j_peak")
    direction = np.sign(qf - q0)
    np.testing.assert_array_equal(traj.j_peak, direction * jerk)
    np.testing.assert_allclose(traj.velocity(traj.duration / 2), traj.v_peak, atol=1e-12 * (1 + v_max.max()))
    assert (np.abs(traj.v_peak) <= v_max * (1 + LIMIT_RTOL)).all()
    assert (np.abs(traj.a_peak) <= acc * (1 + LIMIT_RTOL)).all()
    t_j = traj.phase_durations[0]
    np.testing.assert_allclose(traj.a_peak, traj.j_peak * t_j, rtol=1e-12)
    for fact in (traj.phase_durations, traj.v_peak, traj.a_peak, traj.j_peak):
        assert not fact.flags.writeable


# ----------------------------------------------------------------- cases
def test_regimes_by_hand():
    # v_max = 1, acc = 2, jerk = 10 (a/j = 0.2 s, v_max j >= acc^2: both limits reachable)
    full = scurve(0.0, 3.0, v_max=1.0, acc=2.0, jerk=10.0)  # T = D/v + v/a + a/j
    assert full.duration == pytest.approx(3.0 + 0.5 + 0.2, abs=1e-12)
    # too short to cruise, long enough to reach acc: D >= 2 a^3 / j^2 = 0.16
    short = scurve(0.0, 0.5, v_max=1.0, acc=2.0, jerk=10.0)
    t_a = (0.2 + math.sqrt(0.04 + 4 * 0.5 / 2.0)) / 2
    assert short.duration == pytest.approx(2 * t_a, abs=1e-12)
    assert abs(short.v_peak[0]) < 1.0 and short.a_peak[0] == pytest.approx(2.0)
    # reaches neither: T = 4 (D / (2 j))^(1/3)
    tiny = scurve(0.0, 0.01, v_max=1.0, acc=2.0, jerk=10.0)
    assert tiny.duration == pytest.approx(4 * (0.01 / 20) ** (1 / 3), abs=1e-12)
    assert abs(tiny.a_peak[0]) < 2.0
    # v_max j < acc^2: the velocity limit is reached before the acceleration limit
    slow = scurve(0.0, 3.0, v_max=0.1, acc=2.0, jerk=10.0)
    assert slow.duration == pytest.approx(3.0 / 0.1 + 2 * math.sqrt(0.1 / 10.0), abs=1e-12)


def test_per_joint_limits_and_a_still_joint_in_one_plan():
    traj = scurve([0.0, 1.0, -1.0], [1.0, 1.0, 2.0], v_max=[1.0, 1.0, 2.0], acc=[2.0, 1.0, 3.0], jerk=5.0)
    alone = [scurve(0.0, 1.0, v_max=1.0, acc=2.0, jerk=5.0), scurve(-1.0, 2.0, v_max=2.0, acc=3.0, jerk=5.0)]
    assert traj.duration == max(a.duration for a in alone)
    np.testing.assert_array_equal(traj.position(np.linspace(0, traj.duration, 9))[:, 1], 1.0)
    assert traj.j_peak.tolist() == [5.0, 0.0, 5.0]


def test_zero_move_has_zero_duration_unless_tf_is_given():
    still = scurve([1.0, 2.0], [1.0, 2.0], v_max=1.0, acc=1.0, jerk=1.0)
    assert still.duration == 0.0
    np.testing.assert_array_equal(still.position(0.0), [1.0, 2.0])
    held = scurve([1.0, 2.0], [1.0, 2.0], v_max=1.0, acc=1.0, jerk=1.0, tf=2.0)
    assert held.duration == 2.0
    np.testing.assert_array_equal(held.sample().q, [[1.0, 2.0]] * len(held.sample().t))


def test_it_is_a_trajectory_like_any_other():
    traj = scurve([0.0, 0.0], [1.0, -2.0], v_max=1.5, acc=4.0, jerk=30.0)
    s = traj.sample(0.005)
    assert s.t[-1] == traj.duration and s.q.shape == (len(s.t), 2)
    back = Trajectory.from_ppoly(traj.to_ppoly())
    t = np.linspace(0, traj.duration, 33)
    np.testing.assert_allclose(back.position(t), traj.position(t), atol=1e-12)
    chained = traj.then(scurve([1.0, -2.0], [0.0, 0.0], v_max=1.5, acc=4.0, jerk=30.0))
    np.testing.assert_allclose(chained.position(chained.duration), [0.0, 0.0], atol=1e-12)


def test_jerk_limited_where_lspb_is_not():
    # the same move and limits: LSPB's acceleration jumps, the S-curve's ramps in 4/30 s
    q0, qf = [0.0], [2.0]
    trapezoid = lspb(q0, qf, acc=4.0, v_max=1.5)
    s_curve = scurve(q0, qf, v_max=1.5, acc=4.0, jerk=30.0)
    assert s_curve.duration > trapezoid.duration
    dt = 1e-6
    jump = lambda traj, t: abs(traj.acceleration(t + dt)[0] - traj.acceleration(t - dt)[0])  # noqa: E731
    assert jump(trapezoid, trapezoid.tb[0]) == pytest.approx(4.0)
    assert jump(s_curve, s_curve.phase_durations[0, 0]) <= 30.0 * 2 * dt * (1 + 1e-6)


# -------------------------------------------------------------- infeasible tf
def test_tf_below_the_minimum_raises_with_the_minimum():
    q0, qf = [0.0, 0.0, 0.0], [0.5, 3.0, -1.0]
    limits = {"v_max": 1.0, "acc": 2.0, "jerk": 10.0}
    minimum = scurve(q0, qf, **limits).duration
    with pytest.raises(InfeasibleTrajectoryError) as info:
        scurve(q0, qf, **limits, tf=0.9 * minimum)
    err = info.value
    assert (err.quantity, err.kind, err.joint) == ("duration", "minimum", 1)
    assert err.bound == minimum == err.nearest_feasible
    assert err.asked == pytest.approx(0.9 * minimum)
    assert f"{minimum:.4g}" in str(err) and "joint 1" in str(err)
    # the bound itself is feasible, and gives the minimum-time plan
    at_bound = scurve(q0, qf, **limits, tf=err.bound)
    np.testing.assert_allclose(
        at_bound.position(np.linspace(0, minimum, 20)),
        scurve(q0, qf, **limits).position(np.linspace(0, minimum, 20)),
        atol=1e-12,
    )


def test_tf_a_hair_below_the_minimum_prints_digits_that_differ():
    minimum = scurve(0.0, 1.0, v_max=1.0, acc=1.0, jerk=1.0).duration
    with pytest.raises(InfeasibleTrajectoryError) as info:
        scurve(0.0, 1.0, v_max=1.0, acc=1.0, jerk=1.0, tf=minimum * (1 - 1e-9))
    asked, bound = re.findall(r"[\d.]+(?= s)", str(info.value))[:2]
    assert asked != bound


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("name", ["v_max", "acc", "jerk"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, [1.0, -2.0]])
def test_non_positive_or_non_finite_limits_name_the_argument(name, bad):
    limits = {"v_max": 1.0, "acc": 1.0, "jerk": 1.0, name: bad}
    with pytest.raises(InvalidArgumentError, match=rf"^{name}\b") as info:
        scurve([0.0, 0.0], [1.0, 1.0], **limits)
    assert info.value.argument == name


@pytest.mark.parametrize("name", ["v_max", "acc", "jerk"])
def test_limits_of_the_wrong_shape_name_the_argument(name):
    limits = {"v_max": 1.0, "acc": 1.0, "jerk": 1.0, name: [1.0, 2.0, 3.0]}
    with pytest.raises(InvalidArgumentError, match=rf"^{name} must .*\(2,\)"):
        scurve([0.0, 0.0], [1.0, 1.0], **limits)


def test_bad_endpoints_and_tf():
    limits = {"v_max": 1.0, "acc": 1.0, "jerk": 1.0}
    with pytest.raises(InvalidArgumentError, match="q0 and qf"):
        scurve([0.0, 0.0], [1.0], **limits)
    with pytest.raises(InvalidArgumentError, match="qf"):
        scurve([0.0], [math.nan], **limits)
    for tf in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InvalidArgumentError, match=r"^tf"):
            scurve(0.0, 1.0, **limits, tf=tf)
    for bad in (None, True, "fast"):
        with pytest.raises(TypeError, match="v_max"):
            scurve(0.0, 1.0, v_max=bad, acc=1.0, jerk=1.0)
    with pytest.raises(TypeError):
        scurve(0.0, 1.0, v_max=1.0, acc=1.0)  # the jerk limit is required


@pytest.mark.parametrize(
    ("dist", "limit"), [(1e-300, 1e300), (1e12, 1e-300), (1e300, 1e-300)], ids=["underflow", "overflow", "huge"]
)
def test_durations_outside_float_range_raise_instead_of_returning_nonsense(dist, limit):
    with pytest.raises(InvalidArgumentError, match="qf - q0 of joint 0") as info:
        scurve(0.0, dist, v_max=limit, acc=limit, jerk=limit)
    assert info.value.argument == "qf"


@pytest.mark.parametrize("scale", [1e-9, 1e-3, 1e3, 1e9])
def test_extreme_but_representable_scales_stay_exact(scale):
    # the same move in other units: times unchanged, positions scaled
    base = scurve([0.0, 0.0], [1.0, 0.3], v_max=1.0, acc=2.0, jerk=10.0)
    scaled = scurve([0.0, 0.0], [scale, 0.3 * scale], v_max=scale, acc=2.0 * scale, jerk=10.0 * scale)
    assert scaled.duration == pytest.approx(base.duration, rel=1e-12)
    t = np.linspace(0.0, base.duration, 25)
    np.testing.assert_allclose(scaled.position(t) / scale, base.position(t), atol=1e-12)


def test_every_input_form_gives_the_same_plan_and_mismatches_are_rejected():
    reference = scurve(np.array([0.0, 1.0]), np.array([1.0, -1.0]), v_max=np.array([1.0, 1.0]), acc=2.0, jerk=10.0)
    for q0, qf, v_max in (([0, 1], [1, -1], 1), ([0.0, 1.0], [1.0, -1.0], [1.0, 1.0]), ((0.0, 1.0), (1, -1.0), 1.0)):
        traj = scurve(q0, qf, v_max=v_max, acc=2, jerk=np.float32(10.0))
        np.testing.assert_array_equal(traj.joint_coefficients, reference.joint_coefficients)
    with pytest.raises(InvalidArgumentError, match="q0 and qf"):
        scurve(0.0, [1.0, 2.0], v_max=1.0, acc=1.0, jerk=1.0)
    with pytest.raises(InvalidArgumentError, match="q0 and qf"):
        scurve([0.0, 0.0], 1.0, v_max=1.0, acc=1.0, jerk=1.0)
    caller = np.array([0.0, 1.0])
    traj = scurve(caller, [1.0, 2.0], v_max=1.0, acc=1.0, jerk=1.0)
    caller[0] = 5.0  # the plan keeps its own copy
    np.testing.assert_array_equal(traj.position(0.0), [0.0, 1.0])
    assert caller.flags.writeable


# ------------------------------------------------------------ through via points
def test_scurve_via_stops_on_every_point_within_the_limits():
    points = np.array([[0.0, 0.0], [1.0, 0.5], [0.2, 1.0], [0.2, -0.4]])
    v, a, j = np.array([1.0, 0.6]), 2.0, 8.0
    tr = scurve_via(points, v_max=v, acc=a, jerk=j)
    # each segment takes the minimum of its slowest joint, as one synchronised scurve does
    expected = [scurve_minimum_time(np.abs(points[k + 1] - points[k]), v, a, j).max() for k in range(3)]
    np.testing.assert_allclose(tr.durations, expected, rtol=1e-12)
    np.testing.assert_allclose(tr.via_times, np.concatenate([[0.0], np.cumsum(expected)]), rtol=1e-12)
    np.testing.assert_allclose(tr.position(tr.via_times), points, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(tr.via_times), 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.acceleration(tr.via_times), 0.0, atol=1e-9)
    t = np.linspace(0.0, tr.duration, 4001)
    assert np.all(np.abs(tr.velocity(t)) <= v * (1 + LIMIT_RTOL))
    assert np.all(np.abs(tr.acceleration(t)) <= a * (1 + LIMIT_RTOL))
    assert np.all(np.abs(tr.jerk(t)) <= j * (1 + LIMIT_RTOL))
    assert tr.via_error == 0.0


def test_scurve_via_takes_given_durations_and_names_a_segment_too_short():
    points = [[0.0], [1.0], [2.0]]
    tr = scurve_via(points, v_max=1.0, acc=2.0, jerk=8.0, durations=[3.0, 2.5])
    np.testing.assert_allclose(tr.via_times, [0.0, 3.0, 5.5])
    np.testing.assert_allclose(tr.position([3.0, 5.5])[:, 0], [1.0, 2.0], atol=1e-12)
    with pytest.raises(InfeasibleTrajectoryError, match=r"segment 1 \(point 1 to 2\)") as info:
        scurve_via(points, v_max=1.0, acc=2.0, jerk=8.0, durations=[3.0, 0.5])
    assert info.value.segment == 1 and info.value.bound == pytest.approx(1.75) and info.value.kind == "minimum"
