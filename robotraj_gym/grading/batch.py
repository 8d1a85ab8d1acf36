"""``robotraj grade`` and ``robotraj check``: many submissions, in parallel.

``grade`` loads the solution notebook once to validate it, then grades each
submission in its own kernel (``jobs`` worker processes), writing
``OUT/<key>.json`` and ``OUT/<key>.html`` per submission and
``OUT/grades.csv`` for all.

Every kernel of ``grade`` runs under bubblewrap (:mod:`.isolation`); where
the system cannot provide that, ``grade`` refuses with
:class:`~.isolation.SandboxUnavailableError` unless ``unsafe_sandbox=True``,
which falls back to the local sandbox (rlimits, seccomp, Landlock, with the
solutions folder, the output folder and every submission as private paths)
and says so in every report. ``check`` (students' laptops) always uses the
local sandbox.
"""

from __future__ import annotations

import asyncio
import ctypes
import dataclasses
import functools
import json
import os
import queue
import re
import secrets
import signal
import subprocess
import sys
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path

from . import gradebook, isolation
from .authoring import Assignment, collect_tests, load_assignment, load_assignment_lenient
from .kernel import Limits
from .rundir import RunFolder
from .runner import QuestionResult, SubmissionResult, TestResult, grade_notebook, read_submission


@dataclass
class GradeRun:
    out_dir: Path
    seed: int
    results: list[dict]  # per submission: key, score, max_score, per-question points, grader_errors

    warnings: list[str] = dataclasses.field(default_factory=list)  # roster, timestamps, retried workers

    @property
    def grader_errors(self) -> list[str]:
        return [f"{r['key']}: {e}" for r in self.results for e in r["grader_errors"]]

    @property
    def wrong_assignment(self) -> list[str]:
        """Submissions that are notebooks of another assignment (not graded), with what they are."""
        return [f"{r['key']}: {r['wrong_assignment']}" for r in self.results if r.get("wrong_assignment")]


def find_submissions(paths: list[str | Path]) -> list[Path]:
    """Notebook files named directly, or found (recursively) in named folders."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found += sorted(q for q in p.rglob("*.ipynb") if ".ipynb_checkpoints" not in q.parts)
        elif p.is_file():
            found.append(p)
        else:
            raise FileNotFoundError(f"no such submission: {p}")
    unique, seen = [], set()
    for p in found:
        real = p.resolve()
        if real not in seen:
            seen.add(real)
            unique.append(p)
    return unique


def submission_keys(paths: list[Path]) -> list[str]:
    """Short unique names for output files: the stem, or more of the path when stems clash."""

    def key(p: Path, depth: int) -> str:
        parts = list(p.resolve().with_suffix("").parts[-depth:])
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", "__".join(parts))

    depth = 1
    while depth < 50:
        keys = [key(p, depth) for p in paths]
        if len(set(keys)) == len(keys):
            return keys
        depth += 1
    return [f"{i:04d}_{key(p, 1)}" for i, p in enumerate(paths)]


def _summary(result: SubmissionResult, report: dict | None = None) -> dict:
    """What ``grade`` returns per submission: ``score``/``max_score`` are the automatic points
    (the tests'); ``grade`` adds the written answers, the pending points and the late penalty."""
    summary = {
        "key": result.key,
        "submission": result.submission,
        "score": result.score,
        "max_score": result.max_score,
        "questions": {q.id: q.points for q in result.questions},
        "grader_errors": list(result.grader_errors),
        "seconds": result.seconds,
    }
    if report is not None:
        summary["grade"] = report["grade"]
        if report.get("wrong_assignment"):
            summary["wrong_assignment"] = report["wrong_assignment"]
    return summary


def other_assignment(nb, assignment: Assignment) -> str | None:
    """Why a submission is a notebook of another assignment, or None.

    A released notebook names its assignment in its metadata; without that,
    a notebook whose cells all declare questions this assignment does not
    have is another assignment's too.
    """
    meta = nb.get("metadata", {}).get("robotraj") if isinstance(nb.get("metadata"), dict) else None
    named = meta.get("assignment") if isinstance(meta, dict) else None
    if isinstance(named, str) and named and named != assignment.name:
        return f"this notebook is assignment {named!r}, not {assignment.name!r}: not graded"
    ours = {q.id for q in assignment.questions}
    declared = set()
    for cell in nb.get("cells", []):
        cmeta = cell.get("metadata", {}).get("robotraj") if isinstance(cell, dict) else None
        if isinstance(cmeta, dict) and isinstance(cmeta.get("question"), str):
            declared.add(cmeta["question"])
    if declared and not declared & ours:
        shown = ", ".join(sorted(declared)[:5])
        return f"no cell of this notebook belongs to a question of {assignment.name!r} (it has {shown}): not graded"
    return None


def _not_graded(assignment: Assignment, submission: Path, key: str, seed: int, why: str) -> SubmissionResult:
    """The report of a submission that is not graded (another assignment): every test 0, with the reason."""
    result = SubmissionResult(str(submission), key, assignment.name, seed, 0.0)
    for q in assignment.questions:
        qr = QuestionResult(q.id, q.title, q.points, manual=q.manual)
        qr.tests = [TestResult(s.name, tc.visibility, s.points, message=why) for tc, s in collect_tests(q)]
        result.max_score += sum(t.max_points for t in qr.tests)
        result.questions.append(qr)
    result.notes.append(why)
    return result


def _run_or_refuse(assignment, submission: Path, key: str, seed: int, limits: dict, private, run_root):
    """Grade ``submission`` in a kernel, unless it is a notebook of another assignment."""
    try:
        why = other_assignment(read_submission(submission), assignment)
    except Exception:
        why = None  # unreadable: grade_notebook reports that
    if why is not None:
        return _not_graded(assignment, submission, key, seed, why), None, why
    result, executed = asyncio.run(
        grade_notebook(
            assignment,
            submission,
            key=key,
            seed=seed,
            limits=Limits(**limits),
            run_root=Path(run_root),
            private=[Path(p) for p in private],
        )
    )
    return result, executed, None


@functools.lru_cache(maxsize=8)
def _cached_assignment(solution: str, mtime_ns: int):
    return load_assignment(solution)


def grade_one(
    solution: str,
    submission: str,
    key: str,
    out_dir: str,
    seed: int,
    limits: dict,
    private: list[str],
    run_root: str,
    write_html: bool = True,
    unsafe_sandbox: bool = False,
    context: dict | None = None,
) -> dict:
    """Grade one submission and write its JSON and HTML (runs in a worker process).

    ``context`` carries what the run knows about this submission: the
    manifest's ``questions``, the ``student`` (roster), the ``late`` entry and
    the ``reviews`` of its written answers, merged into the report.
    """
    assignment = _cached_assignment(solution, Path(solution).stat().st_mtime_ns)
    result, executed, wrong = _run_or_refuse(assignment, Path(submission), key, seed, limits, private, run_root)
    if unsafe_sandbox:
        result.isolation = dict(
            result.isolation,
            mode="unsafe",
            unsafe_sandbox=True,
            why="graded with --unsafe-sandbox: the kernel was not isolated by bubblewrap",
        )
    return _write_report(assignment, result, executed, Path(out_dir), limits, write_html, context or {}, wrong)


def _write_report(
    assignment: Assignment,
    result: SubmissionResult,
    executed,
    out: Path,
    limits: dict,
    write_html: bool,
    context: dict,
    wrong: str | None = None,
) -> dict:
    """Write ``OUT/<key>.json`` (and its page) for ``result``; returns the run's summary of it."""
    from .feedback import render_feedback, student_cells  # lazy: nbconvert is heavy, and only pages need it

    data = result.to_dict()
    data["limits"] = limits
    data["student"] = context.get("student")
    data["wrong_assignment"] = wrong
    questions = context.get("questions") or gradebook.question_entries(assignment)
    gradebook.merge(data, questions, context.get("reviews") or {}, context.get("late"))
    cells = student_cells(executed, data["cells"])
    # Kept for re-rendering the page after a review (the cells are already sanitised, and JSON-safe).
    gradebook.write_json(out / gradebook.CELLS_DIR / f"{result.key}.json", cells)
    if write_html:
        try:
            gradebook.write_atomic(out / f"{result.key}.html", render_feedback(data, cells))
        except Exception as exc:
            result.grader_errors.append(f"feedback HTML failed: {type(exc).__name__}: {exc}")
            data["grader_errors"] = list(result.grader_errors)
    gradebook.write_json(out / f"{result.key}.json", data)
    return _summary(result, data)


def _grader_failure(task: tuple, why: str) -> dict:
    """Report a submission the grader itself failed on: every test 0, the grader's error in the report.

    It is written like any other report (JSON, page, a row in grades.csv), so
    a failure of the grader can never pass as a silent row of zeros; the
    instructor sees it in the run's ``grader_errors`` and re-grades.
    """
    solution, submission, key, out_dir, seed, limits = task[:6]
    write_html, context = task[8], task[10]
    try:
        assignment = _cached_assignment(solution, Path(solution).stat().st_mtime_ns)
        result = _not_graded(assignment, Path(submission), key, seed, f"not graded: {why}")
        result.grader_errors.append(why)
        return _write_report(assignment, result, None, Path(out_dir), limits, write_html, context)
    except Exception as exc:  # the report cannot be written either: the run still gets its summary
        return {
            "key": key,
            "submission": submission,
            "score": 0.0,
            "max_score": 0.0,
            "questions": {},
            "grader_errors": [why, f"and its report could not be written: {type(exc).__name__}: {exc}"],
            "seconds": 0.0,
        }


def _safe_grade_one(*task) -> dict:
    try:
        return grade_one(*task)
    except Exception as exc:
        why = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
        return _grader_failure(task, why)


def _run_workers(tasks: list[tuple], jobs: int, log_dir: Path, warnings: list[str]):
    """Grade ``tasks`` in ``jobs`` worker processes; yields summaries as they finish.

    Each worker is ``python -m robotraj_gym.grading.batch --worker``: it reads
    one task per line on stdin and answers one JSON line on stdout, so this
    works whatever the caller's ``__main__`` is (no multiprocessing pickling).
    A worker's stderr goes to a log in ``log_dir``. When a worker dies, its
    submission is graded once more in a fresh worker (noted in ``warnings``);
    a second death is a grader failure, reported with the log's last lines.
    """
    todo: queue.Queue = queue.Queue()
    for task in tasks:
        todo.put((task, 0))
    done: queue.Queue = queue.Queue()

    def start(slot: int, count: int) -> tuple[subprocess.Popen, Path]:
        log = log_dir / f"worker-{slot}-{count}.log"
        with open(log, "w") as err:  # the child keeps its own copy of the descriptor
            worker = subprocess.Popen(
                [sys.executable, "-m", "robotraj_gym.grading.batch", "--worker"],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=err,
                text=True,
            )
        return worker, log

    def serve(slot: int) -> None:
        worker, log, started = None, None, 0
        try:
            while True:
                try:
                    task, attempt = todo.get_nowait()
                except queue.Empty:
                    return
                if worker is None or worker.poll() is not None:
                    worker, log = start(slot, started)
                    started += 1
                stdin, stdout = worker.stdin, worker.stdout
                assert stdin is not None and stdout is not None  # started with both as pipes
                try:
                    stdin.write(json.dumps(task) + "\n")
                    stdin.flush()
                    line = stdout.readline()
                    if line:
                        done.put(json.loads(line))
                        continue
                    why = "the grading worker exited"
                except (OSError, ValueError) as exc:
                    why = f"the grading worker failed: {type(exc).__name__}: {exc}"
                worker.kill()
                code = worker.wait()
                why += f" (exit status {code}); its log ends: {_tail(log)}"
                worker = None
                if attempt == 0:
                    warnings.append(f"{task[2]}: {why}; graded again in a new worker")
                    todo.put((task, 1))
                else:
                    done.put(_grader_failure(task, why))
        finally:
            if worker is not None:
                assert worker.stdin is not None  # started as a pipe
                worker.stdin.close()
                try:
                    worker.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    worker.kill()

    threads = [threading.Thread(target=serve, args=(i,), daemon=True) for i in range(min(jobs, len(tasks)))]
    for t in threads:
        t.start()
    for _ in tasks:
        yield done.get()
    # The workers exit on their own once their stdin closes; no need to wait for that here.


def _tail(log: Path | None, chars: int = 2000) -> str:
    try:
        text = log.read_text(errors="replace") if log is not None else ""
    except OSError:
        return "(no log)"
    return text[-chars:].strip() or "(nothing)"


def _die_with_parent() -> None:
    """Linux: this worker gets SIGKILL when the grader that started it dies (its kernels follow)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:
            os._exit(1)  # the grader is already gone


def _worker_main() -> None:
    _die_with_parent()
    # Answers go out on a private copy of the original stdout; file
    # descriptor 1 itself is pointed at stderr, so nothing printed while
    # grading (by Python, or by C code such as PyBullet's banners) can
    # corrupt them.
    sys.stdout.flush()
    out = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    for line in sys.stdin:
        task = json.loads(line)
        out.write(json.dumps(_safe_grade_one(*task)) + "\n")
        out.flush()


def grade(
    submissions: list[str | Path],
    solution: str | Path,
    out_dir: str | Path,
    *,
    jobs: int = 1,
    limits: Limits | None = None,
    overrides: dict | None = None,
    seed: int | None = None,
    progress: bool = True,
    write_html: bool = True,
    unsafe_sandbox: bool = False,
    roster: str | Path | None = None,
    file_regex: str = gradebook.DEFAULT_FILE_REGEX,
    late: gradebook.LatePolicy | None = None,
    timestamps: str | Path | None = None,
) -> GradeRun:
    """Grade every submission against one solution notebook.

    ``roster`` (a CSV with ``student_id``, ``name``, ...) names the student
    of each submission, found with ``file_regex`` (a named group
    ``student_id``, searched in the path); ``late`` applies a late policy
    to the submission times (``timestamps``, a CSV, else the files' mtimes).
    Reviews already in ``OUT/review.json`` are kept and merged.

    The kernels' limits are ``limits`` (default :class:`Limits`), then the
    solution notebook's ``robotraj.limits``, then ``overrides`` (what the
    command line sets explicitly), later ones winning. Kernels run under
    bubblewrap; without it this raises
    :class:`~.isolation.SandboxUnavailableError`, unless ``unsafe_sandbox``.
    """
    from tqdm import tqdm  # lazy: the progress bar is the course extra's, and the package imports without it

    solution = Path(solution).resolve()
    assignment = load_assignment(solution)  # fail early on authoring errors
    limits = (limits or Limits()).with_settings(assignment.limits).with_settings(overrides or {})
    if unsafe_sandbox:
        limits = dataclasses.replace(limits, isolation="local")
    else:
        isolation.require()
        limits = dataclasses.replace(limits, isolation="bubblewrap")
    paths = find_submissions(submissions)
    if not paths:
        raise FileNotFoundError("no submissions to grade")
    keys = submission_keys(paths)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seed = secrets.randbits(63) if seed is None else int(seed)
    private = [str(solution.parent), str(out.resolve()), *(str(p.resolve()) for p in paths)]
    manifest, contexts = _gradebook_context(assignment, paths, keys, out, seed, roster, file_regex, late, timestamps)
    run_folder = RunFolder()
    run_root = run_folder.path
    tasks = [
        (
            str(solution),
            str(p),
            k,
            str(out),
            seed,
            limits.to_dict(),
            private,
            str(run_root),
            write_html,
            unsafe_sandbox,
            contexts[k],
        )
        for p, k in zip(paths, keys, strict=True)
    ]
    results: list[dict] = []
    bar = tqdm(
        total=len(tasks), desc=f"grading {assignment.name}", unit="notebook", disable=not progress, file=sys.stderr
    )
    try:
        if jobs <= 1:
            for task in tasks:
                results.append(_safe_grade_one(*task))
                bar.update()
        else:
            for summary in _run_workers(tasks, jobs, run_root, manifest.warnings):
                results.append(summary)
                bar.update()
    finally:
        bar.close()
        run_folder.close()
    # Written last, so nothing a kernel might have left in OUT survives under these names.
    manifest.save(out)
    reports = gradebook.load_reports(out, manifest)
    for r in results:  # only if even its failure report could not be written: a row of zeros
        if r["key"] not in reports or reports[r["key"]].get("seed") != seed:
            reports[r["key"]] = {"key": r["key"], "score": 0.0, "questions": []}
    gradebook.write_grades_csv(out, manifest, reports)
    return GradeRun(out, seed, sorted(results, key=lambda r: r["key"]), manifest.warnings)


def _gradebook_context(assignment, paths, keys, out: Path, seed: int, roster, file_regex, late, timestamps):
    """The run's manifest, and per submission what its report needs: student, late entry, reviews."""
    from .review import load_reviews  # the review file; imports no web framework

    students: dict[str, dict | None] = dict.fromkeys(keys)
    warnings: list[str] = []
    roster_rows = None
    if roster is not None:
        table = gradebook.load_roster(roster)
        roster_rows = list(table.values())
        students, warnings = gradebook.identify(paths, keys, table, file_regex)
    times = {}
    if late is not None or timestamps is not None:
        given = gradebook.read_timestamps(timestamps) if timestamps is not None else None
        times = gradebook.submission_times(paths, keys, given)
    manifest = gradebook.Manifest(
        assignment=assignment.name,
        questions=gradebook.question_entries(assignment),
        keys=list(keys),
        seed=seed,
        late=late.to_dict() if late is not None else None,
        roster=roster_rows,
        warnings=warnings,
    )
    reviews = load_reviews(out)
    contexts = {
        k: {
            "questions": manifest.questions,
            "student": students.get(k),
            "late": gradebook.late_entry(late, times.get(k)),
            "reviews": reviews.get(k, {}),
        }
        for k in keys
    }
    return manifest, contexts


def check(
    notebook: str | Path, *, limits: Limits | None = None, overrides: dict | None = None, seed: int | None = None
) -> SubmissionResult:
    """Run a student's notebook and its own public tests the way the grader does."""
    path = Path(notebook).resolve()
    assignment = load_assignment_lenient(path)
    limits = dataclasses.replace(
        (limits or Limits()).with_settings(assignment.limits).with_settings(overrides or {}), isolation="local"
    )
    with RunFolder() as run_folder:
        result, _ = asyncio.run(
            grade_notebook(
                assignment,
                path,
                key=path.stem,
                seed=secrets.randbits(63) if seed is None else seed,
                limits=limits,
                run_root=run_folder.path,
                private=[],
                public_only=True,
            )
        )
    return result


if __name__ == "__main__" and sys.argv[1:] == ["--worker"]:
    _worker_main()
