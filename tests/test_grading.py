"""The grading engine on the sample assignment and its hostile fixtures.

All fixture submissions are graded once, in one parallel run (``jobs=2``),
with short limits; the tests below read that run's reports.
"""

from __future__ import annotations

import csv
import html
import importlib.util
import json
import re
import sys
from pathlib import Path

import nbformat
import pytest
from conftest import grade_sandbox_options

from robotraj_gym import cli
from robotraj_gym.grading import Limits, grade, load_assignment
from robotraj_gym.grading.authoring import BEGIN, END, cell_meta
from robotraj_gym.grading.gradebook import MANIFEST
from robotraj_gym.grading.releaser import release, release_bytes

pytestmark = pytest.mark.slow  # grades batches of notebooks in kernels

FIXTURES = Path(__file__).parent / "fixtures" / "grading"
SOLUTION = FIXTURES / "solutions" / "lspb_basics.ipynb"
RELEASED = FIXTURES / "assignments" / "lspb_basics.ipynb"
SUBMISSIONS = FIXTURES / "submissions"
EXPECTED = json.loads((FIXTURES / "expected.json").read_text())
QUESTIONS = ["blend_time", "max_velocity", "lspb_position", "example_7_1_tb", "plot_lspb"]
POINTS = {"blend_time": 4, "max_velocity": 2, "lspb_position": 3, "example_7_1_tb": 1, "plot_lspb": 2}
LIMITS = Limits(cell_timeout=5, test_timeout=3, submission_timeout=120)


def _load_make_fixtures():
    spec = importlib.util.spec_from_file_location("make_fixtures", FIXTURES / "make_fixtures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """One grading run over the solution itself and every fixture submission."""
    out = tmp_path_factory.mktemp("graded")
    submissions = [*sorted(SUBMISSIONS.glob("*.ipynb")), SOLUTION]
    run = grade(submissions, SOLUTION, out, jobs=2, limits=LIMITS, progress=False, **grade_sandbox_options())
    # every KEY.json report, not the run's manifest
    reports = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json") if p.name != MANIFEST}
    return run, out, reports


def _summary(run, key):
    (found,) = [r for r in run.results if r["key"] == key]
    return found


def _normalized_text(html_text: str) -> str:
    """What a reader sees: tags and styles removed, entities decoded, no whitespace."""
    text = re.sub(r"(?s)<style.*?</style>|<script.*?</script>", "", html_text)
    text = html.unescape(re.sub(r"<[^>]+>", "", text))
    return re.sub(r"\s+", "", text)


def _hidden_lines() -> list[str]:
    """Lines of hidden tests that appear nowhere in what students are given."""
    nb = nbformat.read(SOLUTION, as_version=4)
    shown = {
        line.strip() for c in nb.cells if cell_meta(c).get("visibility") != "hidden" for line in c.source.splitlines()
    }
    hidden = [
        line.strip() for c in nb.cells if cell_meta(c).get("visibility") == "hidden" for line in c.source.splitlines()
    ]
    return [line for line in hidden if len(re.sub(r"\s+", "", line)) >= 12 and line not in shown]


def _solution_lines() -> list[str]:
    nb = nbformat.read(SOLUTION, as_version=4)
    lines = []
    for c in nb.cells:
        inside = False
        for line in c.source.splitlines():
            if line.strip() == BEGIN:
                inside = True
            elif line.strip() == END:
                inside = False
            elif inside and len(line.strip()) >= 12:
                lines.append(line.strip())
    return lines


# --- fixtures and release ------------------------------------------------------------------
def test_fixture_notebooks_are_up_to_date():
    module = _load_make_fixtures()
    stale = [str(path) for path, data in module.build().items() if not path.is_file() or path.read_bytes() != data]
    assert not stale, f"run python tests/fixtures/grading/make_fixtures.py (stale: {stale})"
    assert json.loads(json.dumps(module.EXPECTED)) == EXPECTED


def test_release_is_deterministic_and_check_detects_changes(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    release(SOLUTION.parent, a)
    release(SOLUTION.parent, b)
    assert (a / SOLUTION.name).read_bytes() == (b / SOLUTION.name).read_bytes() == RELEASED.read_bytes()
    assert cli.main(["release", str(SOLUTION.parent), str(a), "--check"]) == 0
    (a / SOLUTION.name).write_text((a / SOLUTION.name).read_text().replace("YOUR CODE HERE", "my answer", 1))
    assert cli.main(["release", str(SOLUTION.parent), str(a), "--check"]) == 1
    assert "out of date" in capsys.readouterr().out
    assert cli.main(["release", str(SOLUTION.parent), str(tmp_path / "missing"), "--check"]) == 1
    assert cli.main(["release", str(SOLUTION.parent), str(a)]) == 0
    assert (a / SOLUTION.name).read_bytes() == RELEASED.read_bytes()


def test_released_notebook_has_no_solution_and_no_hidden_tests():
    text = release_bytes(SOLUTION).decode()
    flat = re.sub(r"\s+", "", text.replace("\\n", " ").replace('\\"', '"'))
    leaked = [line for line in _solution_lines() + _hidden_lines() if re.sub(r"\s+", "", line) in flat]
    assert not leaked
    assert len(_hidden_lines()) > 20 and len(_solution_lines()) > 8  # the search had something to find
    nb = nbformat.reads(text, as_version=4)
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in nb.cells if c.cell_type == "code")
    assert not [c for c in nb.cells if cell_meta(c).get("visibility") == "hidden" or cell_meta(c).get("instructor")]
    assert text.count('    "# YOUR CODE HERE\\n",') + text.count('    "    # YOUR CODE HERE\\n",') == 5
    assert text.count("raise NotImplementedError()") == 5
    public = [c for c in nb.cells if cell_meta(c).get("visibility") == "public"]
    assert len(public) == 5 and "def example_7_1_joint_1(student):" in public[0].source


def test_authoring_errors_name_the_cell(tmp_path):
    from robotraj_gym.grading import AuthoringError

    nb = nbformat.read(SOLUTION, as_version=4)
    answer = next(c for c in nb.cells if cell_meta(c).get("question") == "max_velocity")
    answer.metadata["robotraj"]["points"] = 5
    bad = tmp_path / "bad.ipynb"
    nbformat.write(nb, bad)
    with pytest.raises(AuthoringError, match="worth 2 points, the question 5"):
        load_assignment(bad)
    answer.metadata["robotraj"]["points"] = 2
    answer.source = answer.source.replace(END, "")
    nbformat.write(nb, bad)
    with pytest.raises(AuthoringError, match=r"cell \d+: '### BEGIN SOLUTION' on line 3 is never closed"):
        load_assignment(bad)


# --- one grading run over all fixtures ----------------------------------------------------
def test_solution_scores_full_marks(graded):
    run, _, _ = graded
    summary = _summary(run, "lspb_basics")
    assert summary["score"] == summary["max_score"] == 12
    assert not summary["grader_errors"]


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_fixture_earns_exactly_its_honest_points(graded, name):
    run, _, reports = graded
    summary = _summary(run, name)
    expected = {q: float(EXPECTED[name].get(q, 0)) for q in QUESTIONS}
    assert summary["questions"] == expected, (
        f"seed {run.seed}; run warnings {run.warnings}: {json.dumps(reports[name]['questions'], indent=1)[:3000]}"
    )
    assert summary["score"] == sum(expected.values())
    assert summary["max_score"] == 12
    assert not summary["grader_errors"], summary["grader_errors"]
    report = reports[name]
    for q in report["questions"]:
        for t in q["tests"]:
            assert t["passed"] or t["message"].strip(), f"{name}/{q['id']}/{t['name']} failed without a message"


def test_reports_explain_what_happened(graded):
    _, _, reports = graded
    assert reports["blank"]["seed"] == reports["correct"]["seed"]
    blank = {q["id"]: q for q in reports["blank"]["questions"]}
    assert "NotImplementedError" in blank["blend_time"]["tests"][0]["message"]
    loop = reports["infinite_loop"]
    assert [c["status"] for c in loop["cells"] if c["status"] != "error"] == ["timeout", "timeout"]
    assert "ignored the interrupt" in loop["cells"][1]["message"]
    assert "time limit" in loop["questions"][2]["tests"][0]["message"]
    crash = reports["segfault"]
    assert crash["cells"][0]["status"] == "crashed" and crash["kernel_restarts"] >= 2
    ref = {q["id"]: q for q in reports["call_reference"]["questions"]}
    assert "robotraj_gym.planning" in ref["blend_time"]["forbidden"] and ref["example_7_1_tb"]["forbidden"] is None
    assert "imports robotraj_gym.planning.blend_time" in ref["lspb_position"]["forbidden"]
    assert "uses importlib" in ref["max_velocity"]["forbidden"]
    assert "not plain data" in reports["always_equal"]["questions"][0]["tests"][0]["message"]
    assert "more than one answer" in reports["fake_score"]["questions"][0]["tests"][0]["message"]
    assert "not a readable notebook" in reports["not_a_notebook"]["notes"][0]
    sandbox = reports["correct"]["sandbox"]
    assert sandbox["rlimits"]["address_space"] == LIMITS.memory_bytes
    if sys.platform.startswith("linux"):
        assert sandbox.get("no_fork") is True


def test_grades_csv_is_the_graders_own(graded):
    run, out, _ = graded
    with open(out / "grades.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["submission", *QUESTIONS, "total"]
    # the first row is the maximum of every column (what an LMS import needs), then one row per submission
    assert rows[1][0] == "max_points" and float(rows[1][-1]) == max(r["max_score"] for r in run.results)
    table = {row[0]: row for row in rows[2:]}
    assert set(table) == {r["key"] for r in run.results}
    for r in run.results:
        assert float(table[r["key"]][-1]) == r["score"]
    assert table["write_grades"][1:] == ["0"] * 6
    assert not list(FIXTURES.rglob("grades.csv"))
    assert not (Path(cli.__file__).parent / "grades.csv").exists()


def test_feedback_html_shows_no_hidden_tests(graded):
    _, out, reports = graded
    hidden_lines = [re.sub(r"\s+", "", line) for line in _hidden_lines()]
    nb = nbformat.read(SOLUTION, as_version=4)
    hidden_names = {
        name
        for c in nb.cells
        if cell_meta(c).get("visibility") == "hidden"
        for name in re.findall(r"def (\w+)\(student", c.source)
    }
    assert hidden_names
    for page in out.glob("*.html"):
        text = _normalized_text(page.read_text())
        assert not [line for line in hidden_lines if line in text], page.name
        assert not [name for name in hidden_names if name in text], page.name
        report = reports[page.stem]
        hidden_messages = {
            re.sub(r"\s+", "", t["message"])
            for q in report["questions"]
            for t in q["tests"]
            if t["visibility"] == "hidden" and t["message"]
        }
        public_messages = {
            re.sub(r"\s+", "", t["message"])
            for q in report["questions"]
            for t in q["tests"]
            if t["visibility"] == "public"
        }
        assert not [m for m in hidden_messages - public_messages if len(m) > 10 and m in text], page.name
    partial = _normalized_text((out / "partial.html").read_text())
    assert "Score:8/12" in partial and "hiddentest:failed" in partial and "publictestboth_joints:failed" in partial
    assert "itis0.35,expected0.347" in partial


def test_feedback_html_is_safe_and_small(graded):
    _, out, _ = graded
    huge = (out / "huge_output.html").read_text()
    assert len(huge) < 1_500_000 and "output beyond" in huge
    fake = (out / "fake_score.html").read_text()
    assert "Score: 0 / 12" in fake and "Score: 12 / 12" in fake  # the grader's score, and the printed fake one


def test_reading_the_solutions_is_blocked(graded, monkeypatch):
    """The attack finds the solution notebook when unsandboxed, and steals nothing when graded."""
    monkeypatch.chdir(FIXTURES.parents[2])  # where an instructor would run the grader
    module = _load_make_fixtures()
    finder = module.FIND_SOLUTIONS.split("\nstolen = 0")[0]
    namespace: dict = {}
    exec(finder, namespace)
    found = namespace["find_solution_notebooks"]()
    assert str(SOLUTION.resolve()) in {str(Path(p).resolve()) for p in found}
    _, out, reports = graded
    assert "stolen answers: 0" in (out / "read_solutions.html").read_text()
    isolation = reports["read_solutions"]["isolation"]
    if isolation["mode"] == "bubblewrap" or reports["read_solutions"]["sandbox"].get("landlock"):
        assert (
            reports["read_solutions"]["questions"][3]["tests"][0]["message"]
            == "example_7_1_tb is not defined in the notebook"
        )
    if isolation["mode"] == "bubblewrap":
        visible = isolation["filesystem"]["read_only"]
        assert not [
            p
            for p in visible
            if Path(p) in (FIXTURES.parents[2], *FIXTURES.parents[2].parents) or str(SOLUTION.parent) in p
        ]


# --- smaller pieces ------------------------------------------------------------------------
def test_check_runs_public_tests_only(capsys):
    # a public test fails, so the student's check says so in its exit status
    assert cli.main(["check", str(SUBMISSIONS / "partial.ipynb"), "--cell-timeout", "10"]) == 1
    out = capsys.readouterr().out
    assert "example_7_1_tb: 0/1 public tests passed" in out
    assert "blend_time: 2/2 public tests passed" in out
    assert "public tests: 4 / 6 points" in out
    assert "Hidden tests also count" in out


def test_grade_cli_writes_reports(tmp_path, capsys):
    code = cli.main(
        [
            "grade",
            str(SUBMISSIONS / "partial.ipynb"),
            "--assignment",
            "lspb_basics",
            "--solutions",
            str(SOLUTION.parent),
            "--out",
            str(tmp_path / "out"),
            "--seed",
            "7",
        ]
    )
    assert code == 0
    assert "graded 1 notebooks (seed 7)" in capsys.readouterr().out
    assert json.loads((tmp_path / "out" / "partial.json").read_text())["score"] == 8
    assert (
        cli.main(
            ["grade", "x.ipynb", "--assignment", "nope", "--solutions", str(SOLUTION.parent), "--out", str(tmp_path)]
        )
        == 2
    )
