"""The gradebook of one grading run: who submitted what, when, and what it is worth.

``robotraj grade --out DIR`` leaves in ``DIR``:

* ``grading.json`` (the *manifest*): the assignment's questions (points,
  titles, rubrics), the submissions' keys, the roster and the late policy;
* one ``KEY.json`` report per submission, whose ``grade`` entry is the
  merged result: automatic points, written (manual) points once reviewed,
  the pending points, the late penalty and the total;
* ``grades.csv``: a row of maximum points, then one row per submission.

Everything here is pure data handling (csv, json, datetime); the reviews
themselves live in ``review.json`` (:mod:`.review`).

Late policy: with a deadline and a penalty ``p`` per day, a submission
``d`` started days late (any part of a day counts as a whole day) loses
``min(cap, p * d)`` of the points it earned (automatic and written), so a
total is never negative. The submission time is the file's modification
time, or the row of a ``--timestamps`` CSV (``submission,timestamp``).
Times without a time zone are taken in the grader's local time zone.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import tempfile
from dataclasses import asdict, dataclass, field
from datetime import datetime
from pathlib import Path

from .. import validation

MANIFEST = "grading.json"
GRADES_CSV = "grades.csv"
CELLS_DIR = ".feedback"  # the sanitised cells of each submission (to re-render its feedback after review)
MAX_ROW = "max_points"  # the `submission` value of the grades.csv row of maximum points
EXPORT_FORMATS = ("canvas", "moodle", "csv")


class GradebookError(ValueError):
    """A roster, a timestamp file, a late policy or an export that cannot be used as given."""


# --- atomic files -----------------------------------------------------------------------------
def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``: readers see old or new, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, data) -> None:
    write_atomic(path, json.dumps(data, indent=1) + "\n")  # ASCII: a lone surrogate stays \\udXXX


# --- time and the late policy -----------------------------------------------------------------
def parse_time(text: str, what: str) -> datetime:
    """An ISO 8601 time (``2025-03-14T23:59``, ``2025-03-14 23:59:00+01:00``), aware; naive means local time."""
    try:
        moment = datetime.fromisoformat(str(text).strip())
    except ValueError:
        raise GradebookError(f"{what}: {text!r} is not an ISO 8601 time such as 2025-03-14T23:59") from None
    return moment if moment.tzinfo else moment.astimezone()


@dataclass(frozen=True)
class LatePolicy:
    """``penalty_per_day`` of the earned points per started day after ``deadline``, at most ``cap``."""

    deadline: datetime
    penalty_per_day: float
    cap: float = 1.0

    def __post_init__(self):
        validation.in_range("late_penalty", self.penalty_per_day, 0.0, 1.0, what="a fraction of the points per day")
        validation.in_range("late_cap", self.cap, 0.0, 1.0, what="the largest fraction a late penalty takes")

    def days_late(self, submitted: datetime) -> int:
        """Started days after the deadline (0 when on time; one second late is one day)."""
        over = (submitted - self.deadline).total_seconds()
        return 0 if over <= 0 else math.ceil(over / 86400.0)

    def fraction(self, submitted: datetime) -> float:
        return min(self.cap, self.penalty_per_day * self.days_late(submitted))

    def to_dict(self) -> dict:
        return {"deadline": self.deadline.isoformat(), "penalty_per_day": self.penalty_per_day, "cap": self.cap}

    @classmethod
    def from_dict(cls, data: dict | None) -> LatePolicy | None:
        if not data:
            return None
        return cls(parse_time(data["deadline"], "deadline"), float(data["penalty_per_day"]), float(data["cap"]))


def late_entry(policy: LatePolicy | None, submitted: datetime | None) -> dict | None:
    """The ``late`` entry of a report: when it came in, how late, and the fraction it loses."""
    if policy is None or submitted is None:
        return None
    return {
        "submitted": submitted.isoformat(timespec="seconds"),
        "deadline": policy.deadline.isoformat(timespec="seconds"),
        "days_late": policy.days_late(submitted),
        "penalty_fraction": policy.fraction(submitted),
    }


def read_timestamps(path: str | Path) -> dict[str, datetime]:
    """``submission,timestamp`` rows (submission: a file name, a path as given, or a stem) -> aware times."""
    rows = _read_csv(Path(path), "timestamps")
    if not rows or not {"submission", "timestamp"} <= set(rows[0]):
        raise GradebookError(f"timestamps {path}: needs the columns submission,timestamp")
    return {r["submission"].strip(): parse_time(r["timestamp"], f"timestamps {path}, {r['submission']}") for r in rows}


def submission_times(paths: list[Path], keys: list[str], timestamps: dict[str, datetime] | None) -> dict[str, datetime]:
    """When each submission came in: its row in ``timestamps`` (by path, file name, stem or key), else its mtime."""
    times = {}
    for path, key in zip(paths, keys, strict=True):
        given = timestamps or {}
        found = next((given[n] for n in (str(path), path.name, path.stem, key) if n in given), None)
        if timestamps is not None and found is None:
            raise GradebookError(f"timestamps: no row for submission {path} (give its file name in 'submission')")
        times[key] = found or datetime.fromtimestamp(path.stat().st_mtime).astimezone()
    return times


# --- the roster -------------------------------------------------------------------------------
ROSTER_ID = "student_id"
DEFAULT_FILE_REGEX = r"(?P<student_id>[^/\\]+?)\.ipynb$"


def _read_csv(path: Path, what: str) -> list[dict]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            return list(csv.DictReader(f))
    except OSError as exc:
        raise GradebookError(f"{what}: cannot read {path} ({exc.strerror})") from None


def load_roster(path: str | Path) -> dict[str, dict]:
    """``roster.csv``: a ``student_id`` column (required), ``name`` and any others (email, sis_user_id, section...)."""
    rows = _read_csv(Path(path), "roster")
    if not rows or ROSTER_ID not in rows[0]:
        raise GradebookError(
            f"roster {path}: needs a '{ROSTER_ID}' column (and usually 'name'), got {list(rows[0]) if rows else 'no rows'}"
        )
    roster: dict[str, dict] = {}
    for line, row in enumerate(rows, start=2):
        sid = (row.get(ROSTER_ID) or "").strip()
        if not sid:
            raise GradebookError(f"roster {path}, line {line}: empty {ROSTER_ID}")
        if sid in roster:
            raise GradebookError(f"roster {path}, line {line}: {ROSTER_ID} {sid!r} appears twice")
        roster[sid] = {k.strip(): (v or "").strip() for k, v in row.items() if k}
    return roster


def compile_file_regex(pattern: str) -> re.Pattern:
    try:
        regex = re.compile(pattern)
    except re.error as exc:
        raise GradebookError(f"file regex {pattern!r} does not compile: {exc}") from None
    if "student_id" not in regex.groupindex:
        raise GradebookError(f"file regex {pattern!r} needs a named group (?P<student_id>...)")
    return regex


def identify(
    paths: list[Path], keys: list[str], roster: dict[str, dict], pattern: str = DEFAULT_FILE_REGEX
) -> tuple[dict[str, dict | None], list[str]]:
    """Each submission's roster entry, found by ``re.search(pattern, path)`` (as nbgrader's zip_collect); warnings."""
    regex = compile_file_regex(pattern)
    found: dict[str, dict | None] = {}
    warnings: list[str] = []
    owners: dict[str, list[str]] = {}
    for path, key in zip(paths, keys, strict=True):
        match = regex.search(path.as_posix())
        if match is None:
            warnings.append(f"{path}: the file regex {pattern!r} does not match this path; no student assigned")
            found[key] = None
            continue
        sid = match.group("student_id")
        if sid not in roster:
            warnings.append(f"{path}: student_id {sid!r} is not in the roster")
            found[key] = {ROSTER_ID: sid, "name": ""}
            continue
        found[key] = dict(roster[sid])
        owners.setdefault(sid, []).append(key)
    for sid, several in owners.items():
        if len(several) > 1:
            warnings.append(
                f"student {sid} has {len(several)} submissions ({', '.join(several)}); exports use the latest"
            )
    return found, warnings


# --- the manifest and the merged grade --------------------------------------------------------
@dataclass
class Manifest:
    assignment: str
    questions: list[dict]  # id, title, points, manual, rubric, rubric_items
    keys: list[str]
    seed: int = 0
    late: dict | None = None  # LatePolicy.to_dict()
    roster: list[dict] | None = None  # every student of the roster, submitted or not
    warnings: list[str] = field(default_factory=list)

    @property
    def manual_ids(self) -> list[str]:
        return [q["id"] for q in self.questions if q["manual"]]

    def question(self, qid: str) -> dict:
        for q in self.questions:
            if q["id"] == qid:
                return q
        raise KeyError(qid)

    def save(self, out_dir: Path) -> None:
        write_json(out_dir / MANIFEST, asdict(self))

    @classmethod
    def load(cls, out_dir: str | Path) -> Manifest:
        path = Path(out_dir) / MANIFEST
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise GradebookError(f"{out_dir} holds no {MANIFEST}: is it the --out folder of robotraj grade?") from None
        return cls(**{k: v for k, v in data.items() if k in cls.__dataclass_fields__})


def question_entries(assignment) -> list[dict]:
    """The manifest's view of an :class:`~.authoring.Assignment`'s questions."""
    return [
        {
            "id": q.id,
            "title": q.title,
            "points": q.points,
            "manual": q.manual,
            "rubric": q.rubric,
            "rubric_items": [{"text": i.text, "points": i.points} for i in q.rubric_items],
        }
        for q in assignment.questions
    ]


def merge(report: dict, questions: list[dict], reviews: dict[str, dict], late: dict | None) -> dict:
    """Fill ``report`` with the reviews of its written questions and the late penalty; returns its ``grade``.

    ``reviews`` maps a question id to ``{"points", "comment"}``. The report's
    own ``score``/``max_score`` stay the automatic ones (what the tests gave).
    """
    by_id = {q["id"]: q for q in questions}
    automatic = automatic_max = manual = manual_max = pending = 0.0
    for qr in report.get("questions", []):
        meta = by_id.get(qr["id"])
        if meta is None:
            continue
        if meta["manual"]:
            review = reviews.get(qr["id"])
            qr.update(manual=True, rubric=meta["rubric"], rubric_items=meta["rubric_items"])
            qr["status"] = "reviewed" if review else "pending"
            qr["points"] = float(review["points"]) if review else 0.0
            qr["comment"] = review.get("comment", "") if review else ""
            manual_max += meta["points"]
            manual += qr["points"]
            pending += 0.0 if review else meta["points"]
        else:
            automatic += qr["points"]
            automatic_max += meta["points"]
    earned = automatic + manual
    fraction = late["penalty_fraction"] if late else 0.0
    penalty = round(earned * fraction, 6)
    grade = {
        "automatic": round(automatic, 6),
        "automatic_max": automatic_max,
        "manual": round(manual, 6),
        "manual_max": manual_max,
        "pending": pending,
        "late_penalty": penalty,
        "total": round(earned - penalty, 6),
        "max": automatic_max + manual_max,
        "complete": pending == 0,
    }
    report["late"] = late
    report["grade"] = grade
    return grade


# --- grades.csv ---------------------------------------------------------------------------------
def _g(x: float) -> str:
    return f"{x:g}"


def grades_table(manifest: Manifest, reports: dict[str, dict]) -> list[list[str]]:
    """The rows of grades.csv: header, maximum points, then one row per submission (sorted by key).

    Student columns appear with a roster, the automatic/manual/pending
    columns when the assignment has written questions, the late columns
    with a late policy; ``total`` is always last.
    """
    qids = [q["id"] for q in manifest.questions]
    has_roster, has_manual, has_late = manifest.roster is not None, bool(manifest.manual_ids), manifest.late is not None
    header = ["submission", *(["student_id", "name"] if has_roster else []), *qids]
    header += ["automatic", "manual", "pending"] if has_manual else []
    header += ["days_late", "late_penalty"] if has_late else []
    header.append("total")
    auto_max = sum(q["points"] for q in manifest.questions if not q["manual"])
    man_max = sum(q["points"] for q in manifest.questions if q["manual"])
    top = [MAX_ROW, *(["", ""] if has_roster else []), *(_g(q["points"]) for q in manifest.questions)]
    top += [_g(auto_max), _g(man_max), ""] if has_manual else []
    top += ["", ""] if has_late else []
    top.append(_g(auto_max + man_max))
    rows = [header, top]
    for key in sorted(reports):
        r = reports[key]
        grade = r.get("grade") or {}
        points = {q["id"]: q for q in r.get("questions", [])}
        row = [key]
        if has_roster:
            student = r.get("student") or {}
            row += [student.get("student_id", ""), student.get("name", "")]
        for qid in qids:
            q = points.get(qid)
            row.append("pending" if q and q.get("status") == "pending" else _g(q["points"] if q else 0.0))
        if has_manual:
            row += [_g(grade.get("automatic", 0.0)), _g(grade.get("manual", 0.0)), _g(grade.get("pending", 0.0))]
        if has_late:
            late = r.get("late") or {}
            row += [str(late.get("days_late", "")), _g(grade.get("late_penalty", 0.0))]
        row.append(_g(grade.get("total", r.get("score", 0.0))))
        rows.append(row)
    return rows


def _csv_text(rows: list[list[str]]) -> str:
    import io

    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(rows)
    return buffer.getvalue()


def load_reports(out_dir: Path, manifest: Manifest) -> dict[str, dict]:
    reports = {}
    for key in manifest.keys:
        path = out_dir / f"{key}.json"
        if path.is_file():
            reports[key] = json.loads(path.read_text())
    return reports


def write_grades_csv(out_dir: Path, manifest: Manifest, reports: dict[str, dict]) -> Path:
    path = out_dir / GRADES_CSV
    write_atomic(path, _csv_text(grades_table(manifest, reports)))
    return path


# --- exports for learning management systems ----------------------------------------------------
class PendingReviewError(GradebookError):
    """Written answers are still unscored: an export now would upload incomplete grades."""

    def __init__(self, pending: list[tuple[str, str]]):
        self.pending = pending
        shown = ", ".join(f"{k}/{q}" for k, q in pending[:6]) + (" ..." if len(pending) > 6 else "")
        super().__init__(
            f"{len(pending)} written answer{' is' if len(pending) == 1 else 's are'} not reviewed yet ({shown}); "
            "score them with robotraj review, "
            "or pass --allow-pending to export the points given so far"
        )


def _latest_per_student(reports: dict[str, dict]) -> dict[str, dict]:
    """student_id -> the report of that student's latest submission (by submission time, then key)."""
    chosen: dict[str, dict] = {}
    for key in sorted(reports):
        r = reports[key]
        sid = (r.get("student") or {}).get("student_id")
        if not sid:
            continue
        when = (r.get("late") or {}).get("submitted") or r.get("submitted_at") or ""
        best = chosen.get(sid)
        if best is None or when >= ((best.get("late") or {}).get("submitted") or best.get("submitted_at") or ""):
            chosen[sid] = r
    return chosen


def _feedback_line(r: dict) -> str:
    g = r.get("grade") or {}
    parts = [f"automatic {_g(g.get('automatic', 0))} / {_g(g.get('automatic_max', 0))}"]
    if g.get("manual_max"):
        parts.append(f"written {_g(g.get('manual', 0))} / {_g(g.get('manual_max', 0))}")
    late = r.get("late") or {}
    if late.get("days_late"):
        parts.append(f"late {late['days_late']} day(s): -{_g(g.get('late_penalty', 0))}")
    return "; ".join(parts)


def export_rows(manifest: Manifest, reports: dict[str, dict], fmt: str, title: str | None = None) -> list[list[str]]:
    """The rows of an upload file for ``fmt`` (``canvas``, ``moodle`` or ``csv``).

    * canvas: the Gradebook import columns ``Student, ID, SIS User ID, SIS
      Login ID, Section`` and one assignment column, with the ``Points
      Possible`` row Canvas itself exports under the header;
    * moodle: ``ID number, Email address, Full name``, the grade and a
      ``Feedback`` column (map "ID number" or "Email address" to the user
      field in Moodle's *Import grades: CSV file*);
    * csv: one row per student with id, name, submission, total and max.

    With a roster every student is listed, those without a submission with
    an empty grade (no change on upload); without one, every submission.
    """
    validation.choice("format", fmt, EXPORT_FORMATS)
    title = title or manifest.assignment
    top = sum(q["points"] for q in manifest.questions)
    latest = _latest_per_student(reports)
    if manifest.roster is not None:
        people = [(s, latest.get(s[ROSTER_ID])) for s in manifest.roster]
    else:
        people = [({ROSTER_ID: key, "name": ""}, reports[key]) for key in sorted(reports)]

    def total(r: dict | None) -> str:
        return "" if r is None else _g((r.get("grade") or {}).get("total", r.get("score", 0.0)))

    if fmt == "canvas":
        rows = [["Student", "ID", "SIS User ID", "SIS Login ID", "Section", title]]
        rows.append(["    Points Possible", "", "", "", "", _g(top)])
        for s, r in people:
            rows.append(
                [
                    s.get("name", ""),
                    s.get("canvas_id", ""),
                    s.get("sis_user_id") or s[ROSTER_ID],
                    s.get("sis_login_id") or s.get("username", ""),
                    s.get("section", ""),
                    total(r),
                ]
            )
        return rows
    if fmt == "moodle":
        rows = [["ID number", "Email address", "Full name", title, "Feedback"]]
        for s, r in people:
            rows.append(
                [s[ROSTER_ID], s.get("email", ""), s.get("name", ""), total(r), "" if r is None else _feedback_line(r)]
            )
        return rows
    rows = [["student_id", "name", "submission", "total", "max_points"]]
    for s, r in people:
        rows.append([s[ROSTER_ID], s.get("name", ""), "" if r is None else r.get("key", ""), total(r), _g(top)])
    return rows


def export(
    grades_dir: str | Path,
    fmt: str,
    out: str | Path | None = None,
    *,
    title: str | None = None,
    allow_pending: bool = False,
) -> Path:
    """Write ``GRADES_DIR/export-<fmt>.csv`` (or ``out``); refuses while written answers are pending."""
    validation.choice("format", fmt, EXPORT_FORMATS)
    grades_dir = Path(grades_dir)
    manifest = Manifest.load(grades_dir)
    reports = load_reports(grades_dir, manifest)
    pending = [
        (key, q["id"])
        for key, r in sorted(reports.items())
        for q in r.get("questions", [])
        if q.get("status") == "pending"
    ]
    if pending and not allow_pending:
        raise PendingReviewError(pending)
    path = Path(out) if out else grades_dir / f"export-{fmt}.csv"
    write_atomic(path, _csv_text(export_rows(manifest, reports, fmt, title)))
    return path
