"""The typed planner results: one Trajectory subclass per planner with read-only typed facts,
the fast and the validated constructors, scipy PPoly in and out, and derivatives.

Fact values are checked against numbers from outside the planners: the
chapter's Example 7.1, docs/reference.md's worked via-point example, and
plain formulas; derivatives and conversions against scipy's PPoly.
"""

import copy
import inspect
import pickle
import typing

import numpy as np
import numpy.typing as npt
import pytest
from scipy.interpolate import BPoly, PPoly

import robotraj_gym.planning as planning
from robotraj_gym.planning import (
    HermiteTrajectory,
    LSPBTrajectory,
    LSPBViaTrajectory,
    PolynomialTrajectory,
    QuinticViaTrajectory,
    Trajectory,
    ViaTrajectory,
    cartesian_line,
    compare_joint_cartesian,
    cubic,
    cubic_via,
    heuristic_velocities,
    lspb,
    lspb_via,
    quintic,
    quintic_via,
)
from robotraj_gym.robots import Planar2R

RESULT_CLASSES = (
    PolynomialTrajectory,
    LSPBTrajectory,
    ViaTrajectory,
    QuinticViaTrajectory,
    LSPBViaTrajectory,
    HermiteTrajectory,
)
CONTRACT = {"points": [[10], [35], [25], [10]], "durations": [2, 1, 3], "acc": 50}
VIA_POINTS = np.array([[0.0, 1.0], [2.0, -1.0], [1.0, 0.5], [3.0, 0.0]])
VIA_TIMES = np.array([0.0, 1.0, 2.5, 4.0])


def example_7_1():
    return lspb([10, 25], [90, 60], tf=1.5, acc=200)


def contract_plan():
    return lspb_via(CONTRACT["points"], durations=CONTRACT["durations"], acc=CONTRACT["acc"])


def cartesian_plan():
    return cartesian_line(Planar2R(), (1.2, 0.3), (0.5, 1.1), tf=2.0, acc=3.0)


# --------------------------------------------------------------- which class
PLANS = {
    "cubic": (lambda: cubic([0.0, 1.0], [2.0, -1.0], 2.0), PolynomialTrajectory),
    "quintic": (lambda: quintic(0.0, 1.0, 3.0), PolynomialTrajectory),
    "lspb tf+acc": (example_7_1, LSPBTrajectory),
    "lspb tf+v_max": (lambda: lspb([0.0, 1.0], [3.0, -1.0], tf=2.0, v_max=[2.0, 1.5]), LSPBTrajectory),
    "lspb acc+v_max": (lambda: lspb(np.zeros(3), [1.0, 2.0, 3.0], acc=2.0, v_max=1.5), LSPBTrajectory),
    "lspb standstill": (lambda: lspb([1.0, 2.0], [1.0, 2.0], acc=1.0, v_max=1.0), LSPBTrajectory),
    "cubic_via": (lambda: cubic_via(VIA_POINTS, VIA_TIMES), ViaTrajectory),
    "quintic_via": (lambda: quintic_via(VIA_POINTS, VIA_TIMES), QuinticViaTrajectory),
    "lspb_via": (contract_plan, LSPBViaTrajectory),
    "lspb_via v_max pass_through": (
        lambda: lspb_via(VIA_POINTS, v_max=2.0, acc=8.0, pass_through=True),
        LSPBViaTrajectory,
    ),
    "cartesian_line joints": (lambda: cartesian_plan().trajectory, HermiteTrajectory),
    "cartesian_line path": (lambda: cartesian_plan().path, LSPBTrajectory),
    "joint-space comparison": (
        lambda: compare_joint_cartesian(Planar2R(), (1.2, 0.3), (0.5, 1.1), tf=2.0, acc=3.0).joint.trajectory,
        LSPBTrajectory,
    ),
}


@pytest.mark.parametrize("name", PLANS)
def test_each_planner_returns_its_subclass_with_all_its_facts_typed_and_read_only(name):
    make, cls = PLANS[name]
    traj = make()
    assert type(traj) is cls and isinstance(traj, Trajectory)
    assert tuple(traj.facts) == cls._FACTS
    for fact, value in traj.facts.items():
        prop = inspect.getattr_static(cls, fact)
        assert isinstance(prop, property) and prop.fset is None and prop.__doc__, fact
        assert getattr(traj, fact) is value
        declared = typing.get_type_hints(prop.fget)["return"]
        if declared in (float, str):
            assert type(value) is declared, fact
        else:
            assert declared == npt.NDArray[np.float64], fact
            assert type(value) is np.ndarray and value.dtype == np.float64 and not value.flags.writeable, fact
        with pytest.raises(AttributeError):
            setattr(traj, fact, value)


def test_every_result_class_is_exported():
    for cls in RESULT_CLASSES:
        assert cls.__name__ in planning.__all__ and getattr(planning, cls.__name__) is cls


# ------------------------------------------------------------------- values
def test_lspb_facts_of_example_7_1():
    traj = example_7_1()
    tb = np.array([traj.tb[0], traj.tb[1]])
    np.testing.assert_allclose(tb, [0.347, 0.128], atol=5e-4)  # the chapter's numbers
    np.testing.assert_allclose(traj.v_max, 200.0 * tb, rtol=1e-12)  # eq. 7.3
    np.testing.assert_array_equal(traj.acc, [200.0, 200.0])
    assert type(traj.tf) is float and traj.tf == 1.5
    assert traj.blend_intervals.shape == (2, 2, 2)
    np.testing.assert_allclose(traj.blend_intervals[0], [[0.0, 0.0], tb], atol=1e-15)
    np.testing.assert_allclose(traj.blend_intervals[1], [1.5 - tb, [1.5, 1.5]], rtol=1e-15)


def test_lspb_facts_are_signed_like_the_motion():
    traj = lspb([90.0, 0.0], [10.0, 0.0], tf=1.5, acc=200.0)
    assert traj.acc[0] == -200.0 and traj.v_max[0] < 0
    assert traj.tb[1] == traj.v_max[1] == traj.acc[1] == 0.0  # the joint that does not move


def test_lspb_via_facts_of_the_worked_example():
    traj = contract_plan()  # docs/reference.md, LSPB through via points, "Worked example"
    np.testing.assert_allclose(traj.tb[:, 0], [0.268, 0.468, 0.098, 0.102], atol=5e-4)
    np.testing.assert_allclose(traj.v[:, 0], [13.397, -10.0, -5.086], atol=5e-4)
    np.testing.assert_allclose(traj.t_linear[:, 0], [1.498, 0.717, 2.849], atol=5e-4)
    np.testing.assert_array_equal(traj.acc[:, 0], [50.0, -50.0, 50.0, 50.0])
    np.testing.assert_array_equal(traj.durations, [2.0, 1.0, 3.0])
    np.testing.assert_array_equal(traj.via_times, [0.0, 2.0, 3.0, 6.0])
    assert type(traj.via_error) is float
    assert traj.via_error == pytest.approx(50 * traj.tb[1, 0] ** 2 / 8, rel=1e-12)  # (V13)
    assert traj.via_error == pytest.approx(1.369, abs=5e-4)
    np.testing.assert_array_equal(traj.points, CONTRACT["points"])
    np.testing.assert_array_equal(traj.point_times, traj.via_times)
    assert traj.blend_intervals.shape == (4, 2, 1)
    np.testing.assert_allclose(traj.blend_intervals[:, 1, 0] - traj.blend_intervals[:, 0, 0], traj.tb[:, 0])


def test_via_facts_are_the_times_and_the_rule_velocities():
    cub = cubic_via(VIA_POINTS, VIA_TIMES)
    np.testing.assert_array_equal(cub.via_times, VIA_TIMES)
    np.testing.assert_array_equal(cub.via_velocities, heuristic_velocities(VIA_POINTS, VIA_TIMES))
    np.testing.assert_allclose(cub.velocity(VIA_TIMES), cub.via_velocities, atol=1e-12)
    assert not hasattr(cub, "via_accelerations")  # a cubic's acceleration jumps at the points
    quin = quintic_via(VIA_POINTS, VIA_TIMES, accelerations="continuous")
    assert isinstance(quin, ViaTrajectory)
    np.testing.assert_allclose(quin.acceleration(VIA_TIMES), quin.via_accelerations, atol=1e-9)
    np.testing.assert_array_equal(quintic_via(VIA_POINTS, VIA_TIMES).via_accelerations, np.zeros((4, 2)))


def test_polynomial_and_hermite_tf_is_the_duration():
    poly = quintic(0.0, 1.0, 3)
    assert type(poly.tf) is float and poly.tf == poly.duration == 3.0
    joints = cartesian_plan().trajectory
    assert type(joints.tf) is float and joints.tf == joints.duration == 2.0
    assert joints.space == "cartesian"


def test_the_input_arrays_are_not_frozen_or_aliased():
    times = VIA_TIMES.copy()
    traj = cubic_via(VIA_POINTS, times)
    times[1] = 0.5  # still the caller's to change
    assert traj.via_times[1] == 1.0


# ------------------------------------------------- attribute lookup, methods
def test_no_class_answers_unknown_attributes_and_typos_name_the_attribute():
    for cls in (Trajectory, *RESULT_CLASSES):
        assert not any("__getattr__" in vars(klass) for klass in cls.__mro__), cls
    with pytest.raises(AttributeError, match="'LSPBTrajectory' object has no attribute 'tbb'"):
        example_7_1().tbb  # noqa: B018
    with pytest.raises(AttributeError, match="via_eror"):
        contract_plan().via_eror  # noqa: B018
    with pytest.raises(AttributeError, match="tb"):
        cubic(0.0, 1.0, 1.0).tb  # noqa: B018  (another planner's fact)


def test_then_returns_a_plain_trajectory():
    a = example_7_1()
    ab = a.then(lspb([90, 60], [10, 25], tf=1.5, acc=200))
    assert type(ab) is Trajectory and dict(ab.facts) == {}
    assert not hasattr(ab, "tb")
    np.testing.assert_allclose(
        ab.position([0.5, 2.0]), [a.position(0.5), lspb([90, 60], [10, 25], tf=1.5, acc=200).position(0.5)]
    )


def test_pickle_and_copy_keep_the_class_and_the_facts():
    for make in (example_7_1, contract_plan, lambda: quintic_via(VIA_POINTS, VIA_TIMES)):
        traj = make()
        for back in (pickle.loads(pickle.dumps(traj)), copy.deepcopy(traj), copy.copy(traj)):
            assert type(back) is type(traj)
            np.testing.assert_array_equal(back.sample().q, traj.sample().q)
            for name, value in traj.facts.items():
                np.testing.assert_array_equal(getattr(back, name), value)
                if isinstance(value, np.ndarray):
                    assert not getattr(back, name).flags.writeable


def test_repr_names_the_class():
    assert repr(example_7_1()).startswith("LSPBTrajectory(duration=1.5, n_joints=2")
    assert repr(Trajectory([0.0, 1.0], np.zeros((1, 2, 1)))).startswith("Trajectory(")


# -------------------------------------------------------------- constructors
def random_parts(rng, m=4, k=4, n=3):
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 1.0, m))])
    return breaks, rng.normal(size=(m, k, n))


def assert_same_trajectory(a, b):
    assert type(a) is type(b)
    np.testing.assert_array_equal(a.breakpoints, b.breakpoints)
    np.testing.assert_array_equal(a.coefficients, b.coefficients)
    t = np.linspace(-0.5, a.duration + 0.5, 77)
    for order in range(4):
        np.testing.assert_array_equal(a.evaluate(t, order), b.evaluate(t, order))
    assert a.facts.keys() == b.facts.keys()
    for name, value in a.facts.items():
        np.testing.assert_array_equal(value, b.facts[name])


def test_construct_fast_equals_the_validated_constructor_but_takes_the_arrays_as_they_are():
    breaks, coeffs = random_parts(np.random.default_rng(3))
    checked = Trajectory(breaks, coeffs)
    fast = Trajectory.construct_fast(breaks, coeffs)
    assert_same_trajectory(fast, checked)
    assert checked.coefficients is not coeffs  # the constructor copies
    assert fast.breakpoints is breaks and fast.coefficients is coeffs  # construct_fast does not...
    assert not coeffs.flags.writeable  # ...and freezes what it was given


@pytest.mark.parametrize(
    "name", ["lspb tf+acc", "lspb_via", "cubic_via", "quintic_via", "cubic", "cartesian_line joints"]
)
def test_each_subclass_constructor_rebuilds_the_planners_result(name):
    planned = PLANS[name][0]()
    cls = type(planned)
    facts = {key: np.array(value) if isinstance(value, np.ndarray) else value for key, value in planned.facts.items()}
    breaks, coeffs = native_parts(planned)
    rebuilt = cls(breaks.tolist(), coeffs.tolist(), **facts)
    assert_same_trajectory(rebuilt, planned)
    fast = cls.construct_fast(breaks.copy(), coeffs.copy(), **facts)
    assert_same_trajectory(fast, planned)
    # the merged form is the same curve up to the rounding of its Taylor shifts
    merged = cls(planned.breakpoints, planned.coefficients, **facts)
    t = np.linspace(-0.5, planned.duration + 0.5, 77)
    for order in range(3):
        np.testing.assert_allclose(merged.evaluate(t, order), planned.evaluate(t, order), rtol=1e-12, atol=1e-12)


def native_parts(traj):
    """The breakpoints and coefficients a trajectory was built from: per joint unless all joints share them."""
    per_joint = traj.joint_breakpoints
    if (per_joint == per_joint[:, :1]).all():
        return traj.breakpoints, traj.coefficients
    return per_joint, traj.joint_coefficients


def test_subclass_constructors_check_their_facts():
    traj = example_7_1()
    facts = dict(traj.facts)
    with pytest.raises(ValueError, match="tb"):
        LSPBTrajectory(traj.breakpoints, traj.coefficients, **{**facts, "tb": [np.nan, 0.1]})
    with pytest.raises(ValueError, match="tf"):
        LSPBTrajectory(traj.breakpoints, traj.coefficients, **{**facts, "tf": float("inf")})
    with pytest.raises(TypeError):
        LSPBTrajectory(traj.breakpoints, traj.coefficients)  # the facts are required
    with pytest.raises(ValueError, match="start at 0"):
        LSPBTrajectory([1.0, 2.0], np.zeros((1, 3, 2)), **facts)


def test_construct_fast_names_missing_and_unknown_facts():
    breaks, coeffs = np.array([0.0, 1.0]), np.zeros((1, 3, 1))
    with pytest.raises(TypeError, match=r"missing: v_max, acc, tf, blend_intervals"):
        LSPBTrajectory.construct_fast(breaks, coeffs, tb=np.zeros(1))
    with pytest.raises(TypeError, match=r"unknown: tb"):
        Trajectory.construct_fast(breaks, coeffs, tb=np.zeros(1))
    with pytest.raises(TypeError, match=r"missing: tf.*unknown: duration"):
        PolynomialTrajectory.construct_fast(breaks, coeffs, duration=1.0)


# ---------------------------------------------------------------- scipy PPoly
def test_from_ppoly_matches_scipy_values_and_derivatives():
    rng = np.random.default_rng(11)
    x = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, 6))])
    ppoly = PPoly(rng.normal(size=(5, 6, 3)), x)
    traj = Trajectory.from_ppoly(ppoly)
    assert type(traj) is Trajectory and traj.n_joints == 3 and traj.degree == 4 and traj.n_pieces == 6
    t = rng.uniform(0.0, x[-1], 300)
    for order in range(5):
        np.testing.assert_allclose(traj.evaluate(t, order), ppoly(t, nu=order), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(Trajectory.from_ppoly(traj.to_ppoly()).coefficients, traj.coefficients, rtol=0, atol=0)


def test_from_ppoly_of_scalar_values_is_one_joint_and_bad_input_is_refused():
    pp = PPoly(np.array([[1.0, 2.0], [0.0, 1.0], [3.0, 4.0]]), [0.0, 1.0, 2.0])
    traj = Trajectory.from_ppoly(pp)
    assert traj.n_joints == 1
    np.testing.assert_allclose(traj.position([0.25, 1.5])[:, 0], pp([0.25, 1.5]), rtol=1e-14)
    with pytest.raises(ValueError, match="start at 0"):
        Trajectory.from_ppoly(PPoly(np.ones((2, 1)), [1.0, 2.0]))
    with pytest.raises(ValueError, match="1-D values"):
        Trajectory.from_ppoly(PPoly(np.ones((2, 1, 2, 2)), [0.0, 1.0]))
    with pytest.raises(ValueError, match="complex"):
        Trajectory.from_ppoly(PPoly(np.ones((2, 1)) * 1j, [0.0, 1.0]))
    with pytest.raises(TypeError, match="BPoly"):
        Trajectory.from_ppoly(BPoly(np.ones((2, 1)), [0.0, 1.0]))


# ---------------------------------------------------------------- derivatives
@pytest.mark.parametrize("n", [0, 1, 2, 3, 6])
def test_derivative_matches_scipy(n):
    rng = np.random.default_rng(n)
    breaks, coeffs = random_parts(rng, m=5, k=6, n=2)
    traj = Trajectory(breaks, coeffs)
    d = traj.derivative(n)
    assert type(d) is Trajectory and d.degree == max(traj.degree - n, 0)
    ref = traj.to_ppoly().derivative(n)
    np.testing.assert_allclose(Trajectory.from_ppoly(ref).coefficients, d.coefficients, rtol=1e-13, atol=1e-12)
    t = np.sort(rng.uniform(0.0, traj.duration, 200))
    np.testing.assert_allclose(d.position(t), ref(t), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("name", ["lspb tf+acc", "lspb_via", "quintic_via", "cartesian_line joints"])
def test_derivative_is_the_planners_own_velocity_and_acceleration_inside_the_move(name):
    traj = PLANS[name][0]()
    t = np.linspace(0.0, traj.duration, 333)
    velocity = traj.derivative()
    np.testing.assert_allclose(velocity.position(t), traj.velocity(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(velocity.velocity(t), traj.acceleration(t), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(traj.derivative(2).position(t), traj.acceleration(t), rtol=1e-12, atol=1e-9)


def test_derivative_holds_its_end_value_outside_the_move():
    traj = cubic(0.0, 1.0, 2.0, vf=0.5)  # ends moving
    d = traj.derivative()
    assert d.position(3.0)[0] == pytest.approx(0.5) and traj.velocity(3.0)[0] == 0.0


@pytest.mark.parametrize("bad", [-1, 1.5, True, "1"])
def test_derivative_order_must_be_a_non_negative_integer(bad):
    with pytest.raises(ValueError, match="non-negative integer"):
        cubic(0.0, 1.0, 1.0).derivative(bad)


# ------------------------------------------------------------------ modules
def test_planning_via_keeps_the_names_of_both_via_modules():
    from robotraj_gym.planning import via, via_lspb, via_polynomial

    assert via.lspb_via is via_lspb.lspb_via is planning.lspb_via
    for name in ("cubic_via", "quintic_via", "heuristic_velocities", "spline_velocities"):
        assert getattr(via, name) is getattr(via_polynomial, name) is getattr(planning, name)
    assert set(via.__all__) == set(via_lspb.__all__) | set(via_polynomial.__all__)
