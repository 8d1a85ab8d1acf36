"""Extreme magnitudes and wrong types at every planner entry point.

A planner either returns finite values that are right (endpoints met, the
rest-to-rest polynomials' symmetry) or raises a ``ValueError`` naming the
argument with the nearest value that works; None, bools and strings are a
``TypeError`` (that is also a ``ValueError`` subclass, the argument errors'
own class, so older handlers keep working).
"""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robotraj_gym.planning import (
    InfeasibleTrajectoryError,
    cartesian_line,
    cubic,
    cubic_via,
    lspb,
    lspb_via,
    quintic,
    quintic_via,
)
from robotraj_gym.robots import Planar2R, WorkspaceError
from robotraj_gym.validation import ArgumentTypeError, InvalidArgumentError

PLANNERS = {"cubic": cubic, "quintic": quintic}


def _check_rest_to_rest(traj, q0: float, qf: float) -> None:
    """Finite samples; the ends; the midpoint of a rest-to-rest cubic or quintic is halfway."""
    tf = traj.duration
    t = np.array([0.0, 0.25 * tf, 0.5 * tf, tf])
    for values in (traj.position(t), traj.velocity(t), traj.acceleration(t)):
        assert np.isfinite(values).all()
    q = traj.position(t)[:, 0]
    size = abs(qf - q0) + abs(q0)
    assert abs(q[0] - q0) <= 1e-12 * size
    assert abs(q[-1] - qf) <= 1e-9 * size
    assert abs(q[2] - 0.5 * (q0 + qf)) <= 1e-9 * size
    # the peak speed of the two rest-to-rest profiles: 1.5 and 1.875 times the mean speed
    peak = {3: 1.5, 5: 1.875}[traj.degree] * (qf - q0) / tf
    assert traj.velocity(0.5 * tf)[0] == pytest.approx(peak, rel=1e-9, abs=1e-300)


# --------------------------------------------------- the four cases
@pytest.mark.parametrize(
    "name, tf, side",
    [
        ("quintic", 1e-70, "minimum"),
        ("cubic", 1e-110, "minimum"),
        ("quintic", 1e62, "maximum"),
        ("cubic", 1e-163, "minimum"),
    ],
)
def test_durations_beyond_double_precision_name_tf_and_the_nearest_that_works(name, tf, side):
    planner = PLANNERS[name]
    with pytest.raises(InvalidArgumentError) as info:
        planner(0.0, 1.0, tf)
    err = info.value
    assert err.argument == "tf" and str(err).startswith("tf ")
    assert err.asked == tf and err.nearest_feasible == err.bound
    assert (err.bound > tf) if side == "minimum" else (err.bound < tf)
    _check_rest_to_rest(planner(0.0, 1.0, err.bound), 0.0, 1.0)  # the nearest value really works
    # and a little further out fails again: the bound is tight to 1e-6
    with pytest.raises(InvalidArgumentError):
        planner(0.0, 1.0, err.bound * (1 - 1e-6 if side == "minimum" else 1 + 1e-6))


@settings(max_examples=300, deadline=None)
@given(
    name=st.sampled_from(sorted(PLANNERS)),
    log_tf=st.floats(-320, 305),
    log_rise=st.floats(-300, 300),
    sign=st.sampled_from([-1.0, 1.0]),
    q0=st.floats(-10.0, 10.0),
)
def test_any_duration_and_rise_gives_right_values_or_names_tf(name, log_tf, log_rise, sign, q0):
    tf, qf = 10.0**log_tf, q0 + sign * 10.0**log_rise
    if tf == 0.0:
        return
    try:
        traj = PLANNERS[name](q0, qf, tf)
    except InvalidArgumentError as err:
        assert err.argument == "tf" and err.nearest_feasible is not None
        _check_rest_to_rest(PLANNERS[name](q0, qf, err.nearest_feasible), q0, qf)
        return
    _check_rest_to_rest(traj, q0, qf)


def test_a_rise_double_precision_cannot_hold_names_it():
    for call in (lambda: cubic(-1e308, 1e308, 1.0), lambda: lspb([0.0, -1e308], [1.0, 1e308], tf=1.0, acc=1e308)):
        with pytest.raises(InvalidArgumentError, match=r"qf - q0 must be finite.*qf\[\d\] - q0\[\d\] = ") as info:
            call()
        assert info.value.argument == "qf - q0" and info.value.asked == math.inf


def test_tiny_but_representable_moves_are_planned_exactly():
    # coefficients 3e-100 and -2: each finite and normal, though tf^3 underflows
    _check_rest_to_rest(cubic(0.0, 1e-300, 1e-100), 0.0, 1e-300)
    _check_rest_to_rest(quintic(0.0, 1.0, 2.5e58), 0.0, 1.0)


@pytest.mark.parametrize("planner, degree", [(cubic_via, 3), (quintic_via, 5)])
def test_via_segments_beyond_double_precision_name_the_segment(planner, degree):
    with pytest.raises(InvalidArgumentError) as info:
        planner([0.0, 1.0, 2.0], [0.0, 1e-110, 1.0])
    err = info.value
    assert err.argument == "times[1] - times[0]" and "segment 0" in str(err) and f"degree-{degree}" in str(err)
    assert err.bound > 1e-110
    fixed = planner([0.0, 1.0, 2.0], [0.0, 2 * err.bound, 1.0])
    assert np.isfinite(fixed.position(np.linspace(0.0, fixed.duration, 50))).all()


# ------------------------------------------------------------ wrong types
ROBOT = Planar2R()
CALLS = {  # planner: (function, arguments that make it plan, the arguments to spoil)
    "cubic": (cubic, {"q0": 0.0, "qf": 1.0, "tf": 1.0}, ("q0", "qf", "tf", "v0", "vf")),
    "quintic": (quintic, {"q0": 0.0, "qf": 1.0, "tf": 1.0}, ("q0", "qf", "tf", "v0", "vf", "a0", "af")),
    "cubic_via": (
        cubic_via,
        {"points": [0.0, 1.0, 2.0], "times": [0.0, 1.0, 2.0]},
        ("points", "times", "velocities", "v0", "vf"),
    ),
    "quintic_via": (
        quintic_via,
        {"points": [0.0, 1.0, 2.0], "times": [0.0, 1.0, 2.0]},
        ("points", "times", "velocities", "accelerations", "v0", "vf"),
    ),
    "lspb": (lspb, {"q0": 0.0, "qf": 1.0, "tf": 2.0, "acc": 2.0}, ("q0", "qf", "tf", "acc")),
    "lspb-v_max": (lspb, {"q0": 0.0, "qf": 1.0, "acc": 2.0, "v_max": 1.0}, ("v_max",)),
    "lspb_via": (
        lspb_via,
        {"points": [0.0, 1.0, 2.0], "durations": [1.0, 1.0], "acc": 5.0},
        ("points", "durations", "acc"),
    ),
    "lspb_via-v_max": (lspb_via, {"points": [0.0, 1.0, 2.0], "v_max": 1.0, "acc": 5.0}, ("v_max",)),
    "cartesian_line": (
        lambda **kw: cartesian_line(ROBOT, **kw),
        {"pose0": (1.2, 0.3), "pose1": (0.8, 0.9), "tf": 1.0, "acc": 5.0},
        ("pose0", "pose1", "tf", "acc", "dt"),
    ),
}
CASES = [(planner, argument) for planner, (_, _, arguments) in CALLS.items() for argument in arguments]
BAD = {"None": None, "True": True, "string": "1.0", "strings": ["0.0", "1.0", "2.0"], "bools": [True, False, True]}


def _default(planner: str, argument: str):
    function = cartesian_line if planner == "cartesian_line" else CALLS[planner][0]
    return inspect.signature(function).parameters[argument].default


@pytest.mark.parametrize("planner, argument", CASES, ids=[f"{p}-{a}" for p, a in CASES])
@pytest.mark.parametrize("bad", sorted(BAD))
def test_none_bools_and_strings_are_type_errors_naming_the_argument(planner, argument, bad):
    value = BAD[bad]
    if argument in ("velocities", "accelerations") and isinstance(value, str):
        pytest.skip("a string names a rule here")
    if value is None and _default(planner, argument) is None:
        pytest.skip("None is this argument's default: not given")
    function, good, _ = CALLS[planner]
    function(**good)  # the untouched call plans
    with pytest.raises(TypeError) as info:
        function(**{**good, argument: value})
    err = info.value
    assert isinstance(err, ArgumentTypeError) and isinstance(err, ValueError)
    assert err.argument == argument, (err.argument, argument)
    assert str(err).startswith(argument)


# --------------------------------------------------------- workspace digits
def test_workspace_error_prints_the_digits_that_show_why():
    arm = Planar2R()  # reach 2
    with pytest.raises(WorkspaceError) as info:
        arm.ik((2.0000001, 0.0))
    message = str(info.value)
    assert "2.0000001" in message and "beyond the reach 2" in message
    assert info.value.distance == pytest.approx(2.0000001, rel=1e-15)


def test_infeasible_lspb_errors_stay_infeasible_errors():
    with pytest.raises(InfeasibleTrajectoryError) as info:
        lspb(0.0, 1.0, tf=1.0, acc=3.0)  # needs 4
    assert info.value.bound == pytest.approx(4.0)


def test_long_segments_of_tiny_moves_keep_their_digits():
    # a rise near the smallest normal number over 2 s, and one subnormal quantum over 1 s:
    # the coefficients keep the digits the boundary values have, so both are planned
    for planner in (cubic, quintic):
        traj = planner(0.0, 2.6867608e-307, 2.0)
        assert traj.position(2.0)[0] == pytest.approx(2.6867608e-307, rel=1e-9)
        assert traj.position(1.0)[0] == pytest.approx(0.5 * 2.6867608e-307, rel=1e-9)
    via = quintic_via([[0.0], [5e-324]], [0.0, 1.0])
    assert via.position(1.0)[0] == 5e-324 and via.position(0.0)[0] == 0.0
