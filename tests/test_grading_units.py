"""Fast unit tests of the grading pieces that need no kernel."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import __main__
from robotraj_gym.grading import _kernel_rpc, testing, wire
from robotraj_gym.grading.kernel import Limits
from robotraj_gym.grading.static import forbid_reasons
from robotraj_gym.grading.testing import StudentError, assert_close, assert_equal

FORBID = ("robotraj_gym.planning",)


def roundtrip(namespace, kind, name, *args, **kwargs):
    return wire.decode_reply(_kernel_rpc.answer(namespace, wire.plain_request(kind, name, list(args), kwargs)))


def test_plain_data_round_trip():
    ns = {
        "f": lambda a, scale=1.0: {
            "twice": a * 2 * scale,
            "shape": a.shape,
            "nan": float("nan"),
            "flag": np.bool_(True),
        }
    }
    got = roundtrip(ns, "call", "f", np.arange(6.0).reshape(2, 3), scale=0.5)
    assert isinstance(got["twice"], np.ndarray) and got["twice"].shape == (2, 3)
    assert np.array_equal(got["twice"], np.arange(6.0).reshape(2, 3))
    assert got["shape"] == [2, 3] and np.isnan(got["nan"]) and got["flag"] is True


def test_kernel_answers_refuse_objects_and_report_errors():
    class AlwaysEqual:
        def __eq__(self, other):
            return True

    def boom(x):
        return 1 / x

    ns = {"eq": lambda: AlwaysEqual(), "boom": boom, "v": 3, "big": lambda: np.zeros(10)}
    with pytest.raises(StudentError, match="AlwaysEqual, which is not plain data"):
        roundtrip(ns, "call", "eq")
    with pytest.raises(StudentError, match=r"ZeroDivisionError: division by zero \(in boom, line"):
        roundtrip(ns, "call", "boom", 0)
    with pytest.raises(StudentError, match="missing is not defined"):
        roundtrip(ns, "value", "missing")
    with pytest.raises(StudentError, match="v is a int, not a function"):
        roundtrip(ns, "call", "v")
    reply = _kernel_rpc.answer(ns, wire.plain_request("call", "big", [], {}, max_items=5))
    with pytest.raises(StudentError, match="too large"):
        wire.decode_reply(reply)


@pytest.mark.parametrize(
    "reply",
    [
        "not json",
        "[1, 2]",
        '{"ok": true}',
        '{"ok": true, "value": NaN}',
        '{"ok": true, "value": {"__eq__": 1}}',
        '{"ok": true, "value": {"$nd": {"dtype": "object", "shape": [1], "data": [1], "x": 1}}}',
        '{"ok": true, "value": {"$nd": {"dtype": "float64", "shape": [3], "data": [1, 2]}}}',
        '{"ok": true, "value": {"$nd": {"dtype": "float64", "shape": [2], "data": [1, "2"]}}}',
        '{"ok": true, "value": {"$nd": {"dtype": "V8", "shape": [1], "data": [1]}}}',
        '{"ok": true, "value": 1, "score": 100}',
        "[" * 100_000 + "]" * 100_000,
    ],
)
def test_malformed_replies_fail_the_test(reply):
    with pytest.raises(StudentError):
        wire.decode_reply(reply)


def test_oversized_reply_is_refused():
    with pytest.raises(StudentError, match="too large"):
        wire.decode_reply(json.dumps({"ok": True, "value": "x" * 100}), max_chars=50)


@pytest.mark.parametrize(
    "source",
    [
        "from robotraj_gym.planning import blend_time",
        "import robotraj_gym.planning.lspb as L",
        "import robotraj_gym as rg\nrg.planning.lspb(0, 1, tf=1, acc=8)",
        "import robotraj_gym.plotting.chapter_lspb as c\nc.lspb",
        "from robotraj_gym.plotting.chapter_lspb import lspb",
        "from robotraj_gym import *",
        "import importlib\nimportlib.import_module('robotraj_gym' + '.planning')",
        "m = __import__('robotraj_gym.planning')",
        "import builtins\nbuiltins.__import__('x')",
        "import sys\nsys.modules['robotraj_gym.planning']",
        "exec(code)",
        "path = 'robotraj_gym/planning/lspb.py'",
        "import robotraj_gym\ngetattr(robotraj_gym, 'plan' + 'ning')",
    ],
)
def test_forbidden_uses_are_found(source):
    assert forbid_reasons([(3, source)], FORBID).startswith("this question may not use robotraj_gym.planning")


@pytest.mark.parametrize(
    "source",
    [
        "import math\nimport numpy as np\ndef blend_time(a, b, tf, acc):\n    return math.sqrt(acc)",
        "from robotraj_gym.grading.testing import test, assert_close",
        "from robotraj_gym.plotting import plot_trajectory",
        "import builtins\nbuiltins.print = print",
        "%matplotlib inline\nx = 1",
        "def f(:\n    pass",  # a syntax error fails at run time, not here
    ],
)
def test_clean_code_passes(source):
    assert forbid_reasons([(0, source)], FORBID) is None


def test_assertions_say_what_differs():
    assert_close([1.0, 2.0], np.array([1.0, 2.0]))
    with pytest.raises(AssertionError, match=re.escape("is 0.35, expected 0.347")):
        assert_close(0.35, 0.347, atol=1e-3)
    with pytest.raises(AssertionError, match="has shape"):
        assert_close([1.0], [1.0, 2.0])
    with pytest.raises(AssertionError, match="should be a number"):
        assert_close("0.347", 0.347)
    with pytest.raises(AssertionError):
        assert_equal(True, 1)


def test_public_test_runs_in_a_plain_notebook(monkeypatch, capsys):
    monkeypatch.setattr(__main__, "double", lambda x: 2 * x, raising=False)

    @testing.test(points=2)
    def doubles(student):
        assert_close(student.call("double", np.array([1.0, 2.0])), [2.0, 4.0])

    @testing.test(points=1)
    def fails(student):
        assert_close(student.call("double", 1.0), 3.0)

    out = capsys.readouterr().out
    assert "doubles: passed (2 points)" in out
    assert "fails: failed (1 points): the result is 2.0, expected 3.0" in out


def test_notebook_limits_reach_the_grader_and_the_release(tmp_path):
    import nbformat

    from robotraj_gym.grading import AuthoringError, Limits, load_assignment, student_notebook

    nb = nbformat.read("tests/fixtures/grading/solutions/lspb_basics.ipynb", as_version=4)
    nb.metadata["robotraj"] = {"limits": {"cell_timeout": 300, "memory_mb": 8192}}
    path = tmp_path / "rl.ipynb"
    nbformat.write(nb, path)
    assignment = load_assignment(path)
    limits = Limits().with_settings(assignment.limits).with_settings({"cell_timeout": 20})
    assert (limits.cell_timeout, limits.memory_bytes, limits.test_timeout) == (20.0, 8192 << 20, Limits().test_timeout)
    assert student_notebook(path).metadata["robotraj"]["limits"] == {"cell_timeout": 300, "memory_mb": 8192}
    nb.metadata["robotraj"] = {"limits": {"gpu": 1}}
    nbformat.write(nb, path)
    with pytest.raises(AuthoringError, match=re.escape("robotraj.limits")):
        load_assignment(path)


def test_a_test_bug_is_the_graders_error_and_a_raised_runtime_error_the_tests():
    """A request the grader cannot send is an authoring mistake (TestBugError, a grader error),
    recognised by its type; any other exception of a test fails only that test."""
    from types import SimpleNamespace

    from robotraj_gym.grading import runner
    from robotraj_gym.grading.testing import TestSpec

    kernel = SimpleNamespace(limits=Limits())  # never reached: the request fails before it is sent
    student = runner.KernelStudent(kernel, None, test_deadline=0.0, deadline=0.0)

    def asks_for_an_object(student):
        student.call("f", object())

    def raises_runtime_error(student):
        raise RuntimeError("test bug: only the type decides, not this text")

    bug = TestSpec(name="bug", points=1, func=asks_for_an_object, params=("student",))
    fraction, message, error = runner._run_test(bug, student, None)
    assert fraction == 0 and message.startswith("test bug:") and error and "cannot send" in error
    other = TestSpec(name="other", points=1, func=raises_runtime_error, params=("student",))
    fraction, message, error = runner._run_test(other, student, None)
    # anything but an assertion failure is the test's own fault: a grader error, not the student's 0
    assert fraction == 0 and error and "raised RuntimeError" in error and message.startswith("grader error")


def test_prints_while_answering_are_discarded(capsys):
    """A graded call's prints go nowhere: megabytes per call would otherwise exceed the message bound."""

    def chatty(x):
        print("y" * 100_000)
        return x + 1

    reply = json.loads(_kernel_rpc.answer({"chatty": chatty}, wire.plain_request("call", "chatty", [41], {})))
    assert reply == {"ok": True, "value": 42}
    assert capsys.readouterr().out == ""
    print("printing works again")
    assert capsys.readouterr().out == "printing works again\n"
