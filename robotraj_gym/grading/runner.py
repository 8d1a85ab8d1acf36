"""Grade one submission: run its cells in a sandboxed kernel, then the tests here.

The questions, points and tests come from the solution notebook only; the
submission contributes its code cells (its test cells are neither run nor
scanned). Every test runs in the grader's process and talks to the kernel
through :class:`KernelStudent`, whose requests carry plain data only.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import time
import traceback
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import nbformat
import numpy as np

from .. import validation
from . import forbid, wire
from .authoring import Assignment, Question, collect_tests, is_test_cell
from .kernel import CellOutcome, Limits, SandboxKernel
from .static import forbid_reasons
from .testing import Student, StudentError, TestBugError, TestSpec

#: Largest submission file the grader opens.
MAX_NOTEBOOK_BYTES = 20 << 20


@dataclass
class TestResult:
    name: str
    visibility: str
    max_points: float
    points: float = 0.0
    passed: bool = False
    message: str = ""
    seconds: float = 0.0
    #: The test itself failed (an exception other than an assertion): the instructor's error, not the student's.
    grader_error: bool = False


@dataclass
class QuestionResult:
    id: str
    title: str
    max_points: float
    points: float = 0.0
    forbidden: str | None = None
    tests: list[TestResult] = field(default_factory=list)
    #: A written answer: no tests here, its points come from review (``gradebook.merge`` fills them in).
    manual: bool = False


@dataclass
class SubmissionResult:
    submission: str
    key: str
    assignment: str
    seed: int
    max_score: float
    score: float = 0.0
    questions: list[QuestionResult] = field(default_factory=list)
    cells: list[dict] = field(default_factory=list)
    kernel_restarts: int = 0
    sandbox: dict = field(default_factory=dict)  # the layers _sandbox.py applied inside
    isolation: dict = field(default_factory=dict)  # everything that isolated the kernel (isolation.py)
    grader_errors: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


class KernelStudent(Student):
    """The student's kernel as seen by a test running in a worker thread.

    With ``forbid`` (the question's forbidden modules) every request is
    watched in the kernel (see ``forbid.py``); a verdict of forbidden use, or a
    reply the watcher did not sign, is kept in :attr:`forbidden` and fails the
    request, and the grader then gives the whole question 0.
    """

    def __init__(
        self,
        kernel: SandboxKernel,
        loop: asyncio.AbstractEventLoop,
        test_deadline: float,
        deadline: float,
        forbid: tuple[str, ...] = (),
    ):
        self.kernel, self.loop = kernel, loop
        self.test_deadline, self.deadline = test_deadline, deadline
        key = getattr(kernel, "agent_config", {}).get("key")
        self.forbid = tuple(forbid) if forbid and key else ()
        self.key: str | None = key
        self.forbidden: str | None = None

    def _request(self, kind, name, args, kwargs):
        try:
            request = wire.plain_request(kind, name, args, kwargs, self.kernel.limits.reply_items)
        except (TypeError, ValueError) as exc:
            raise TestBugError(f"test bug: {exc}") from None
        if self.forbid:
            request = forbid.watch_request(request, self.forbid)
        remaining = self.test_deadline - time.monotonic()
        if remaining <= 0:
            raise StudentError("the test's time limit was reached")
        future = asyncio.run_coroutine_threadsafe(self.kernel.request(request, remaining, self.deadline), self.loop)
        if not self.forbid:
            return future.result()
        try:
            reply = future.result()
        except StudentError as exc:
            if self.forbidden is None and str(exc) == "the kernel sent a malformed answer":
                self.forbidden = (
                    f"the grader's watcher could not confirm that the answer does not use {', '.join(self.forbid)}"
                )
            raise
        assert self.key is not None  # forbid is set only with a key
        try:
            body = forbid.check_reply(reply, request, self.key)
        except forbid.ForbiddenUse as exc:
            if self.forbidden is None:
                self.forbidden = str(exc)
            raise StudentError(str(exc)) from None
        return wire.decode_reply(body, self.kernel.limits.reply_chars)


def _rng(seed: int, qid: str, test_name: str) -> np.random.Generator:
    return np.random.default_rng([seed, zlib.crc32(f"{qid}/{test_name}".encode())])


def _short(text: str, limit: int = 600) -> str:
    text = str(text).strip()
    return text if len(text) <= limit else text[: limit - 3] + "..."


#: What a student reads when a test of the instructor's crashed.
GRADER_ERROR_MESSAGE = (
    "grader error: the test itself failed ({what}), so it could not judge your answer; "
    "this is the grader's mistake, not yours, and your instructor has been told"
)


def test_failure(spec: TestSpec, exc: BaseException) -> str:
    """Where and how a test crashed: its name, the exception, the test's own line and the traceback."""
    tb = exc.__traceback__.tb_next if exc.__traceback__ is not None else None  # from the test's frame on
    own = [f for f in traceback.extract_tb(tb) if f.filename.startswith(("<tests of ", "<test setup"))]
    where = ""
    if own:
        last = own[-1]
        where = f" at {last.filename.strip('<>')}, line {last.lineno}" + (f": {last.line}" if last.line else "")
    trace = "".join(traceback.format_exception(type(exc), exc, tb))
    return f"test {spec.name} raised {type(exc).__name__}: {exc}{where}\n{trace.rstrip()}"


def _run_test(spec: TestSpec, student: Student, rng: np.random.Generator) -> tuple[float, str, str | None]:
    """(fraction earned, message, grader error or None) for one test call.

    An AssertionError, or a request the student's kernel could not answer
    (StudentError), fails the test: that is the student's answer. Anything
    else the test raises (a NameError from a helper it cannot see, an
    IndexError on data it did not check) is a bug of the test: a grader
    error, with the traceback, never counted as the student's failure.
    """
    kwargs = {"student": student, "rng": rng}
    try:
        outcome = spec.func(**{p: kwargs[p] for p in spec.params})
    except AssertionError as exc:
        return 0.0, _short(str(exc) or "an assertion failed"), None
    except StudentError as exc:
        return 0.0, _short(str(exc)), None
    except TestBugError as exc:
        return 0.0, str(exc), f"test {spec.name}: {exc}"
    except Exception as exc:
        return 0.0, GRADER_ERROR_MESSAGE.format(what=type(exc).__name__), test_failure(spec, exc)
    if outcome is None:
        return 1.0, "", None
    try:
        fraction = validation.in_range("score", outcome, 0.0, 1.0, what="the fraction of a test's points earned")
    except validation.InvalidArgumentError as exc:
        return (
            0.0,
            "the test returned an invalid score",
            f"test {spec.name} returned {outcome!r}, not None or a number in [0, 1] ({exc})",
        )
    return fraction, "" if fraction == 1 else f"partial credit: {fraction:.0%}", None


async def _grade_question(
    question: Question,
    tests,
    kernel: SandboxKernel,
    result: SubmissionResult,
    seed: int,
    deadline: float,
    limits: Limits,
    reason: str | None,
) -> QuestionResult:
    qr = QuestionResult(question.id, question.title, question.points, forbidden=reason, manual=question.manual)
    loop = asyncio.get_running_loop()
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="robotraj-test")
    try:
        for tc, spec in tests:
            tr = TestResult(spec.name, tc.visibility, spec.points)
            qr.tests.append(tr)
            if reason is not None:
                tr.message = "not run: " + reason
                continue
            if qr.forbidden is not None:
                tr.message = "not run: " + qr.forbidden
                continue
            start = time.monotonic()
            test_limit = spec.timeout or limits.test_timeout
            student = KernelStudent(kernel, loop, start + test_limit, deadline, question.forbid)
            future = loop.run_in_executor(pool, _run_test, spec, student, _rng(seed, question.id, spec.name))
            try:
                # Requests stop at the test's limit; this only guards against a test that hangs by itself.
                fraction, message, error = await asyncio.wait_for(future, test_limit + 15)
            except asyncio.TimeoutError:
                fraction, message, error = (
                    0.0,
                    "the test did not finish",
                    f"test {spec.name} of {question.id} hung in the grader",
                )
                pool.shutdown(wait=False, cancel_futures=True)
                pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="robotraj-test")
            tr.seconds = round(time.monotonic() - start, 3)
            tr.points = round(spec.points * fraction, 6)
            tr.passed = fraction == 1.0
            tr.message = message
            if error:
                tr.grader_error = True
                result.grader_errors.append(f"{question.id}: {error}")
            if student.forbidden is not None:
                # Caught at run time: the whole question earns nothing, tests already passed included.
                qr.forbidden = student.forbidden
                for done in qr.tests:
                    done.points, done.passed = 0.0, False
                    done.message = "not counted: " + student.forbidden if done is not tr else student.forbidden
    finally:
        pool.shutdown(wait=False)
    qr.points = round(sum(t.points for t in qr.tests), 6)
    return qr


def read_submission(path: Path):
    if path.stat().st_size > MAX_NOTEBOOK_BYTES:
        raise ValueError(f"the file is larger than {MAX_NOTEBOOK_BYTES >> 20} MB")
    nb = nbformat.read(str(path), as_version=4)
    if not isinstance(nb.get("cells"), list):
        raise ValueError("it has no list of cells")
    for cell in nb.cells:
        if (
            not isinstance(cell, dict)
            or not isinstance(cell.get("source"), str)
            or not isinstance(cell.get("metadata", {}), dict)
        ):
            raise ValueError("a cell is malformed")
    return nb


def _code_cells(nb) -> list[int]:
    """Indices of the submitted cells the grader runs: code, not a test cell, not empty."""
    return [
        i for i, c in enumerate(nb.cells) if c.get("cell_type") == "code" and not is_test_cell(c) and c.source.strip()
    ]


async def grade_notebook(
    assignment: Assignment,
    submission: Path,
    *,
    key: str,
    seed: int,
    limits: Limits,
    run_root: Path,
    private: list[Path],
    public_only: bool = False,
) -> tuple[SubmissionResult, Any]:
    """Grade ``submission``; returns the result and the executed notebook (or None)."""
    started = time.monotonic()
    deadline = started + limits.submission_timeout
    all_tests = {
        q.id: [(tc, s) for tc, s in collect_tests(q) if not public_only or tc.visibility == "public"]
        for q in assignment.questions
    }
    max_score = sum(s.points for tests in all_tests.values() for _, s in tests)
    result = SubmissionResult(str(submission), key, assignment.name, seed, max_score)
    try:
        nb = read_submission(submission)
    except Exception as exc:
        note = f"the submission is not a readable notebook: {_short(str(exc), 300)}"
        result.notes.append(note)
        result.questions = [_zero(q, all_tests[q.id], note) for q in assignment.questions]
        result.seconds = round(time.monotonic() - started, 3)
        return result, None

    cells = _code_cells(nb)
    sources = [(i, nb.cells[i].source) for i in cells]
    reasons = {q.id: forbid_reasons(sources, q.forbid) if q.forbid else None for q in assignment.questions}
    kernel = SandboxKernel(
        run_root, submission, limits, private, agent_config=forbid.agent_config(assignment.questions)
    )
    try:
        try:
            await kernel.start()
        except StudentError as exc:
            result.grader_errors.append(str(exc))
            result.isolation = kernel.isolation_report
            result.questions = [_zero(q, all_tests[q.id], str(exc)) for q in assignment.questions]
            return result, nb
        result.sandbox = kernel.sandbox_report
        result.isolation = kernel.isolation_report
        for index in cells:
            outcome: CellOutcome = await kernel.run_cell(nb, index, deadline)
            if outcome.status != "ok":
                result.cells.append({"index": index, "status": outcome.status, "message": outcome.message})
        for q in assignment.questions:
            result.questions.append(
                await _grade_question(q, all_tests[q.id], kernel, result, seed, deadline, limits, reasons[q.id])
            )
        result.kernel_restarts = kernel.restarts
        result.isolation = dict(kernel.isolation_report, messages=kernel.message_report())
    except Exception as exc:
        result.grader_errors.append(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}")
        done = {qr.id for qr in result.questions}
        result.questions += [
            _zero(q, all_tests[q.id], "not graded: internal grader error")
            for q in assignment.questions
            if q.id not in done
        ]
    finally:
        await kernel.close()
        result.score = round(sum(q.points for q in result.questions), 6)
        result.seconds = round(time.monotonic() - started, 3)
    return result, nb


def _zero(question: Question, tests, message: str) -> QuestionResult:
    qr = QuestionResult(question.id, question.title, question.points, manual=question.manual)
    qr.tests = [TestResult(s.name, tc.visibility, s.points, message=message) for tc, s in tests]
    return qr
