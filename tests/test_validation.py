"""The shared input checks (robotraj_gym.validation): behaviour, messages, and that nothing re-implements them."""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robotraj_gym import validation as v
from robotraj_gym.planning import InfeasibleTrajectoryError
from robotraj_gym.validation import InvalidArgumentError

PACKAGE = Path(v.__file__).resolve().parent
BAD_NUMBERS = [math.nan, math.inf, -math.inf]


def _raises(call, *, argument, contains=()):
    with pytest.raises(InvalidArgumentError) as info:
        call()
    err = info.value
    assert isinstance(err, ValueError) and not isinstance(err, InfeasibleTrajectoryError)
    assert err.argument == argument and str(err).startswith(argument)
    for text in contains:
        assert text in str(err), (text, str(err))
    return err


# ------------------------------------------------------------------- scalars
@pytest.mark.parametrize("value", [1, 0.5, np.float64(2.0), np.float32(3.0), np.int64(4), np.array(0.25), 1e-300])
def test_positive_accepts_finite_numbers_above_zero(value):
    out = v.positive("tf", value)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value", [0, 0.0, -1.0, -1e-300, *BAD_NUMBERS])
def test_positive_rejects_zero_negative_and_non_finite(value):
    err = _raises(
        lambda: v.positive("tf", value), argument="tf", contains=("tf must be finite and > 0", f"got {float(value)!r}")
    )
    assert err.bound == 0.0 and err.nearest_feasible is None


@pytest.mark.parametrize("value", ["fast", "1.5", None, True, [1.0, 2.0], object()])
def test_positive_rejects_what_is_not_a_number(value):
    _raises(lambda: v.positive("dt", value), argument="dt", contains=("dt must be a number", repr(value)))


def test_what_and_hint_shape_the_message():
    err = _raises(lambda: v.positive("l2", -1.0, what="a link length"), argument="l2")
    assert str(err) == "l2 is a link length and must be finite and > 0, got -1.0"
    err = _raises(lambda: v.positive("servo_dt", 0.0, hint="seconds"), argument="servo_dt")
    assert str(err) == "servo_dt must be finite and > 0, got 0.0 (seconds)"


def test_number_is_any_finite_real():
    assert v.number("gravity", -9.81) == -9.81
    for bad in BAD_NUMBERS:
        _raises(lambda bad=bad: v.number("gravity", bad), argument="gravity", contains=("gravity must be finite",))
    _raises(lambda: v.number("gravity", "down"), argument="gravity", contains=("must be a number",))


def test_in_range_names_the_interval_and_the_nearest_feasible_value():
    assert v.in_range("share", 0.0, 0.0, 1.0) == 0.0 and v.in_range("share", 1, 0.0, 1.0) == 1.0
    err = _raises(lambda: v.in_range("share", 1.5, 0.0, 1.0), argument="share")
    assert str(err) == "share must be in [0, 1], got 1.5; the nearest feasible value is 1"
    assert (err.asked, err.bound, err.nearest_feasible) == (1.5, 1.0, 1.0)
    # close numbers get the digits that tell them apart
    err = _raises(lambda: v.in_range("share", 1.0000001, 0.0, 1.0), argument="share")
    assert "got 1.0000001; the nearest feasible value is 1" in str(err)
    # an open end has no nearest feasible value
    err = _raises(lambda: v.in_range("gain", 0.0, 0.0, 1.0, low_open=True), argument="gain", contains=("in (0, 1]",))
    assert err.nearest_feasible is None and err.bound == 0.0
    _raises(lambda: v.in_range("gain", math.nan, 0.0, 1.0), argument="gain", contains=("got nan",))
    err = _raises(lambda: v.in_range("fps", math.inf, 0.0, 1000.0, low_open=True), argument="fps")
    assert err.nearest_feasible == 1000.0


def test_integer_accepts_whole_numbers_only_and_clamps_for_the_nearest():
    assert v.integer("n", 3) == 3 and v.integer("n", np.int32(3)) == 3 and v.integer("n", 3.0) == 3
    for bad in (True, 2.5, math.nan, "3", None):
        _raises(lambda bad=bad: v.integer("n", bad), argument="n", contains=("n must be an integer",))
    err = _raises(lambda: v.integer("n_vias", 9, low=1, high=8), argument="n_vias")
    assert str(err) == "n_vias must be an integer in 1..8, got 9; the nearest feasible value is 8"
    err = _raises(lambda: v.integer("substeps", 0, low=1), argument="substeps", contains=("an integer >= 1",))
    assert err.nearest_feasible == 1


def test_choice_lists_the_choices_and_suggests_a_near_miss():
    assert v.choice("mode", "gui", ("direct", "gui")) == "gui"
    assert v.choice("render_mode", None, ("rgb_array", "human"), none_ok=True) is None
    err = _raises(lambda: v.choice("mode", "headless", ("direct", "gui")), argument="mode")
    assert str(err) == "mode must be one of 'direct', 'gui', got 'headless'"
    err = _raises(lambda: v.choice("render_mode", "rgb", ("rgb_array", "human"), none_ok=True), argument="render_mode")
    assert str(err) == "render_mode must be one of 'rgb_array', 'human' or None, got 'rgb'; did you mean 'rgb_array'?"
    assert err.nearest_feasible == "rgb_array"
    _raises(lambda: v.choice("render_mode", None, ("rgb_array",)), argument="render_mode")
    _raises(lambda: v.choice("n_vias", 3, (0, 1, 2)), argument="n_vias", contains=("one of 0, 1, 2, got 3",))


def test_count_range_takes_a_count_or_a_pair():
    assert v.count_range("n_obstacles", 2, 1, 3) == (2, 2)
    assert v.count_range("n_obstacles", (1, 3), 1, 3) == (1, 3)
    assert v.count_range("n_obstacles", np.array([2, 3]), 1, 3) == (2, 3)
    for bad in (0, 4, (0, 2), (3, 1), (1, 2, 3), 2.5, (1, math.nan), "2"):
        _raises(
            lambda bad=bad: v.count_range("n_obstacles", bad, 1, 3), argument="n_obstacles", contains=("within 1..3",)
        )
    assert _raises(lambda: v.count_range("n_obstacles", 5, 1, 3), argument="n_obstacles").nearest_feasible == 3
    assert _raises(lambda: v.count_range("n_obstacles", (0, 5), 1, 3), argument="n_obstacles").nearest_feasible == (
        1,
        3,
    )


# -------------------------------------------------------------------- arrays
@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_finite_names_the_first_bad_entry():
    np.testing.assert_array_equal(v.finite("q", [1, 2]), [1.0, 2.0])
    assert v.finite("q", 3).shape == ()
    err = _raises(lambda: v.finite("q0", [0.0, math.nan]), argument="q0")
    assert str(err) == "q0 must be finite, got q0[1] = nan" and math.isnan(err.asked)
    err = _raises(lambda: v.finite("T", np.diag([1.0, 1.0, math.inf])), argument="T")
    assert "T[2, 2] = inf" in str(err)
    _raises(lambda: v.finite("t", math.nan), argument="t", contains=("t must be finite, got nan",))
    _raises(lambda: v.finite("q", ["a", 1]), argument="q", contains=("q must be numeric",))
    # huge finite values whose sum overflows are still finite
    assert v.finite("q", [1e308, 1e308]).size == 2


def test_positive_array_any_shape():
    assert v.positive_array("d", [[1.0, 2.0]]).shape == (1, 2)
    for bad in ([1.0, 0.0], [1.0, -2.0], [1.0, math.inf], [math.nan, 1.0]):
        _raises(
            lambda bad=bad: v.positive_array("durations", bad),
            argument="durations",
            contains=("durations must be finite and > 0, got durations[",),
        )


def test_per_joint_broadcasts_a_scalar_and_checks_the_shape():
    np.testing.assert_array_equal(v.per_joint("v0", 1.5, 3), [1.5, 1.5, 1.5])
    np.testing.assert_array_equal(v.per_joint("v0", [1.5], 3), [1.5, 1.5, 1.5])
    np.testing.assert_array_equal(v.per_joint("v0", [1, 2, 3], 3), [1.0, 2.0, 3.0])
    err = _raises(lambda: v.per_joint("vf", [1.0, 2.0], 3), argument="vf")
    assert str(err) == "vf must be a scalar or have shape (3,) to match the joints, got shape (2,)"
    _raises(lambda: v.per_joint("vf", [1.0, math.nan, 2.0], 3), argument="vf", contains=("vf[1] = nan",))


@pytest.mark.parametrize("value", [2, 2.5, [1.0, 2.0], np.array([1.0, 2.0]), np.float32(2.0)])
def test_positive_per_joint_accepts(value):
    out = v.positive_per_joint("acc", value, 2)
    assert out.shape == (2,) and (out > 0).all()


@pytest.mark.parametrize("value", [0, -5, math.nan, math.inf, [10.0, -1.0], [10.0, math.nan], [1.0, 0.0]])
def test_positive_per_joint_rejects_as_a_magnitude(value):
    _raises(
        lambda: v.positive_per_joint("acc", value, 2),
        argument="acc",
        contains=("acc is a magnitude and must be finite and > 0",),
    )


def test_positive_per_joint_checks_the_shape():
    _raises(lambda: v.positive_per_joint("acc", [1.0, 2.0, 3.0], 2), argument="acc", contains=("have shape (2,)",))


def test_scalar_or_per_joint_keeps_scalars_as_floats():
    assert v.scalar_or_per_joint("v0", 1, 3) == 1.0 and type(v.scalar_or_per_joint("v0", np.float64(2), 3)) is float
    assert v.scalar_or_per_joint("v0", np.array(2.0), 3) == 2.0
    assert v.scalar_or_per_joint("v0", [1, 2, 3], 3).shape == (3,)
    _raises(lambda: v.scalar_or_per_joint("v0", math.nan, 3), argument="v0", contains=("v0 must be finite",))


def test_joint_vector_and_endpoints():
    assert v.joint_vector("q0", 1.0).shape == (1,)
    _raises(lambda: v.joint_vector("q0", [[0.0, 1.0]]), argument="q0", contains=("1-D",))
    _raises(lambda: v.joint_vector("q0", []), argument="q0", contains=("q0 must hold at least one joint value",))
    q0, qf = v.endpoints([0, 0], [1, 1])
    assert q0.shape == qf.shape == (2,)
    err = _raises(lambda: v.endpoints([0, 0], [1]), argument="q0 and qf")
    assert str(err) == "q0 and qf must have the same number of joints, got 2 and 1"


def test_vector_flattens_and_repeats_one_number():
    np.testing.assert_array_equal(v.vector("position", [[1, 2, 3]], 3), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(v.vector("half_extents", 0.1, 3, positive=True), [0.1, 0.1, 0.1])
    _raises(lambda: v.vector("position", [1, 2], 3), argument="position", contains=("3 numbers", "got 2"))
    _raises(
        lambda: v.vector("half_extents", [0.1, 0.0, 0.1], 3, positive=True),
        argument="half_extents",
        contains=("half_extents[1] = 0.0",),
    )


def test_stack_of_and_rigid_transform():
    assert v.stack_of("q", np.zeros((5, 2)), 2).shape == (5, 2)
    _raises(
        lambda: v.stack_of("q", [0.1, 0.2, 0.3], 2),
        argument="q",
        contains=("q must have shape (2,) or (..., 2), got shape (3,)",),
    )
    _raises(lambda: v.stack_of("q", [0.1, math.nan], 2), argument="q", contains=("q must be finite",))
    np.testing.assert_array_equal(v.rigid_transform("pose", np.eye(4)), np.eye(4))
    _raises(lambda: v.rigid_transform("pose", np.eye(3)), argument="pose", contains=("4 x 4",))
    skew = np.eye(4)
    skew[0, 1] = 0.5
    _raises(
        lambda: v.rigid_transform("pose", skew), argument="pose", contains=("rigid transform", "off orthonormal by 0.5")
    )
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    _raises(lambda: v.rigid_transform("pose", mirror), argument="pose", contains=("rigid transform",))


def test_every_layer_raises_the_shared_error():
    from robotraj_gym.planning import cubic, lspb
    from robotraj_gym.robots import Planar2R

    for call, argument in [
        (lambda: lspb(0, 1, tf=1, acc=-5), "acc"),
        (lambda: cubic(0, 1, math.nan), "tf"),
        (lambda: Planar2R(1.0, -1.0), "l2"),
        (lambda: Planar2R().fk([0.1, math.nan]), "q"),
        (lambda: Planar2R(velocity_limits=[3.0, 0.0]), "velocity_limits"),
    ]:
        _raises(call, argument=argument)


# ---------------------------------------------------------------- invariants
def _is_zero(node) -> bool:
    return isinstance(node, ast.Constant) and not isinstance(node.value, bool) and node.value == 0


def _is_inf(node) -> bool:
    return isinstance(node, ast.Attribute) and node.attr == "inf"


def _finite_and_positive(test: ast.AST) -> bool:
    """Does this condition test "finite" and "> 0" (or "<= 0") together?"""
    calls = {
        n.func.attr if isinstance(n.func, ast.Attribute) else getattr(n.func, "id", "")
        for n in ast.walk(test)
        if isinstance(n, ast.Call)
    }
    compares = [n for n in ast.walk(test) if isinstance(n, ast.Compare)]
    against_zero = [c for c in compares if any(_is_zero(x) for x in [c.left, *c.comparators])]
    if "isfinite" in calls and against_zero:
        return True
    # the chained idiom 0 < x < inf
    return any(any(_is_inf(x) for x in [c.left, *c.comparators]) for c in against_zero)


# Every layer uses validation.py now, the grader included (a test's points, timeout and score).
_NOT_YET_MOVED: set[str] = set()


def test_no_module_re_implements_the_finite_and_positive_check():
    """Outside validation.py no condition tests isfinite together with a comparison to 0
    (nor the chained ``0 < x < inf``): that check has one home."""
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if (path.name == "validation.py" and path.parent == PACKAGE) or path.relative_to(
            PACKAGE.parent
        ).as_posix() in _NOT_YET_MOVED:
            continue
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            test = getattr(node, "test", None) if isinstance(node, (ast.If, ast.While, ast.Assert, ast.IfExp)) else None
            if test is not None and _finite_and_positive(test):
                offenders.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}")
    assert not offenders, f"finite-and-positive checks outside robotraj_gym/validation.py: {offenders}"


def test_the_scan_would_catch_the_old_copies():
    for source in (
        "if not (np.isfinite(acc).all() and (acc > 0).all()): pass",
        "if not (math.isfinite(x) and x > 0.0): pass",
        "if not 0.0 < value < math.inf: pass",
        "if arr.shape != (3,) or not np.isfinite(arr).all() or (arr <= 0).any(): pass",
    ):
        assert _finite_and_positive(ast.parse(source).body[0].test), source
    assert not _finite_and_positive(ast.parse("if np.isfinite(bound): pass").body[0].test)


def test_the_old_planning_checks_module_is_gone():
    assert not (PACKAGE / "planning" / "_checks.py").exists()


def test_validation_imports_only_the_standard_library_and_numpy():
    tree = ast.parse((PACKAGE / "validation.py").read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "validation.py imports nothing of the package"
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "difflib", "math", "numbers", "numpy"}, imported


_HEAVY = ("gymnasium", "pybullet", "pybullet_data", "matplotlib", "scipy")

_ALONE = """
import importlib, json, sys, types
pkg = types.ModuleType("robotraj_gym")  # the parent package without its __init__: validation on its own
pkg.__path__ = [{root!r}]
sys.modules["robotraj_gym"] = pkg
importlib.import_module("robotraj_gym.validation")
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)))
"""

_AFTER_PACKAGE = """
import json, sys
import robotraj_gym
before = set(sys.modules)
import robotraj_gym.validation
print(json.dumps(sorted(m for m in set(sys.modules) - before if m.split(".")[0] in {heavy!r})))
"""


def _run(code: str) -> list:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_validation_loads_no_heavy_dependency():
    assert _run(_ALONE.format(root=str(PACKAGE), heavy=_HEAVY)) == []
    # and on top of the package it adds nothing heavy either
    assert _run(_AFTER_PACKAGE.format(heavy=_HEAVY)) == []
