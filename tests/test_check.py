"""``robotraj check`` for students, and the figure rule shared by ``check`` and ``grade``.

Submissions are the sample assignment's correct one (``fixtures/grading``)
with one change each: a bad import in cell 2, a figure function that forgets
``return fig``, one that ends in ``plt.show()``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import nbformat
import pytest
from conftest import grade_sandbox_options

from robotraj_gym import cli
from robotraj_gym.grading import grade

pytestmark = pytest.mark.slow  # every test runs notebooks in kernels

FIXTURES = Path(__file__).parent / "fixtures" / "grading"
SOLUTION = FIXTURES / "solutions" / "lspb_basics.ipynb"
CORRECT = FIXTURES / "submissions" / "correct.ipynb"
PLOT_CELL = 15  # 0-based position of plot_lspb's answer cell in the sample assignment

FORGOT_RETURN = "    return fig"
SHOWS = "    plt.show()"


def _variant(tmp_path: Path, name: str, edit) -> Path:
    nb = nbformat.read(CORRECT, as_version=4)
    edit(nb)
    path = tmp_path / f"{name}.ipynb"
    nbformat.write(nb, path)
    return path


def _bad_import(nb) -> None:
    nb.cells[1].source = "import numpyy\n" + nb.cells[1].source  # the cell stops here: no math, np or plt


def _forgot_return(nb) -> None:
    assert FORGOT_RETURN in nb.cells[PLOT_CELL].source
    nb.cells[PLOT_CELL].source = nb.cells[PLOT_CELL].source.replace(FORGOT_RETURN, "")


def _shows(nb) -> None:
    nb.cells[1].source = "%matplotlib inline\n" + nb.cells[1].source  # as in Jupyter: show() closes the figure
    nb.cells[PLOT_CELL].source = nb.cells[PLOT_CELL].source.replace(FORGOT_RETURN, SHOWS)


def _check(path: Path, capsys) -> tuple[int, str]:
    code = cli.main(["check", str(path), "--cell-timeout", "20"])
    return code, capsys.readouterr().out


def test_check_exits_0_only_when_every_public_test_passes(capsys):
    code, out = _check(CORRECT, capsys)
    assert code == 0, out
    assert "public tests: 6 / 6 points" in out and "cell " not in out
    code, out = _check(FIXTURES / "submissions" / "partial.ipynb", capsys)
    assert code == 1
    assert "example_7_1_tb: 0/1 public tests passed, 0 / 1 points" in out
    assert "blend_time: 2/2 public tests passed, 2 / 2 points" in out
    assert "public tests: 4 / 6 points" in out


def test_check_names_the_failing_cell_before_its_consequences(tmp_path, capsys):
    code, out = _check(_variant(tmp_path, "bad_import", _bad_import), capsys)
    assert code == 1
    lines = out.splitlines()
    first = lines.index("cell 2 (error): ModuleNotFoundError: No module named 'numpyy' (line 1)")
    # A cell that uses what cell 2 did not define fails too, with its own number and line.
    assert "cell 13 (error): NameError: name 'math' is not defined (line 2)" in lines
    later = [line for line in lines if re.match(r"cell \d+ \(error\): NameError: name '\w+' is not defined", line)]
    assert later and all(lines.index(line) > first for line in later)
    summary = [line for line in lines if re.match(r"\w+: \d+/\d+ public tests passed", line)]
    assert len(summary) == 5 and lines.index(summary[0]) > lines.index(later[-1])


@pytest.mark.parametrize(
    ("edit", "says"),
    [
        (_forgot_return, "plot_lspb returned None, not a matplotlib Figure; it drew a figure but did not return it"),
        (_shows, "plot_lspb returned None, not a matplotlib Figure; if it calls plt.show(), that shows the figure"),
    ],
)
def test_figure_rule_is_the_same_in_check_and_grade(tmp_path, capsys, edit, says):
    path = _variant(tmp_path, "figure", edit)
    code, out = _check(path, capsys)
    assert code == 1
    assert "plot_lspb: 0/1 public tests passed, 0 / 1 points" in out
    assert f"example_figure: {says}" in out
    run = grade([path], SOLUTION, tmp_path / "out", progress=False, write_html=False, **grade_sandbox_options())
    assert not run.grader_errors
    report = json.loads((tmp_path / "out" / "figure.json").read_text())
    plot = next(q for q in report["questions"] if q["id"] == "plot_lspb")
    assert plot["points"] == 0 and all(says in t["message"] for t in plot["tests"])
    assert run.results[0]["score"] == 10  # everything else still earns its points


def test_check_names_written_questions_instead_of_testing_them(tmp_path, capsys):
    import sys

    sys.path.insert(0, str(FIXTURES / "written"))
    import make_written

    paths = make_written.build(tmp_path)
    code, out = _check(paths["submissions"] / "full.ipynb", capsys)
    assert code == 0, out  # a written answer is nobody's failing test
    lines = out.splitlines()
    assert "why: written answer, graded by hand (2 points)" in lines
    assert "derive: written answer, graded by hand (1 point)" in lines
    assert "double: 1/1 public tests passed, 1 / 1 points" in lines
    assert "public tests: 1 / 1 points" in lines  # the 3 written points are not in the public total
    assert "0/0" not in out
