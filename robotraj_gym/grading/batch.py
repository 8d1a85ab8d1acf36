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
import csv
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
from dataclasses import dataclass
from pathlib import Path

from . import isolation
from .authoring import load_assignment, load_assignment_lenient
from .kernel import Limits
from .rundir import RunFolder
from .runner import SubmissionResult, grade_notebook


@dataclass
class GradeRun:
    out_dir: Path
    seed: int
    results: list[dict]  # per submission: key, score, max_score, per-question points, grader_errors

    @property
    def grader_errors(self) -> list[str]:
        return [f"{r['key']}: {e}" for r in self.results for e in r["grader_errors"]]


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


def _summary(result: SubmissionResult) -> dict:
    return {
        "key": result.key,
        "submission": result.submission,
        "score": result.score,
        "max_score": result.max_score,
        "questions": {q.id: q.points for q in result.questions},
        "grader_errors": list(result.grader_errors),
        "seconds": result.seconds,
    }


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
) -> dict:
    """Grade one submission and write its JSON and HTML (runs in a worker process)."""
    from .feedback import feedback_html  # lazy: nbconvert is heavy, and only pages need it

    assignment = _cached_assignment(solution, Path(solution).stat().st_mtime_ns)
    result, executed = asyncio.run(
        grade_notebook(
            assignment,
            Path(submission),
            key=key,
            seed=seed,
            limits=Limits(**limits),
            run_root=Path(run_root),
            private=[Path(p) for p in private],
        )
    )
    out = Path(out_dir)
    if unsafe_sandbox:
        result.isolation = dict(
            result.isolation,
            mode="unsafe",
            unsafe_sandbox=True,
            why="graded with --unsafe-sandbox: the kernel was not isolated by bubblewrap",
        )
    data = result.to_dict()
    data["limits"] = limits
    (out / f"{key}.json").write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")
    if write_html:
        try:
            (out / f"{key}.html").write_text(feedback_html(result, executed))
        except Exception as exc:
            result.grader_errors.append(f"feedback HTML failed: {type(exc).__name__}: {exc}")
    return _summary(result)


def _safe_grade_one(*args) -> dict:
    try:
        return grade_one(*args)
    except Exception as exc:
        return {
            "key": args[2],
            "submission": args[1],
            "score": 0.0,
            "max_score": 0.0,
            "questions": {},
            "grader_errors": [f"{type(exc).__name__}: {exc}"],
            "seconds": 0.0,
        }


def _failed(task: tuple, why: str) -> dict:
    return {
        "key": task[2],
        "submission": task[1],
        "score": 0.0,
        "max_score": 0.0,
        "questions": {},
        "grader_errors": [why],
        "seconds": 0.0,
    }


def _run_workers(tasks: list[tuple], jobs: int):
    """Grade ``tasks`` in ``jobs`` worker processes; yields summaries as they finish.

    Each worker is ``python -m robotraj_gym.grading.batch --worker``: it reads
    one task per line on stdin and answers one JSON line on stdout, so this
    works whatever the caller's ``__main__`` is (no multiprocessing pickling).
    """
    todo: queue.Queue = queue.Queue()
    for task in tasks:
        todo.put(task)
    done: queue.Queue = queue.Queue()

    def serve() -> None:
        worker = None
        try:
            while True:
                try:
                    task = todo.get_nowait()
                except queue.Empty:
                    return
                if worker is None or worker.poll() is not None:
                    worker = subprocess.Popen(
                        [sys.executable, "-m", "robotraj_gym.grading.batch", "--worker"],
                        stdin=subprocess.PIPE,
                        stdout=subprocess.PIPE,
                        text=True,
                    )
                stdin, stdout = worker.stdin, worker.stdout
                assert stdin is not None and stdout is not None  # started with both as pipes
                try:
                    stdin.write(json.dumps(task) + "\n")
                    stdin.flush()
                    line = stdout.readline()
                    done.put(json.loads(line) if line else _failed(task, "the grading worker exited"))
                except (OSError, ValueError) as exc:
                    done.put(_failed(task, f"the grading worker failed: {exc}"))
                    worker.kill()
                    worker = None
        finally:
            if worker is not None:
                assert worker.stdin is not None  # started as a pipe
                worker.stdin.close()
                try:
                    worker.wait(timeout=60)
                except subprocess.TimeoutExpired:
                    worker.kill()

    threads = [threading.Thread(target=serve, daemon=True) for _ in range(min(jobs, len(tasks)))]
    for t in threads:
        t.start()
    for _ in tasks:
        yield done.get()
    # The workers exit on their own once their stdin closes; no need to wait for that here.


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


def write_grades_csv(path: Path, question_ids: list[str], results: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["submission", *question_ids, "total"])
        for r in sorted(results, key=lambda r: r["key"]):
            writer.writerow([r["key"], *(f"{r['questions'].get(q, 0.0):g}" for q in question_ids), f"{r['score']:g}"])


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
) -> GradeRun:
    """Grade every submission against one solution notebook.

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
    run_folder = RunFolder()
    run_root = run_folder.path
    tasks = [
        (str(solution), str(p), k, str(out), seed, limits.to_dict(), private, str(run_root), write_html, unsafe_sandbox)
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
            for summary in _run_workers(tasks, jobs):
                results.append(summary)
                bar.update()
    finally:
        bar.close()
        run_folder.close()
    # Written last, so nothing a kernel might have left in OUT survives under this name.
    write_grades_csv(out / "grades.csv", [q.id for q in assignment.questions], results)
    return GradeRun(out, seed, sorted(results, key=lambda r: r["key"]))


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
