"""The course notebooks: released versions up to date, and every graded notebook
scores full marks as the solution, 0 as released, and its fixture's partial points."""

import json
import shutil
from pathlib import Path

import pytest
from conftest import grade_sandbox_options

from robotraj_gym.grading.authoring import load_assignment
from robotraj_gym.grading.batch import grade
from robotraj_gym.grading.releaser import release

ROOT = Path(__file__).resolve().parent.parent
SOLUTIONS = ROOT / "solutions"
ASSIGNMENTS = ROOT / "assignments"
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "course"


def graded_names() -> list[str]:
    names = []
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        if load_assignment(path, allow_empty=True).questions:  # ungraded demos are not graded
            names.append(path.stem)
    return names


def expected_points() -> dict:
    path = FIXTURES / "expected_points.json"
    return json.loads(path.read_text()) if path.exists() else {}


def test_released_assignments_are_up_to_date():
    if not SOLUTIONS.exists():
        pytest.skip("no solutions folder yet")
    status = release(SOLUTIONS, ASSIGNMENTS, check=True)
    assert not status.stale and not status.extra, status


def test_every_graded_notebook_has_a_partial_fixture():
    expected = expected_points()
    for name in graded_names():
        assert name in expected, f"{name}: no entry in tests/fixtures/course/expected_points.json"
        assert (FIXTURES / f"{name}_partial.ipynb").exists(), name
        assert 0 < expected[name]["partial"] < expected[name]["full"], name


@pytest.mark.slow
@pytest.mark.parametrize("name", graded_names())
def test_solution_full_released_zero_partial_partial(name, tmp_path):
    expected = expected_points()[name]
    subs = tmp_path / "submissions"
    subs.mkdir()
    shutil.copy(SOLUTIONS / f"{name}.ipynb", subs / "solution.ipynb")
    shutil.copy(ASSIGNMENTS / f"{name}.ipynb", subs / "released.ipynb")
    shutil.copy(FIXTURES / f"{name}_partial.ipynb", subs / "partial.ipynb")
    run = grade(
        [subs],
        SOLUTIONS / f"{name}.ipynb",
        tmp_path / "out",
        jobs=2,
        progress=False,
        write_html=False,
        **grade_sandbox_options(),
    )
    assert not run.grader_errors, run.grader_errors
    scores = {r["key"]: (r["score"], r["max_score"]) for r in run.results}
    assert scores["solution"] == (expected["full"], expected["full"]), scores
    assert scores["released"][0] == 0, scores
    assert scores["partial"][0] == expected["partial"], scores


def ungraded_names() -> list[str]:
    return [p.stem for p in sorted(SOLUTIONS.glob("*.ipynb")) if not load_assignment(p, allow_empty=True).questions]


@pytest.mark.slow
@pytest.mark.parametrize("name", ungraded_names())
def test_ungraded_notebook_runs_headless(name, tmp_path):
    """Demos are not graded, but they must run top to bottom like every other notebook."""
    import sys

    import nbformat
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient

    nb = nbformat.read(SOLUTIONS / f"{name}.ipynb", as_version=4)
    km = KernelManager(kernel_name="python3")
    km.kernel_spec.argv[0] = sys.executable  # this interpreter's packages, whatever "python" is on PATH
    try:
        NotebookClient(nb, km=km, timeout=600, resources={"metadata": {"path": str(tmp_path)}}).execute()
    finally:
        if km.has_kernel:
            km.shutdown_kernel(now=True)  # nbclient leaves a kernel it was handed running
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"
    ]
    assert not errors
