"""The per-joint evaluator against the merged one.

A trajectory whose joints have their own breakpoints is evaluated joint by
joint on those breakpoints; the merged form (every joint's pieces Taylor-shifted
onto the union of all breakpoints, ``merge_joint_pieces``) is the independent
reference: a plain shared-breakpoint Trajectory of the same curve. The two
agree to 1e-12 at random times, at the breakpoints themselves and beyond both
ends, for the planners' trajectories and for arbitrary per-joint pieces.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotraj_gym import validation
from robotraj_gym.planning import Trajectory, _inputs, lspb, lspb_via
from robotraj_gym.planning._pieces import evaluate_joint_pieces, joint_table, merge_joint_pieces, table_layout

EXAMPLES = settings.default.max_examples
TOL = 1e-12


def merged_reference(traj):
    """The same curve as a shared-breakpoint Trajectory, built by merging the joints' pieces."""
    breaks, coeffs = merge_joint_pieces(np.array(traj.joint_breakpoints), np.array(traj.joint_coefficients))
    return Trajectory(breaks, coeffs)


def probe_times(traj, rng, n_random=97):
    """Random times inside, every joint's breakpoints, their neighbours one ulp away, and times beyond both ends."""
    T = traj.duration
    breaks = np.unique(traj.joint_breakpoints)
    return np.concatenate(
        [
            rng.uniform(0.0, T, n_random),
            breaks,
            np.nextafter(breaks, np.inf),
            np.nextafter(breaks, -np.inf),
            [-1.0, -1e-12, T + 1e-12, T + 1.0, 10.0 * (T + 1.0)],
        ]
    )


def where_merging_moves_a_step(traj, t):
    """(N, n): True where joint j's acceleration may step at a different instant in the merged form.

    The merged form puts breakpoints closer than 1e-12 T onto one instant
    (merge_joint_pieces' tolerance), the earliest of them, and drops pieces
    shorter than that. So just before such a breakpoint, or on a piece that
    short, the merged acceleration may already be (or still be) the
    neighbouring piece's, shifted by less than a rounding: a step the
    merging moved, not an evaluator difference. Positions and velocities,
    continuous there, are compared everywhere.
    """
    b = traj.joint_breakpoints
    gap = 2e-12 * max(traj.duration, 1.0)
    ahead = b[None] - np.clip(t, 0.0, traj.duration)[:, None, None]  # outside, the end state is held
    before_one = ((ahead > 0) & (ahead <= gap)).any(axis=1)
    short = np.diff(b, axis=0) <= gap  # (m, n)
    on_short = (short[None] & (np.abs(ahead[:, :-1]) <= gap)).any(axis=1)
    return before_one | on_short


def assert_matches_merged(traj, t, *, ascending=False, smooth=1):
    """``smooth``: the highest derivative that is continuous (1 for LSPB); above it the moved steps are skipped."""
    ref = merged_reference(traj)
    skip_acc = where_merging_moves_a_step(traj, t)
    scale = 1.0 + np.abs(traj.joint_coefficients).max()
    for order in range(3):
        ours, theirs = traj.evaluate(t, order), ref.evaluate(t, order)
        assert ours.shape == theirs.shape == (t.size, traj.n_joints)
        diff = np.abs(ours - theirs)
        if order > smooth:
            diff[skip_acc] = 0.0
        assert diff.max() <= TOL * scale, (order, float(diff.max()))
    if ascending:
        s, r = traj.sample(0.005), ref.sample(0.005)
        np.testing.assert_array_equal(s.t, r.t)
        moved = where_merging_moves_a_step(traj, s.t)
        for order, (a, b) in enumerate(((s.q, r.q), (s.qd, r.qd), (s.qdd, r.qdd))):
            if order > smooth:
                a, b = np.where(moved, 0.0, a), np.where(moved, 0.0, b)
            np.testing.assert_allclose(a, b, rtol=0, atol=TOL * scale)


# ------------------------------------------------------------------ planners
joint_count = st.integers(1, 7)


@st.composite
def lspb_moves(draw):
    n = draw(joint_count)
    q0 = np.array(draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))
    qf = np.array(draw(st.lists(st.floats(-3, 3), min_size=n, max_size=n)))
    tf = draw(st.floats(0.05, 20.0))
    acc = np.array(draw(st.lists(st.floats(1.0, 4.0), min_size=n, max_size=n)))
    # acc between the minimum 4 |D| / tf^2 and 4x it: every joint its own blend time
    acc = np.maximum(acc * 4.0 * np.abs(qf - q0) / tf**2, 1e-3)
    return q0, qf, tf, acc


@settings(max_examples=3 * EXAMPLES)
@given(lspb_moves(), st.integers(0, 2**32 - 1))
def test_lspb_tf_acc_per_joint_evaluation_equals_the_merged_curve(move, seed):
    q0, qf, tf, acc = move
    traj = lspb(q0, qf, tf=tf, acc=acc)
    t = probe_times(traj, np.random.default_rng(seed))
    assert_matches_merged(traj, t)
    assert_matches_merged(traj, np.sort(t), ascending=True)


@settings(max_examples=2 * EXAMPLES)
@given(
    st.lists(st.floats(0.05, 3.0), min_size=2, max_size=7),
    st.lists(st.floats(0.05, 3.0), min_size=2, max_size=7),
    st.integers(0, 2**32 - 1),
)
def test_lspb_minimum_time_per_joint_evaluation_equals_the_merged_curve(dists, speeds, seed):
    n = min(len(dists), len(speeds))
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-1, 1, n)
    qf = q0 + np.array(dists[:n]) * rng.choice([-1.0, 1.0], n)
    traj = lspb(q0, qf, acc=rng.uniform(0.5, 5.0, n), v_max=np.array(speeds[:n]))
    assert_matches_merged(traj, probe_times(traj, rng), ascending=True)


@settings(max_examples=2 * EXAMPLES)
@given(st.integers(2, 6), st.integers(1, 7), st.booleans(), st.integers(0, 2**32 - 1))
def test_lspb_via_per_joint_evaluation_equals_the_merged_curve(p, n, pass_through, seed):
    rng = np.random.default_rng(seed)
    points = np.cumsum(rng.uniform(-1, 1, (p, n)), axis=0)
    traj = lspb_via(points, v_max=rng.uniform(0.5, 2.0, n), acc=rng.uniform(2.0, 10.0, n), pass_through=pass_through)
    t = probe_times(traj, rng)
    assert_matches_merged(traj, t)
    assert_matches_merged(traj, np.sort(t), ascending=True)


# ---------------------------------------------------- arbitrary joint pieces
@st.composite
def joint_pieces(draw):
    """Per-joint breakpoints (m+1, n) with zero-width pieces and shared instants, and any coefficients."""
    m, k, n = draw(st.integers(1, 6)), draw(st.integers(1, 6)), draw(st.integers(1, 5))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    widths = rng.uniform(0.0, 1.0, (m, n))
    widths[rng.random((m, n)) < 0.2] = 0.0  # zero-width pieces
    breaks = np.vstack([np.zeros((1, n)), np.cumsum(widths, axis=0)])
    end = max(float(breaks[-1].max()), 0.5)
    breaks *= end / np.where(breaks[-1] > 0, breaks[-1], 1.0)  # every joint ends at the same time
    breaks[-1] = end
    if n > 1 and m > 1 and draw(st.booleans()):
        breaks[1:-1, 1] = breaks[1:-1, 0]  # two joints share their breakpoints
    np.maximum.accumulate(breaks, axis=0, out=breaks)
    return Trajectory(breaks, rng.normal(size=(m, k, n))), rng


@settings(max_examples=2 * EXAMPLES)
@given(joint_pieces())
def test_arbitrary_joint_pieces_evaluate_like_their_merged_curve(case):
    traj, rng = case
    t = probe_times(traj, rng)
    assert_matches_merged(traj, t, smooth=-1)  # random pieces jump even in position
    assert_matches_merged(traj, np.sort(t), ascending=True, smooth=-1)
    inside = np.sort(t[(t >= 0.0) & (t <= traj.duration)])  # outside, a derivative holds its end value
    for order in range(4):  # jerk too, through the derivative trajectory
        np.testing.assert_allclose(
            np.where(where_merging_moves_a_step(traj, inside), 0.0, traj.derivative(order).position(inside)),
            np.where(where_merging_moves_a_step(traj, inside), 0.0, merged_reference(traj).evaluate(inside, order)),
            rtol=0,
            atol=TOL * (1.0 + np.abs(traj.joint_coefficients).max()) * 10**order,
        )


# ------------------------------------------------------------ the type's API
def example_7_1_like():
    return lspb([10.0, 25.0, -3.0], [90.0, 60.0, -3.0], tf=1.5, acc=200.0)


def test_distinct_blend_times_keep_per_joint_breakpoints_and_merge_on_request():
    traj = example_7_1_like()
    jb = traj.joint_breakpoints
    assert jb.shape == (4, 3) and not jb.flags.writeable
    np.testing.assert_allclose(jb[1], traj.tb, rtol=0, atol=0)
    np.testing.assert_array_equal(jb[:, 2], [0.0, 0.0, 1.5, 1.5])  # the still joint
    assert traj.joint_coefficients.shape == (3, 3, 3)
    # the union: 0, two blend ends, two blend starts, tf (the still joint's 0 and tf coincide)
    assert traj.n_pieces == 5 and traj.breakpoints.shape == (6,)
    np.testing.assert_allclose(traj.breakpoints, np.unique(jb))


def test_equal_blend_times_share_one_set_of_breakpoints():
    traj = lspb([0.0, 1.0], [1.0, 2.0], tf=2.0, acc=3.0)
    assert traj.n_pieces == 3
    assert (traj.joint_breakpoints == traj.breakpoints[:, None]).all()


def test_the_constructor_takes_per_joint_breakpoints_and_checks_them():
    breaks = np.array([[0.0, 0.0], [0.5, 0.2], [1.0, 1.0]])
    coeffs = np.random.default_rng(0).normal(size=(2, 3, 2))
    traj = Trajectory(breaks, coeffs)
    assert traj.duration == 1.0 and traj.n_pieces == 3
    with pytest.raises(ValueError, match="end at the same time"):
        Trajectory([[0.0, 0.0], [0.5, 0.2], [1.0, 0.9]], coeffs)
    with pytest.raises(ValueError, match="non-decreasing"):
        Trajectory([[0.0, 0.0], [0.5, 1.2], [1.0, 1.0]], coeffs)
    with pytest.raises(ValueError, match="start at 0"):
        Trajectory([[0.0, 0.1], [0.5, 0.2], [1.0, 1.0]], coeffs)
    with pytest.raises(ValueError, match="one column per joint"):
        Trajectory(np.tile([[0.0], [0.5], [1.0]], (1, 3)), coeffs)


def test_chaining_derivatives_pickling_and_ppoly_keep_the_per_joint_curve():
    import pickle

    a = example_7_1_like()
    b = lspb([90.0, 60.0, -3.0], [0.0, 20.0, 5.0], tf=2.0, acc=300.0)
    chain = a.then(b)
    assert chain.joint_breakpoints.shape == (7, 3) and chain.duration == pytest.approx(3.5)
    t = np.linspace(-0.1, 3.6, 200)
    later = t >= 1.5
    np.testing.assert_allclose(chain.position(t[~later]), a.position(t[~later]), atol=1e-12)
    np.testing.assert_allclose(chain.position(t[later]), b.position(t[later] - 1.5), atol=1e-9)
    np.testing.assert_allclose(a.derivative().position(t[:50] + 0.1), a.velocity(t[:50] + 0.1), atol=1e-12)
    back = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(back.joint_breakpoints, a.joint_breakpoints)
    np.testing.assert_array_equal(back.sample().q, a.sample().q)
    inside = np.linspace(0.0, 1.5, 77)
    np.testing.assert_allclose(a.to_ppoly()(inside), a.position(inside), atol=1e-12)


# ------------------------------------------------- tables the planners make
def table_from_coefficients(traj, orders=(0, 1, 2)):
    """The evaluation table derived from the trajectory's own pieces, as a plain Trajectory's first evaluation makes it."""
    return joint_table(np.asarray(traj.joint_breakpoints), np.asarray(traj.joint_coefficients), orders)


@settings(max_examples=2 * EXAMPLES)
@given(lspb_moves(), st.integers(2, 5), st.integers(0, 2**32 - 1))
def test_the_tables_lspb_and_lspb_via_make_with_their_pieces_evaluate_like_the_derived_ones(move, p, seed):
    """lspb and lspb_via compute the evaluation table together with their pieces (one matrix
    product, no derivation at the first sample); it must evaluate exactly like the table the
    evaluator derives from the coefficients, sorted or not, and hold the same coefficient rows."""
    q0, qf, tf, acc = move
    rng = np.random.default_rng(seed)
    n = q0.size
    points = rng.uniform(-2.0, 2.0, (p, n))
    plans = [lspb(q0, qf, tf=tf, acc=acc), lspb_via(points, durations=rng.uniform(0.5, 2.0, p - 1), acc=400.0)]
    for traj in plans:
        made = traj._tables.get((0, 1, 2))
        if made is None:  # shared breakpoints: the shared evaluator needs no table
            assert traj.joint_breakpoints.shape[1] == 1 or np.ptp(traj.joint_breakpoints, axis=1).max() == 0.0
            continue
        derived = table_from_coefficients(traj)
        np.testing.assert_array_equal(made.slots_by_piece, derived.slots_by_piece)
        np.testing.assert_array_equal(made.starts, derived.starts)
        assert made.rows == derived.rows and made.n == derived.n
        sorted_times = traj.sample_times(0.005)
        shuffled = rng.permutation(probe_times(traj, rng).clip(0.0, traj.duration))
        for t, ascending in ((sorted_times, True), (shuffled, False), (shuffled[:5], False)):
            for ours, theirs in zip(
                evaluate_joint_pieces(made, t, ascending=ascending),
                evaluate_joint_pieces(derived, t, ascending=ascending),
                strict=True,
            ):
                np.testing.assert_array_equal(ours, theirs)


def test_table_layout_shares_rows_between_derivatives():
    """Position and velocity read the same c_1 row, velocity and acceleration the same 2 c_2 row."""
    op, rows = table_layout(3, (0, 1, 2))
    assert rows == ((1, 2, 3), (2, 4), (4,))
    np.testing.assert_array_equal(op, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 2]])
    op, rows = table_layout(6, (0, 1, 2, 3))
    c = np.arange(1.0, 7.0)  # c_0 .. c_5
    values = op @ c
    for order, mine in enumerate(rows):
        expected = [math.perm(j + order, order) * c[j + order] for j in range(6 - order)]
        np.testing.assert_array_equal(values[np.array(mine) - 1], expected)
    op, rows = table_layout(2, (0, 3))  # past the degree: one slot of zero
    assert len(rows[1]) == 1 and not op[rows[1][0] - 1].any()


# ------------------------------------------------- the planners' input fast paths
specials = st.sampled_from([0.0, -0.0, -1.0, 1e-310, 1e200, -1e200, 1e300, np.inf, -np.inf, np.nan])
entries = st.one_of(st.floats(-5.0, 5.0), st.floats(allow_nan=True, allow_infinity=True), specials)


def outcome(check, *args):
    """What a check returns (the very object when it passes an array through) or raises (type, argument, message)."""
    try:
        return ("ok", check(*args))
    except ValueError as exc:
        return ("error", type(exc), getattr(exc, "argument", None), str(exc))


def same_outcome(ours, theirs, *inputs):
    """The same exception (type, argument, message), or equal values that are the caller's own
    objects on both sides or on neither (a fast path passes what it accepts through unchanged)."""
    assert ours[0] == theirs[0], (ours, theirs)
    if ours[0] == "error":
        assert ours[1:] == theirs[1:]
        return
    got, expected = ours[1], theirs[1]
    if not isinstance(expected, tuple):
        got, expected = (got,), (expected,)
    for mine, reference, given_value in zip(got, expected, inputs, strict=True):
        assert type(mine) is type(reference)
        np.testing.assert_array_equal(mine, reference)
        assert (mine is given_value) == (reference is given_value)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the reference adds inf and -inf
@given(st.integers(1, 8).flatmap(lambda n: st.tuples(*[st.lists(entries, min_size=n, max_size=n)] * 2)))
def test_endpoint_fast_path_accepts_and_rejects_like_validation(pair):
    q0, qf = np.array(pair[0]), np.array(pair[1])
    ours, theirs = outcome(_inputs.endpoint_vectors, q0, qf), outcome(validation.endpoints, q0, qf)
    same_outcome(ours, theirs, q0, qf)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # the reference adds inf and -inf
@given(st.integers(1, 8).flatmap(lambda n: st.lists(entries, min_size=n, max_size=n)))
def test_magnitude_and_boundary_fast_paths_accept_and_reject_like_validation(values):
    arr = np.array(values)
    n = arr.size
    same_outcome(outcome(_inputs.magnitudes, "acc", arr, n), outcome(validation.positive_per_joint, "acc", arr, n), arr)
    same_outcome(
        outcome(_inputs.boundary_values, "v0", arr, n), outcome(validation.scalar_or_per_joint, "v0", arr, n), arr
    )
    for scalar in values[:2]:
        same_outcome(
            outcome(_inputs.boundary_values, "v0", scalar, n),
            outcome(validation.scalar_or_per_joint, "v0", scalar, n),
            scalar,
        )


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 0.0, -2.0])
@pytest.mark.parametrize("where", [0, 3, 6])
def test_a_bad_entry_anywhere_in_a_small_limit_vector_is_reported_with_its_index(bad, where):
    """Python's min() skips a NaN that is not first, so the fast path must not trust it alone."""
    acc = np.full(7, 2.0)
    acc[where] = bad
    with pytest.raises(ValueError, match=rf"acc\[{where}\]") as info:
        lspb(np.zeros(7), np.ones(7), tf=2.0, acc=acc)
    assert info.value.argument == "acc"
    points = np.zeros((3, 7))
    points[1, where] = bad if not bad or not np.isfinite(bad) else 1.0
    if not np.isfinite(points).all():
        with pytest.raises(ValueError, match="points"):
            lspb_via(points, durations=[1.0, 1.0], acc=10.0)
    durations = np.array([1.0, 1.0, 1.0])
    durations[min(where, 2)] = bad
    with pytest.raises(ValueError, match="durations"):
        lspb_via(np.zeros((4, 2)), durations=durations, acc=10.0)


def test_quintic_ordinary_range_test_agrees_with_the_sums_of_squares_it_replaced():
    """The rise must be at least sqrt(n) 1e-150 and at most 1e150 in Euclidean norm (max|x| <= |x| <= sqrt(n) max|x|)."""
    from robotraj_gym.planning.polynomial import _ordinary

    for D, ordinary in (
        (np.full(4, 1e149), True),
        (np.full(4, 1e150), False),  # |D| = 2e150
        (np.full(4, 1.01e-150), True),  # the bound is |D| = sqrt(4) 1e-150
        (np.full(4, 0.99e-150), False),
        (np.zeros(4), False),
    ):
        assert (_ordinary(1.0, D, (0.0,)) is not None) is ordinary, D
    # an all-zero boundary vector becomes the float 0.0, a tiny one stays an array
    values = _ordinary(1.0, np.ones(3), (np.zeros(3), np.full(3, 1e-300)))
    assert values is not None and values[0] == 0.0 and type(values[0]) is float and isinstance(values[1], np.ndarray)
