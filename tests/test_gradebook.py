"""The gradebook: roster mapping, late penalty arithmetic, grades.csv's max-points row, LMS exports.

Synthetic reports stand in for graded submissions (no kernels): what is
tested here is the arithmetic and the file formats, compared with a sample
of each LMS's documented import columns.
"""

from __future__ import annotations

import csv
import io
import json
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robotraj_gym import cli
from robotraj_gym.grading import gradebook
from robotraj_gym.grading.gradebook import GradebookError, LatePolicy, Manifest, PendingReviewError
from robotraj_gym.validation import InvalidArgumentError

UTC = timezone.utc
DEADLINE = datetime(2025, 3, 14, 23, 59, tzinfo=UTC)
QUESTIONS = [
    {"id": "blend", "title": "Blend", "points": 4.0, "manual": False, "rubric": "", "rubric_items": []},
    {"id": "misprint", "title": "Misprint", "points": 2.0, "manual": True, "rubric": "eq. 7.7", "rubric_items": []},
]

# What each LMS documents for its CSV import (the first row of a file it accepts).
CANVAS_HEADER = ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]  # then one column per assignment
MOODLE_USER_FIELDS = {"ID number", "Email address", "Username"}  # "Identify user by" choices of Import grades: CSV


# --- late policy ------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "late_by, days, fraction",
    [
        (timedelta(0), 0, 0.0),
        (-timedelta(days=3), 0, 0.0),
        (timedelta(seconds=1), 1, 0.1),
        (timedelta(days=1), 1, 0.1),
        (timedelta(days=1, seconds=1), 2, 0.2),
        (timedelta(days=9, hours=5), 10, 1.0),
        (timedelta(days=30), 30, 1.0),
    ],
)
def test_late_penalty_counts_started_days_and_is_capped(late_by, days, fraction):
    policy = LatePolicy(DEADLINE, 0.1)
    assert policy.days_late(DEADLINE + late_by) == days
    assert policy.fraction(DEADLINE + late_by) == pytest.approx(fraction)


@given(st.floats(0, 1), st.floats(0, 1), st.integers(-5 * 86400, 40 * 86400))
def test_late_fraction_is_within_zero_and_the_cap(rate, cap, seconds):
    f = LatePolicy(DEADLINE, rate, cap).fraction(DEADLINE + timedelta(seconds=seconds))
    assert 0.0 <= f <= cap
    assert (f == 0.0) == (seconds <= 0 or rate == 0.0 or cap == 0.0)


def test_bad_late_policy_is_a_typed_error():
    with pytest.raises(InvalidArgumentError, match=r"late_penalty .* must be in \[0, 1\], got 1.5"):
        LatePolicy(DEADLINE, 1.5)
    with pytest.raises(GradebookError, match="not an ISO 8601 time"):
        gradebook.parse_time("next friday", "--deadline")
    assert gradebook.parse_time("2025-03-14T23:59", "x").tzinfo is not None  # naive: local time


def _report(key, blend, misprint=None, comment="", student=None, late=None):
    return {
        "key": key,
        "score": blend,
        "max_score": 4.0,
        "student": student,
        "questions": [
            {"id": "blend", "title": "Blend", "max_points": 4.0, "points": blend, "tests": []},
            {"id": "misprint", "title": "Misprint", "max_points": 2.0, "points": 0.0, "tests": []},
        ],
        "_review": {} if misprint is None else {"misprint": {"points": misprint, "comment": comment}},
        "_late": late,
    }


def test_merge_adds_reviews_and_the_late_penalty():
    late = gradebook.late_entry(LatePolicy(DEADLINE, 0.25), DEADLINE + timedelta(hours=30))
    r = _report("a", 3.0, misprint=1.0, late=late)
    grade = gradebook.merge(r, QUESTIONS, r["_review"], r["_late"])
    assert late["days_late"] == 2 and late["penalty_fraction"] == 0.5
    assert grade == {
        "automatic": 3.0, "automatic_max": 4.0, "manual": 1.0, "manual_max": 2.0, "pending": 0.0,
        "late_penalty": 2.0, "total": 2.0, "max": 6.0, "complete": True,
    }  # fmt: skip
    assert r["score"] == 3.0  # the automatic score stays what the tests gave
    pending = _report("b", 4.0)
    assert gradebook.merge(pending, QUESTIONS, {}, None)["pending"] == 2.0
    assert pending["questions"][1]["status"] == "pending"


# --- roster -----------------------------------------------------------------------------------
def _roster(tmp_path: Path) -> Path:
    path = tmp_path / "roster.csv"
    path.write_text(
        "student_id,name,email,sis_user_id,sis_login_id,section,canvas_id\n"
        's001,"Doe, Jane",jane@uni.edu,SIS001,jdoe,A,101\n'
        's002,"Roe, Rick",rick@uni.edu,SIS002,rroe,B,102\n'
        's003,"Poe, Pat",pat@uni.edu,SIS003,ppoe,A,103\n'
    )
    return path


def test_roster_maps_files_with_a_regex(tmp_path):
    roster = gradebook.load_roster(_roster(tmp_path))
    paths = [
        Path("subs/s001_03_lspb.ipynb"),
        Path("subs/s002_03_lspb.ipynb"),
        Path("subs/s002_03_lspb_v2.ipynb"),
        Path("subs/x999_03_lspb.ipynb"),
        Path("subs/notes.ipynb"),
    ]
    keys = [p.stem for p in paths]
    found, warnings = gradebook.identify(paths, keys, roster, r"(?P<student_id>[sx]\d{3})_03_lspb")
    assert found["s001_03_lspb"]["name"] == "Doe, Jane" and found["s002_03_lspb_v2"]["student_id"] == "s002"
    assert found["x999_03_lspb"] == {"student_id": "x999", "name": ""} and found["notes"] is None
    assert any("'x999' is not in the roster" in w for w in warnings)
    assert any("does not match" in w and "notes.ipynb" in w for w in warnings)
    assert any("student s002 has 2 submissions" in w for w in warnings)
    # folders count too (Moodle's download: one folder per student)
    moodle = [Path("dl/Jane Doe_s001_assignsubmission_file_/03_lspb.ipynb")]
    found, _ = gradebook.identify(moodle, ["03_lspb"], roster, r"_(?P<student_id>s\d+)_assignsubmission_file_/")
    assert found["03_lspb"]["email"] == "jane@uni.edu"


def test_bad_rosters_and_regexes_are_named(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("id,name\n1,a\n")
    with pytest.raises(GradebookError, match="needs a 'student_id' column"):
        gradebook.load_roster(bad)
    bad.write_text("student_id,name\ns1,a\ns1,b\n")
    with pytest.raises(GradebookError, match="line 3: student_id 's1' appears twice"):
        gradebook.load_roster(bad)
    with pytest.raises(GradebookError, match=r"needs a named group \(\?P<student_id>"):
        gradebook.compile_file_regex(r"(\w+)\.ipynb")


def test_timestamps_file_and_mtimes(tmp_path):
    a, b = tmp_path / "a.ipynb", tmp_path / "b.ipynb"
    a.write_text("{}")
    b.write_text("{}")
    stamps = tmp_path / "times.csv"
    stamps.write_text("submission,timestamp\na.ipynb,2025-03-15T10:00:00+00:00\nb,2025-03-14T12:00:00+00:00\n")
    times = gradebook.submission_times([a, b], ["a", "b"], gradebook.read_timestamps(stamps))
    assert times["a"] == datetime(2025, 3, 15, 10, tzinfo=UTC) and times["b"].day == 14
    mtimes = gradebook.submission_times([a], ["a"], None)
    assert abs(mtimes["a"].timestamp() - a.stat().st_mtime) < 1e-3
    stamps.write_text("submission,timestamp\nb,2025-03-14T12:00:00\n")
    with pytest.raises(GradebookError, match=r"no row for submission .*a\.ipynb"):
        gradebook.submission_times([a, b], ["a", "b"], gradebook.read_timestamps(stamps))


# --- grades.csv and the exports ---------------------------------------------------------------
@pytest.fixture
def grades_dir(tmp_path):
    out = tmp_path / "grades"
    out.mkdir()
    roster = list(gradebook.load_roster(_roster(tmp_path)).values())
    policy = LatePolicy(DEADLINE, 0.1)
    reports = {
        "s001": _report("s001", 4.0, 2.0, "good", roster[0], gradebook.late_entry(policy, DEADLINE)),
        "s002": _report("s002", 3.0, 1.0, "", roster[1], gradebook.late_entry(policy, DEADLINE + timedelta(hours=2))),
    }
    for key, r in reports.items():
        gradebook.merge(r, QUESTIONS, r.pop("_review"), r.pop("_late"))
        gradebook.write_json(out / f"{key}.json", r)
    manifest = Manifest("03_lspb", QUESTIONS, sorted(reports), late=policy.to_dict(), roster=roster)
    manifest.save(out)
    gradebook.write_grades_csv(out, manifest, gradebook.load_reports(out, manifest))
    return out


def _read(path: Path) -> list[list[str]]:
    return list(csv.reader(io.StringIO(path.read_text())))


def test_grades_csv_has_a_max_points_row_and_students(grades_dir):
    rows = _read(grades_dir / "grades.csv")
    assert rows[0] == ["submission", "student_id", "name", "blend", "misprint", "automatic", "manual", "pending",
                       "days_late", "late_penalty", "total"]  # fmt: skip
    assert rows[1] == ["max_points", "", "", "4", "2", "4", "2", "", "", "", "6"]
    assert rows[2] == ["s001", "s001", "Doe, Jane", "4", "2", "4", "2", "0", "0", "0", "6"]
    assert rows[3] == ["s002", "s002", "Roe, Rick", "3", "1", "3", "1", "0", "1", "0.4", "3.6"]


def test_canvas_export_matches_the_gradebook_import_columns(grades_dir):
    path = gradebook.export(grades_dir, "canvas", title="LSPB (03)")
    rows = _read(path)
    assert rows[0][: len(CANVAS_HEADER)] == CANVAS_HEADER and rows[0][-1] == "LSPB (03)"
    assert rows[1][0].strip() == "Points Possible" and rows[1][-1] == "6"
    assert rows[2] == ["Doe, Jane", "101", "SIS001", "jdoe", "A", "6"]
    assert rows[3] == ["Roe, Rick", "102", "SIS002", "rroe", "B", "3.6"]
    assert rows[4] == ["Poe, Pat", "103", "SIS003", "ppoe", "A", ""]  # no submission: blank, no change in Canvas


def test_moodle_export_has_a_user_field_a_grade_and_feedback(grades_dir, capsys):
    assert cli.main(["export", str(grades_dir), "--format", "moodle"]) == 0
    rows = _read(grades_dir / "export-moodle.csv")
    assert MOODLE_USER_FIELDS & set(rows[0]) and rows[0][3:] == ["03_lspb", "Feedback"]
    table = {r[0]: r for r in rows[1:]}
    assert table["s001"][1:4] == ["jane@uni.edu", "Doe, Jane", "6"]
    assert table["s002"][3] == "3.6" and "late 1 day(s): -0.4" in table["s002"][4]
    assert table["s003"][3] == ""
    assert "wrote" in capsys.readouterr().out


def test_plain_csv_export_and_pending_reviews_refuse(grades_dir, capsys):
    rows = _read(gradebook.export(grades_dir, "csv"))
    assert rows[0] == ["student_id", "name", "submission", "total", "max_points"]
    assert rows[1] == ["s001", "Doe, Jane", "s001", "6", "6"]
    report = json.loads((grades_dir / "s002.json").read_text())
    report["questions"][1]["status"] = "pending"
    gradebook.write_json(grades_dir / "s002.json", report)
    with pytest.raises(PendingReviewError, match="1 written answer is not reviewed yet \\(s002/misprint\\)"):
        gradebook.export(grades_dir, "canvas")
    assert cli.main(["export", str(grades_dir), "--format", "canvas"]) == 2
    assert "--allow-pending" in capsys.readouterr().err
    assert gradebook.export(grades_dir, "canvas", allow_pending=True).is_file()
    with pytest.raises(InvalidArgumentError, match="format must be one of"):
        gradebook.export(grades_dir, "blackboard")
    with pytest.raises(GradebookError, match=r"holds no grading\.json"):
        gradebook.export(grades_dir / "missing", "csv")
