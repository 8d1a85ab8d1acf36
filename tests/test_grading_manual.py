"""Written (manually graded) questions: authoring, pending in grade, scriptable review, merged totals,
a regrade that keeps the review, feedback with the comment, and another assignment's notebook refused."""

from __future__ import annotations

import copy
import csv
import json
import re
import shutil
import sys
from pathlib import Path

import nbformat
import pytest
from conftest import grade_sandbox_options

from robotraj_gym import cli
from robotraj_gym.grading import AuthoringError, load_assignment
from robotraj_gym.grading.authoring import load_assignment_lenient
from robotraj_gym.grading.feedback import feedback_html, render_markdown
from robotraj_gym.grading.gradebook import question_entries
from robotraj_gym.grading.releaser import release_bytes
from robotraj_gym.grading.runner import QuestionResult, SubmissionResult
from robotraj_gym.grading.runner import TestResult as _TestResult
from robotraj_gym.validation import InvalidArgumentError

sys.path.insert(0, str(Path(__file__).parent / "fixtures" / "grading" / "written"))
import make_written

ROOT = Path(__file__).resolve().parent.parent


def _write(nb, tmp_path: Path) -> Path:
    path = tmp_path / "written.ipynb"
    nbformat.write(nb, path)
    return path


def _manual_cell(nb, qid: str):
    return next(c for c in nb.cells if c.metadata.get("robotraj", {}).get("question") == qid)


# --- authoring ------------------------------------------------------------------------------
def test_manual_questions_parse_with_rubric_and_no_tests(tmp_path):
    a = load_assignment(_write(make_written.solution(), tmp_path))
    why = a.question("why")
    assert why.manual and why.points == 2 and not why.test_cells
    assert [i.points for i in why.rubric_items] == [1, 1] and "$2x - x = x$" in why.rubric
    assert (a.automatic_points, a.manual_points, a.max_points) == (2, 3, 5)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: m.pop("rubric"), "needs a rubric"),
        (lambda m: m.update(rubric_items=[{"text": "x", "points": 1}]), "rubric items of 'why' are worth 1 points"),
        (lambda m: m.update(rubric_items=[{"text": "x"}]), "rubric_items of 'why' must be a list"),
        (lambda m: m.update(manual="yes"), "belong to a question with manual: true"),
        (lambda m: m.update(forbid=["numpy"]), "forbid has no effect"),
    ],
)
def test_bad_manual_metadata_is_an_authoring_error(tmp_path, change, message):
    nb = make_written.solution()
    change(_manual_cell(nb, "why").metadata["robotraj"])
    with pytest.raises(AuthoringError, match=message):
        load_assignment(_write(nb, tmp_path))


def test_a_manual_question_with_tests_is_refused(tmp_path):
    nb = make_written.solution()
    nb.cells.append(
        nbformat.v4.new_code_cell(
            "@test(points=2)\ndef t(student):\n    pass",
            metadata={"robotraj": {"tests": "why", "visibility": "hidden"}},
        )
    )
    with pytest.raises(AuthoringError, match=r"'why' is manual .* and has tests"):
        load_assignment(_write(nb, tmp_path))


@pytest.mark.slow  # loads six course notebooks, whose test cells import the simulator
def test_course_notebooks_ask_graded_written_questions():
    expected = {
        "01_joint_vs_cartesian": {"joint_space_default"},
        "02_polynomials": {"jump_explained"},
        "03_lspb": {"misprint", "feasibility_derivation"},
        "04_via_points": {"via_miss_explained"},
        "05_servo_loop": {"tracking_explained"},
        "06_cartesian_lspb": {"plan_choice"},
    }
    for name, ids in expected.items():
        a = load_assignment(ROOT / "solutions" / f"{name}.ipynb")
        manual = {q.id: q for q in a.questions if q.manual}
        assert set(manual) == ids, name
        for q in manual.values():
            assert q.rubric and q.rubric_items and sum(i.points for i in q.rubric_items) == q.points, (name, q.id)
        released = nbformat.read(ROOT / "assignments" / f"{name}.ipynb", as_version=4)
        answers = [c for c in released.cells if c.metadata.get("robotraj", {}).get("question") in ids]
        assert answers and all("YOUR ANSWER HERE" in c.source for c in answers), name
        assert not any({"rubric", "rubric_items"} & set(c.metadata["robotraj"]) for c in answers), name


def test_student_copy_leaves_rubrics_out_and_still_loads(tmp_path):
    solution = _write(make_written.solution(), tmp_path)
    copy = tmp_path / "student.ipynb"
    copy.write_bytes(release_bytes(solution))
    text = copy.read_text()
    assert "rubric" not in text and "doubling keeps the sign" not in text and "$2x - x = x$" not in text
    released = nbformat.read(copy, as_version=4)
    assert _manual_cell(released, "why").metadata["robotraj"] == {
        "question": "why",
        "points": 2,
        "title": "When is $2x > x$?",
        "manual": True,
    }
    student = load_assignment_lenient(copy)  # what `robotraj check` reads
    assert [(q.id, q.manual, q.points, q.rubric) for q in student.questions if q.manual] == [
        ("why", True, 2.0, ""),
        ("derive", True, 1.0, ""),
    ]
    with pytest.raises(AuthoringError, match=r"student\.ipynb, cell 6: manual question 'why' needs a rubric"):
        load_assignment(copy)  # strict (an instructor's notebook) keeps needing one; cell 6: the hidden test is gone
    manifest = question_entries(load_assignment(solution))  # grade's view: from the solution
    assert {q["id"]: len(q["rubric_items"]) for q in manifest if q["manual"]} == {"why": 2, "derive": 0}


def test_authoring_errors_count_cells_from_1(tmp_path):
    nb = make_written.solution()
    nb.cells[3].metadata["robotraj"]["colour"] = "red"  # the fourth cell in Jupyter
    with pytest.raises(AuthoringError, match=r"^written\.ipynb, cell 4: unknown keys \['colour'\]"):
        load_assignment(_write(nb, tmp_path))


# --- feedback math, without a kernel ----------------------------------------------------------
def test_markdown_math_is_escaped_exactly_once():
    out = render_markdown("When $l_2 < l_1$ & $a > b$: <script>alert(1)</script> [x](javascript:alert(1))")
    assert r"\(l_2 &lt; l_1\)" in out and r"\(a &gt; b\)" in out and "&amp;lt;" not in out
    assert "<script>" not in out and "javascript:" not in out
    assert "&amp;" in out  # the ampersand of the text, escaped once


def test_feedback_page_is_offline_and_says_points_properly():
    r = SubmissionResult("x.ipynb", "x", "written", 1, 1.0, score=1.0)
    r.questions = [QuestionResult("double", "Doubling $x < 2x$", 1.0, points=1.0)]
    nb = make_written.solution()
    page = feedback_html(r, nb)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)  # nothing loaded from elsewhere
    assert "mathjax" not in page.lower()
    assert "katex.render" in page and "data:font/woff2;base64," in page
    assert "(1 / 1 point)" in page and "1 points" not in page
    assert r"\(l_2 &lt; l_1\)" in page and r"\(x &lt; 2x\)" in page  # the notebook's text and the title
    assert '<td class="pts">1 / 1</td>' in page


def test_feedback_leaves_out_test_and_setup_cells():
    nb = make_written.solution()
    setup_source = "SETUP_ONLY_HELPER = 'setup-cell-marker'"
    nb.cells.insert(3, nbformat.v4.new_code_cell(setup_source, metadata=_meta_setup("double")))
    nb.cells.insert(0, nbformat.v4.new_code_cell("NOTEBOOK_SETUP = 1", metadata=_meta_setup(True)))
    r = SubmissionResult("x.ipynb", "x", "written", 1, 2.0, score=2.0)
    r.questions = [QuestionResult("double", "Doubling", 2.0, points=2.0)]
    page = feedback_html(r, nb)
    assert "setup-cell-marker" not in page and "NOTEBOOK_SETUP" not in page
    assert "double(2)" not in page and "doubles" not in page  # the test cells' messages: no test cell shown
    assert ">double</span>" in page and "nothing changes" in page  # the student's own cells are there


def _meta_setup(scope) -> dict:
    return {"robotraj": {"test_setup": scope, "visibility": "public"}}


def test_feedback_labels_a_crashing_test_as_a_grader_error():
    r = SubmissionResult("x.ipynb", "x", "written", 1, 3.0, score=0.0)
    crashed = _TestResult("two", "public", 1.0, message="grader error: the test itself failed (IndexError); not yours")
    crashed.grader_error = True
    hidden = _TestResult("many", "hidden", 1.0, message="grader error: secret detail of the hidden test")
    hidden.grader_error = True
    failed = _TestResult("three", "public", 1.0, message="double(3) is 0, not 6")
    r.questions = [QuestionResult("double", "Doubling", 3.0, tests=[crashed, hidden, failed])]
    page = feedback_html(r, make_written.solution())
    rows = re.findall(r"<tr[^>]*><td>([^<]*)</td>", page)
    assert "public test two: grader error" in rows and "hidden test: grader error" in rows
    assert "public test three: failed" in rows  # a real failure keeps its word
    assert not any("two: failed" in row or row == "hidden test: failed" for row in rows)
    assert page.count('class="grader-error"') == 2 and re.search("the grader(&#x27;|')s mistake, not yours", page)
    assert "secret detail" not in page  # a hidden test's message stays hidden


# --- end to end: grade, review, regrade ------------------------------------------------------
@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The written assignment graded through the command line, with a roster, a deadline and timestamps."""
    folder = tmp_path_factory.mktemp("written")
    paths = make_written.build(folder)
    other = nbformat.read(ROOT / "assignments" / "02_polynomials.ipynb", as_version=4)
    nbformat.write(other, paths["submissions"] / "wrong.ipynb")
    roster = folder / "roster.csv"
    roster.write_text(
        "student_id,name,email\nfull,Fay Full,f@u.edu\npartial,Pat Partial,p@u.edu\nblank,Bo Blank,b@u.edu\n"
    )
    stamps = folder / "times.csv"
    stamps.write_text(
        "submission,timestamp\nfull.ipynb,2025-03-14T20:00+00:00\npartial.ipynb,2025-03-15T08:00+00:00\n"
        "blank.ipynb,2025-03-14T10:00+00:00\nwrong.ipynb,2025-03-14T10:00+00:00\n"
    )
    out = folder / "out"
    unsafe = ["--unsafe-sandbox"] if grade_sandbox_options().get("unsafe_sandbox") else []
    argv = ["grade", str(paths["submissions"]), "--assignment", str(paths["solution"]), "--out", str(out),
            "--jobs", "2", "--roster", str(roster), "--deadline", "2025-03-14T23:59+00:00",
            "--late-penalty", "0.1", "--timestamps", str(stamps), *unsafe]  # fmt: skip
    code = cli.main(argv)
    return paths, out, code


def _rows(out: Path) -> dict[str, dict]:
    with open(out / "grades.csv", newline="") as f:
        return {r["submission"]: r for r in csv.DictReader(f)}


@pytest.mark.slow
def test_grade_marks_written_answers_pending(written):
    _, out, code = written
    assert code == 1  # the notebook of another assignment
    full = json.loads((out / "full.json").read_text())
    assert full["score"] == full["max_score"] == 2  # the automatic points, as before
    assert full["grade"] == {
        "automatic": 2.0,
        "automatic_max": 2.0,
        "manual": 0.0,
        "manual_max": 3.0,
        "pending": 3.0,
        "late_penalty": 0.0,
        "total": 2.0,
        "max": 5.0,
        "complete": False,
    }
    rows = _rows(out)
    assert rows["max_points"] == {
        "submission": "max_points", "student_id": "", "name": "", "double": "2", "why": "2", "derive": "1",
        "automatic": "2", "manual": "3", "pending": "", "days_late": "", "late_penalty": "", "total": "5",
    }  # fmt: skip
    partial = rows["partial"]
    assert (partial["student_id"], partial["name"], partial["why"], partial["pending"]) == (
        "partial",
        "Pat Partial",
        "pending",
        "3",
    )
    assert (partial["days_late"], partial["late_penalty"], partial["total"]) == ("1", "0.1", "0.9")  # 1 - 10 %
    assert rows["full"]["days_late"] == "0" and rows["full"]["total"] == "2"
    report = json.loads((out / "partial.json").read_text())
    why = next(q for q in report["questions"] if q["id"] == "why")
    assert why["status"] == "pending" and why["manual"] and why["rubric_items"][0]["points"] == 1
    assert "pending review" in (out / "partial.html").read_text()


@pytest.mark.slow
def test_another_assignments_notebook_is_a_clear_error(written):
    _, out, _ = written
    report = json.loads((out / "wrong.json").read_text())
    assert report["score"] == 0 and "not 'written'" in report["notes"][0]
    assert "not 'written': not graded" in (out / "wrong.html").read_text()


@pytest.mark.slow
def test_scriptable_review_merges_and_regrade_keeps_it(written, tmp_path, capsys):
    paths, out, _ = written
    out2 = tmp_path / "out"
    shutil.copytree(out, out2)
    assert cli.main(["review", str(out2), "--submission", "partial", "--question", "why", "--points", "1.5",
                     "--comment", "Only $x > 0$ & no <b>negative</b> case."]) == 0  # fmt: skip
    assert "1 of 8 written answers reviewed" in capsys.readouterr().out
    assert cli.main(["review", str(out2), "--submission", "partial", "--question", "derive", "--points", "1"]) == 0
    rows = _rows(out2)
    assert (rows["partial"]["why"], rows["partial"]["manual"], rows["partial"]["pending"]) == ("1.5", "2.5", "0")
    assert rows["partial"]["total"] == "3.15"  # (1 + 2.5) points, 10 % off for one day late
    report = json.loads((out2 / "partial.json").read_text())
    assert report["grade"]["total"] == 3.15 and report["grade"]["complete"] is True
    assert report["late"]["days_late"] == 1 and report["student"]["name"] == "Pat Partial"
    why = next(q for q in report["questions"] if q["id"] == "why")
    assert (why["status"], why["points"], why["comment"]) == (
        "reviewed",
        1.5,
        "Only $x > 0$ & no <b>negative</b> case.",
    )
    page = (out2 / "partial.html").read_text()
    assert "Written answer, graded by hand:" in page and r"\(x &gt; 0\)" in page
    assert "1 day after the deadline" in page and "late penalty 10%" in page and "Pat Partial" in page
    assert "&lt;b&gt;negative&lt;/b&gt;" in page and "<b>negative</b>" not in page  # the comment's HTML is text

    # typed errors with the numbers, nothing recorded
    for args, message in [
        (["--submission", "partial", "--question", "why", "--points", "2.5"], "must be in [0, 2], got 2.5"),
        (["--submission", "partal", "--question", "why", "--points", "1"], "did you mean 'partial'"),
        (["--submission", "partial", "--question", "double", "--points", "1"], "scored by its tests"),
        (["--submission", "partial", "--question", "nope", "--points", "1"], "one of 'why', 'derive'"),
    ]:
        assert cli.main(["review", str(out2), *args]) == 2
        assert message in capsys.readouterr().err
    from robotraj_gym.grading.review import record

    with pytest.raises(InvalidArgumentError) as info:
        record(out2, "partial", "why", -1)
    assert (info.value.argument, info.value.asked, info.value.nearest_feasible) == ("points", -1.0, 0.0)

    # a regrade into the same folder keeps every review
    from robotraj_gym.grading import grade

    grade([paths["submissions"] / "partial.ipynb"], paths["solution"], out2, progress=False, **grade_sandbox_options())
    again = json.loads((out2 / "partial.json").read_text())
    assert (again["grade"]["total"] == 3.5 and again["seed"] != report["seed"]) or again["grade"]["total"] == 3.5
    assert _rows(out2)["partial"]["why"] == "1.5"
    assert "Only" in (out2 / "partial.html").read_text()


@pytest.mark.slow
def test_concurrent_reviews_lose_nothing(written, tmp_path):
    import threading

    from robotraj_gym.grading.review import load_reviews, record

    _, out, _ = written
    out3 = tmp_path / "out"
    shutil.copytree(out, out3)
    jobs = [(k, q, p) for k in ("full", "partial", "blank") for q, p in (("why", 2), ("derive", 1))]
    threads = [threading.Thread(target=record, args=(out3, k, q, p), kwargs={"render": False}) for k, q, p in jobs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    saved = load_reviews(out3)
    assert sorted((k, q) for k in saved for q in saved[k]) == sorted((k, q) for k, q, _ in jobs)
    assert copy.deepcopy(saved)["full"]["why"]["points"] == 2
