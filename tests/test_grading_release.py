"""The self-testing release, test-setup cells and their namespace rule, and tests that crash (grader errors).

The notebooks are the small cases of ``fixtures/grading/authoring_cases.py``.
The fast tests parse and collect tests in this process; the slow ones release
and grade in kernels.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import nbformat
import numpy as np
import pytest
from conftest import grade_sandbox_options

from robotraj_gym import cli
from robotraj_gym.grading import AuthoringError, grade, load_assignment, runner, testing
from robotraj_gym.grading.authoring import cell_meta, collect_tests, is_test_cell
from robotraj_gym.grading.releaser import release, student_notebook

FIXTURES = Path(__file__).parent / "fixtures" / "grading"


def _cases():
    spec = importlib.util.spec_from_file_location("authoring_cases", FIXTURES / "authoring_cases.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CASES = _cases()


def _write(tmp_path: Path, name: str, folder: str = "solutions") -> Path:
    (tmp_path / folder).mkdir(exist_ok=True)
    return Path(CASES.write(name, tmp_path / folder))


def _tests(path: Path) -> dict:
    (question,) = load_assignment(path).questions
    return {spec.name: (tc, spec) for tc, spec in collect_tests(question)}


def _run(spec, namespace: dict):
    """Run one collected test against a plain namespace, the way the grader calls it."""
    return runner._run_test(spec, testing._LocalStudent(namespace), np.random.default_rng(0))


# --- test-setup cells and the namespace rule (no kernel) ------------------------------------------
def test_setup_cells_reach_every_test_cell_of_their_scope(tmp_path):
    tests = _tests(_write(tmp_path, "good"))
    assert sorted(tests) == ["doubles_many", "doubles_one"]
    right, wrong = {"double": lambda x: 2 * x}, {"double": lambda x: x + 2}
    for _, spec in tests.values():
        assert _run(spec, right) == (1.0, "", None)
        fraction, message, error = _run(spec, wrong)
        assert fraction == 0 and error is None and "double" in message


def test_public_test_cells_do_not_see_hidden_setup(tmp_path):
    path = _write(tmp_path, "good")
    nb = nbformat.read(path, as_version=4)
    public = next(c for c in nb.cells if cell_meta(c).get("tests") and cell_meta(c)["visibility"] == "public")
    public.source = "INPUTS = HIDDEN_INPUTS  # defined by the hidden setup cell only\n" + public.source
    nbformat.write(nb, path)
    with pytest.raises(AuthoringError, match="NameError: name 'HIDDEN_INPUTS' is not defined"):
        load_assignment(path)


def test_release_keeps_public_setup_and_drops_hidden_setup(tmp_path):
    path = _write(tmp_path, "good")
    released = student_notebook(path)
    setups = [cell_meta(c) for c in released.cells if "test_setup" in cell_meta(c)]
    assert setups == [{"test_setup": True, "visibility": "public"}]
    assert "HIDDEN_INPUTS" not in nbformat.writes(released)
    copy = tmp_path / "student.ipynb"
    nbformat.write(released, copy)
    (question,) = load_assignment(copy, strict=False).questions  # what `robotraj check` reads
    (only,) = collect_tests(question)
    assert only[1].name == "doubles_one" and _run(only[1], {"double": lambda x: 2 * x})[0] == 1.0
    assert all(is_test_cell(c) for c in released.cells if "test_setup" in cell_meta(c))  # never run as student code


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"test_setup": "nope", "visibility": "public"}, "test setup for unknown question 'nope'"),
        ({"test_setup": True}, "test-setup visibility must be 'public' or 'hidden', got None"),
        ({"test_setup": 3, "visibility": "hidden"}, "test_setup must be true .* or a question id, got 3"),
        ({"test_setup": True, "visibility": "public", "points": 1}, r"unknown keys \['points'\]"),
    ],
)
def test_bad_setup_metadata_is_an_authoring_error(tmp_path, change, message):
    path = _write(tmp_path, "good")
    nb = nbformat.read(path, as_version=4)
    setup = next(c for c in nb.cells if cell_meta(c).get("test_setup") is True)
    setup.metadata["robotraj"] = change
    nbformat.write(nb, path)
    with pytest.raises(AuthoringError, match=message):
        load_assignment(path)


def test_setup_may_not_define_tests(tmp_path):
    path = _write(tmp_path, "good")
    nb = nbformat.read(path, as_version=4)
    setup = next(c for c in nb.cells if cell_meta(c).get("test_setup") is True)
    setup.source += "\n\n@test(points=1)\ndef sneaky(student):\n    pass\n"
    nbformat.write(nb, path)
    with pytest.raises(AuthoringError, match=r"test setup \(cell 4\) defines tests"):
        load_assignment(path)


# --- a test that raises anything but AssertionError is a grader error (no kernel) -------------------
@pytest.mark.parametrize(
    ("case", "raised", "line"),
    [
        ("helper_in_public_cell", "NameError: name 'reference' is not defined", "line 4: assert_close("),
        ("crashing_test", "IndexError: list index out of range", "line 5: assert_close(got[3], 2 * xs[3]"),
    ],
)
def test_a_crashing_test_is_a_grader_error_with_its_line(tmp_path, case, raised, line):
    _, spec = _tests(_write(tmp_path, case))["doubles_many"]
    fraction, message, error = _run(spec, {"double": lambda x: 2 * x})
    assert fraction == 0
    assert message.startswith("grader error: the test itself failed") and "not yours" in message
    assert f"test doubles_many raised {raised}" in error
    assert f"at tests of double, cell 5, {line}" in error
    assert "Traceback" not in error.splitlines()[0] and f'File "<tests of double, cell 5>", {line[:6]}' in error


def test_assertions_and_student_errors_stay_the_students():
    def fails(student):
        raise AssertionError("double(1.0) is 3.0, expected 2.0")

    def asks(student):
        student.call("missing")

    for func, text in ((fails, "is 3.0, expected 2.0"), (asks, "missing is not defined")):
        spec = testing.TestSpec(func.__name__, 1.0, func, params=("student",))
        fraction, message, error = _run(spec, {})
        assert (fraction, error) == (0.0, None) and text in message


# --- release and grade in kernels --------------------------------------------------------------
@pytest.mark.slow
def test_release_refuses_broken_tests_and_writes_the_good(tmp_path, capsys):
    for name in ("good", "helper_in_public_cell", "crashing_test", "wrong_solution"):
        _write(tmp_path, name)
    out = tmp_path / "assignments"
    code = cli.main(["release", str(tmp_path / "solutions"), str(out), "--seed", "3"])
    captured = capsys.readouterr()
    assert code == 2
    assert sorted(p.name for p in out.glob("*.ipynb")) == ["good.ipynb"]
    assert "wrote" in captured.out and "good.ipynb" in captured.out
    err = captured.err
    for name, earned in (("helper_in_public_cell", 1), ("crashing_test", 1), ("wrong_solution", 0)):
        assert f"not released: {name}.ipynb: the solution earns {earned} of 3 automatic points" in err, err
    assert "NameError: name 'reference' is not defined at tests of double, cell 5, line 4" in err
    assert "IndexError: list index out of range at tests of double, cell 5, line 5" in err
    assert "double: public test doubles_one fails on the solution: double(1.0) is 3.0, expected 2.0" in err
    # --check compares files only (fast) unless asked to self-test as well
    (tmp_path / "solutions" / "crashing_test.ipynb").unlink()
    (tmp_path / "solutions" / "wrong_solution.ipynb").unlink()
    (tmp_path / "solutions" / "helper_in_public_cell.ipynb").unlink()
    assert cli.main(["release", str(tmp_path / "solutions"), str(out), "--check"]) == 0
    _write(tmp_path, "crashing_test")
    assert cli.main(["release", str(tmp_path / "solutions"), str(out), "--check"]) == 1
    assert cli.main(["release", str(tmp_path / "solutions"), str(out), "--check", "--self-test"]) == 2
    assert "not released: crashing_test.ipynb" in capsys.readouterr().err
    status = release(tmp_path / "solutions", out, self_test_solutions=False)
    assert [p.name for p in status.written] == ["crashing_test.ipynb"] and not status.self_tests


@pytest.mark.slow
def test_grade_reports_a_crashing_test_as_a_grader_error(tmp_path, capsys):
    solution = _write(tmp_path, "crashing_test")
    submissions = tmp_path / "submissions"
    submissions.mkdir()
    nbformat.write(nbformat.read(solution, as_version=4), submissions / "student.ipynb")
    options = grade_sandbox_options()
    run = grade([submissions], solution, tmp_path / "out", progress=False, write_html=False, **options)
    (error,) = run.grader_errors
    assert "student: double: test doubles_many raised IndexError: list index out of range" in error
    report = json.loads((tmp_path / "out" / "student.json").read_text())
    tests = {t["name"]: t for t in report["questions"][0]["tests"]}
    assert tests["doubles_one"]["passed"] and not tests["doubles_one"]["grader_error"]
    assert tests["doubles_many"]["grader_error"] and tests["doubles_many"]["message"].startswith("grader error")
    argv = ["grade", str(submissions), "--assignment", str(solution), "--out", str(tmp_path / "cli")]
    assert cli.main(argv + (["--unsafe-sandbox"] if options else [])) == 1
    assert "grader error: student: double: test doubles_many raised IndexError" in capsys.readouterr().err


@pytest.mark.slow
def test_self_test_of_a_solution_with_written_questions_counts_automatic_points(tmp_path):
    import sys

    sys.path.insert(0, str(FIXTURES / "written"))
    import make_written

    from robotraj_gym.grading.releaser import self_test

    paths = make_written.build(tmp_path)
    assignment = load_assignment(paths["solution"])
    assert (assignment.automatic_points, assignment.manual_points) == (2, 3)
    result = self_test(paths["solution"], seed=5)
    assert result.passed, result.explain()
    assert (result.score, result.max_score) == (2, 2)  # the 3 written points are earned in review, not here
    assert "earns 2 of 2 automatic points" in result.explain()
    status = release(paths["solution"].parent, tmp_path / "assignments", seed=5)
    assert [p.name for p in status.written] == ["written.ipynb"] and not status.refused
