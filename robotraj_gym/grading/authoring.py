"""The authoring format of ``solutions/*.ipynb``, read into an :class:`Assignment`.

Everything the grader needs lives in the ``robotraj`` entry of cell metadata:

* an **answer cell** declares a question:
  ``{"robotraj": {"question": "blend_time", "points": 4, "forbid": ["robotraj_gym.planning"]}}``
  (``forbid`` is optional; more cells of the same question carry just
  ``{"question": "blend_time"}``). Its solution sits between the lines
  ``### BEGIN SOLUTION`` and ``### END SOLUTION``;
* a **written (manual) question** is an answer cell (markdown or code) with
  ``"manual": true`` and a ``"rubric"`` (text for the reviewer), optionally
  ``"rubric_items": [{"text": ..., "points": ...}]`` adding up to its points.
  It has no tests: ``grade`` marks it pending and ``robotraj review`` scores it;
* a **test cell** holds tests of one question:
  ``{"robotraj": {"tests": "blend_time", "visibility": "public"}}`` or
  ``"hidden"``. Its code defines functions decorated with
  ``@test(points=...)`` (see :mod:`robotraj_gym.grading.testing`); the test
  points of a question must add up to the question's points;
* a **test-setup cell** holds code (helpers, constants, reference imports)
  that the test cells of its scope see before their own code:
  ``{"robotraj": {"test_setup": true, "visibility": "public"}}`` for every
  test cell of the notebook, ``{"test_setup": "blend_time", ...}`` for those
  of one question. A public test cell sees only public setup cells (the
  student's copy has no others); a hidden one sees both. Every test cell
  still runs in a fresh namespace of its own;
* a cell with ``{"robotraj": {"instructor": true}}`` is left out of the
  student version (notes, figures for the key);
* the notebook's own metadata may set limits for its kernels:
  ``{"robotraj": {"limits": {"cell_timeout": 300, "memory_mb": 8192}}}``
  (keys: ``cell_timeout``, ``test_timeout``, ``submission_timeout`` in
  seconds, ``memory_mb``), for assignments that train or simulate.

Test cells run in the grader's process only; the student version keeps the
public ones as readable code and drops the hidden ones.
"""

from __future__ import annotations

import linecache
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import nbformat
import numpy as np

from . import testing

META_KEY = "robotraj"
BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
VISIBILITIES = ("public", "hidden")
_QUESTION_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]{0,63}$")
_ANSWER_KEYS = {"question", "points", "forbid", "title", "manual", "rubric", "rubric_items"}
_TEST_KEYS = {"tests", "visibility"}
_SETUP_KEYS = {"test_setup", "visibility"}


class AuthoringError(ValueError):
    """A solution notebook does not follow the authoring format."""


@dataclass
class TestCell:
    question: str
    visibility: str
    source: str
    index: int  # position in the solution notebook


@dataclass
class SetupCell:
    """Code the test cells of its scope run before their own (``scope`` None: the whole notebook)."""

    scope: str | None
    visibility: str
    source: str
    index: int  # position in the solution notebook


@dataclass(frozen=True)
class RubricItem:
    text: str
    points: float


@dataclass
class Question:
    id: str
    points: float
    title: str = ""
    forbid: tuple[str, ...] = ()
    answer_cells: list[int] = field(default_factory=list)
    test_cells: list[TestCell] = field(default_factory=list)
    setup_cells: list[SetupCell] = field(default_factory=list)  # notebook scope first, then this question's
    manual: bool = False  # a written answer, scored by the instructor (``robotraj review``), no tests
    rubric: str = ""  # what a manual answer must contain (shown to the reviewer)
    rubric_items: tuple[RubricItem, ...] = ()  # optional parts of the rubric, their points adding up to ``points``


LIMIT_KEYS = ("cell_timeout", "test_timeout", "submission_timeout", "memory_mb")


@dataclass
class Assignment:
    """A parsed solution notebook."""

    name: str
    path: Path
    notebook: Any
    questions: list[Question]
    limits: dict = field(default_factory=dict)  # the notebook's own limit settings (LIMIT_KEYS)

    @property
    def max_points(self) -> float:
        return sum(q.points for q in self.questions)

    @property
    def automatic_points(self) -> float:
        """Points the tests award (what ``grade`` scores on its own)."""
        return sum(q.points for q in self.questions if not q.manual)

    @property
    def manual_points(self) -> float:
        """Points of the written answers, awarded in review."""
        return sum(q.points for q in self.questions if q.manual)

    def question(self, qid: str) -> Question:
        for q in self.questions:
            if q.id == qid:
                return q
        raise KeyError(qid)


def cell_meta(cell) -> dict:
    meta = cell.get("metadata", {}).get(META_KEY)
    return meta if isinstance(meta, dict) else {}


def is_test_cell(cell) -> bool:
    """A cell of tests or of test setup: run by the grader, never in the student's kernel."""
    meta = cell_meta(cell)
    return cell.get("cell_type") == "code" and ("tests" in meta or "test_setup" in meta)


def _fail(path: Path, index: int | None, message: str) -> AuthoringError:
    """An authoring error at cell ``index`` (0-based), shown 1-based as Jupyter counts cells."""
    where = f"{path.name}" + (f", cell {index + 1}" if index is not None else "")
    return AuthoringError(f"{where}: {message}")


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def solution_regions(source: str, path: Path, index: int) -> list[tuple[int, int]]:
    """Line ranges ``(begin, end)`` (inclusive) of the solution markers in a cell."""
    regions, begin = [], None
    for i, line in enumerate(source.splitlines()):
        stripped = line.strip()
        if stripped == BEGIN:
            if begin is not None:
                raise _fail(path, index, f"'{BEGIN}' inside another solution region (line {i + 1})")
            begin = i
        elif stripped == END:
            if begin is None:
                raise _fail(path, index, f"'{END}' without '{BEGIN}' (line {i + 1})")
            regions.append((begin, i))
            begin = None
    if begin is not None:
        raise _fail(path, index, f"'{BEGIN}' on line {begin + 1} is never closed")
    return regions


def read_notebook(path: Path):
    try:
        return nbformat.read(str(path), as_version=4)
    except Exception as exc:
        raise AuthoringError(f"{path}: not a readable notebook ({exc})") from None


def load_assignment(path: str | Path, strict: bool = True, *, allow_empty: bool = False) -> Assignment:
    """Parse and validate one solution notebook (test cells are run to collect their tests).

    ``strict=False`` reads a student's copy for ``robotraj check``: its hidden
    tests are gone, so points need not add up, solution markers are not
    required to balance, and a written question needs no rubric (the release
    leaves rubrics out). ``allow_empty=True`` accepts a notebook without
    questions (an ungraded demo, which ``release`` still publishes); grading
    keeps refusing one.
    """
    path = Path(path)
    nb = read_notebook(path)
    questions: dict[str, Question] = {}
    pending_tests: list[TestCell] = []
    setups: list[SetupCell] = []
    extra_cells: list[tuple[str, int]] = []
    for index, cell in enumerate(nb.cells):
        meta = cell_meta(cell)
        if strict and cell.cell_type in ("code", "markdown"):
            solution_regions(cell.source, path, index)
        if not meta:
            continue
        if "test_setup" in meta:
            setups.append(_setup_cell(cell, meta, path, index))
        elif "tests" in meta:
            pending_tests.append(_test_cell(cell, meta, path, index, strict))
        elif "question" in meta:
            question = _question_cell(meta, path, index, questions, strict)
            if question is None:
                extra_cells.append((meta["question"], index))
            else:
                questions[question.id] = question
        elif not meta.get("instructor"):
            raise _fail(path, index, f"unknown robotraj metadata {sorted(meta)}")
    for qid, index in extra_cells:
        if qid not in questions:
            raise _fail(path, index, f"cell belongs to question {qid!r}, which no cell declares with points")
        questions[qid].answer_cells.append(index)
    for tc in pending_tests:
        if tc.question not in questions:
            raise _fail(path, tc.index, f"tests for unknown question {tc.question!r}")
        questions[tc.question].test_cells.append(tc)
    _attach_setups(setups, questions, path)
    ordered = list(questions.values())
    if not ordered and not allow_empty:
        raise _fail(path, None, "no questions (no cell metadata with 'question' and 'points')")
    assignment = Assignment(path.stem, path, nb, ordered, _limit_settings(nb, path))
    for q in ordered if strict else ():
        _check_points_add_up(q, path)
    return assignment


def _test_cell(cell, meta: dict, path: Path, index: int, strict: bool) -> TestCell:
    """A test cell's metadata and code, checked (it is run later to collect its tests)."""
    if cell.cell_type != "code":
        raise _fail(path, index, "a test cell must be a code cell")
    unknown = set(meta) - _TEST_KEYS
    if unknown:
        raise _fail(path, index, f"unknown keys {sorted(unknown)} in test cell metadata")
    visibility = meta.get("visibility")
    if visibility not in VISIBILITIES:
        raise _fail(path, index, f"test visibility must be 'public' or 'hidden', got {visibility!r}")
    if strict and BEGIN in cell.source:
        raise _fail(path, index, "a test cell cannot contain a solution region")
    try:
        compile(cell.source, f"<tests, cell {index + 1}>", "exec")
    except SyntaxError as exc:
        raise _fail(path, index, f"test code does not compile: {exc}") from None
    return TestCell(str(meta["tests"]), visibility, cell.source, index)


def _setup_cell(cell, meta: dict, path: Path, index: int) -> SetupCell:
    """A test-setup cell's scope, visibility and code, checked (it runs when tests are collected)."""
    if cell.cell_type != "code":
        raise _fail(path, index, "a test-setup cell must be a code cell")
    unknown = set(meta) - _SETUP_KEYS
    if unknown:
        raise _fail(path, index, f"unknown keys {sorted(unknown)} in test-setup metadata")
    scope = meta["test_setup"]
    if scope is not True and not (isinstance(scope, str) and _QUESTION_ID.match(scope)):
        raise _fail(path, index, f"test_setup must be true (every test cell) or a question id, got {scope!r}")
    visibility = meta.get("visibility")
    if visibility not in VISIBILITIES:
        raise _fail(path, index, f"test-setup visibility must be 'public' or 'hidden', got {visibility!r}")
    if BEGIN in cell.source:
        raise _fail(path, index, "a test-setup cell cannot contain a solution region")
    try:
        compile(cell.source, f"<test setup, cell {index + 1}>", "exec")
    except SyntaxError as exc:
        raise _fail(path, index, f"test-setup code does not compile: {exc}") from None
    return SetupCell(None if scope is True else scope, visibility, cell.source, index)


def _attach_setups(setups: list[SetupCell], questions: dict[str, Question], path: Path) -> None:
    """Give every question its setup cells: the notebook's, then its own, each in notebook order."""
    for s in setups:
        if s.scope is not None and s.scope not in questions:
            raise _fail(path, s.index, f"test setup for unknown question {s.scope!r}")
    for q in questions.values():
        q.setup_cells = [s for s in setups if s.scope is None] + [s for s in setups if s.scope == q.id]


def _question_cell(
    meta: dict, path: Path, index: int, questions: dict[str, Question], strict: bool = True
) -> Question | None:
    """The question a cell declares (the one carrying ``points``), or None for its further answer cells."""
    unknown = set(meta) - _ANSWER_KEYS
    if unknown:
        raise _fail(path, index, f"unknown keys {sorted(unknown)} in question metadata")
    qid = meta["question"]
    if not isinstance(qid, str) or not _QUESTION_ID.match(qid):
        raise _fail(path, index, f"question id {qid!r} must be a short identifier (letters, digits, _ . -)")
    if "points" not in meta:
        return None
    if qid in questions:
        raise _fail(path, index, f"question {qid!r} is declared twice (points given again)")
    if not _number(meta["points"]):
        raise _fail(path, index, f"points of {qid!r} must be a positive number")
    forbid = meta.get("forbid", [])
    if not isinstance(forbid, list) or not all(isinstance(m, str) and m for m in forbid):
        raise _fail(path, index, "forbid must be a list of module names")
    question = Question(qid, float(meta["points"]), str(meta.get("title", "")), tuple(forbid), [index])
    if meta.get("manual", False) is not False or "rubric" in meta or "rubric_items" in meta:
        _manual_settings(question, meta, path, index, strict)
    return question


def _manual_settings(q: Question, meta: dict, path: Path, index: int, strict: bool = True) -> None:
    """``manual``, ``rubric`` and ``rubric_items`` of a written question, checked.

    Not ``strict`` (a student's copy): the rubric may be missing, since the
    release leaves it out; the instructor's solution notebook must have one.
    """
    if meta.get("manual") is not True:
        raise _fail(path, index, f"question {q.id!r}: rubric and rubric_items belong to a question with manual: true")
    if q.forbid:
        raise _fail(path, index, f"question {q.id!r}: forbid has no effect on a manual question")
    rubric = meta.get("rubric", None if strict else "")
    if not isinstance(rubric, str) or (strict and not rubric.strip()):
        raise _fail(path, index, f"manual question {q.id!r} needs a rubric (text for the reviewer)")
    items = meta.get("rubric_items", [])
    if not isinstance(items, list) or not all(
        isinstance(i, dict) and set(i) == {"text", "points"} and isinstance(i["text"], str) and _number(i["points"])
        for i in items
    ):
        raise _fail(path, index, f"rubric_items of {q.id!r} must be a list of {{'text': ..., 'points': > 0}}")
    total = sum(i["points"] for i in items)
    if items and not math.isclose(total, q.points, rel_tol=1e-9):
        raise _fail(path, index, f"the rubric items of {q.id!r} are worth {total:g} points, the question {q.points:g}")
    q.manual, q.rubric = True, rubric.strip()
    q.rubric_items = tuple(RubricItem(i["text"], float(i["points"])) for i in items)


def _check_points_add_up(q: Question, path: Path) -> None:
    if q.manual:
        if q.test_cells:
            raise _fail(path, q.test_cells[0].index, f"question {q.id!r} is manual (scored in review) and has tests")
        return
    specs = collect_tests(q)
    if not specs:
        raise _fail(path, q.answer_cells[0], f"question {q.id!r} has no tests")
    total = sum(spec.points for _, spec in specs)
    if not math.isclose(total, q.points, rel_tol=1e-9):
        raise _fail(
            path, q.answer_cells[0], f"the tests of {q.id!r} are worth {total:g} points, the question {q.points:g}"
        )


def _limit_settings(nb, path: Path) -> dict:
    meta = nb.metadata.get(META_KEY, {})
    limits = meta.get("limits", {}) if isinstance(meta, dict) else {}
    if not isinstance(limits, dict) or set(limits) - set(LIMIT_KEYS) or not all(_number(v) for v in limits.values()):
        raise _fail(
            path, None, f"notebook metadata robotraj.limits must map some of {list(LIMIT_KEYS)} to positive numbers"
        )
    return dict(limits)


def load_assignment_lenient(path: str | Path) -> Assignment:
    """A student's copy (``strict=False``, see :func:`load_assignment`)."""
    return load_assignment(path, strict=False)


def test_namespace() -> dict:
    """What a test cell sees before its own imports."""
    ns = {name: getattr(testing, name) for name in testing.__all__}
    ns.update({"np": np, "numpy": np, "__name__": "robotraj_tests"})
    return ns


def _compiled(source: str, filename: str):
    """Compile test code so that tracebacks can quote its lines (kept in ``linecache``)."""
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    return compile(source, filename, "exec")


def test_filename(question: str, index: int) -> str:
    """The file name a test cell's code runs under (``index``: 0-based; shown 1-based, as Jupyter counts)."""
    return f"<tests of {question}, cell {index + 1}>"


def _setup_namespace(question: Question, visibility: str) -> dict:
    """A fresh test namespace after the setup cells a test cell of ``visibility`` sees."""
    namespace = test_namespace()
    for s in question.setup_cells:
        if visibility == "public" and s.visibility == "hidden":
            continue  # the student's copy has no hidden setup: public tests must run without it
        collected: list[testing.TestSpec] = []
        token = testing._collector.set(collected)
        try:
            exec(_compiled(s.source, f"<test setup, cell {s.index + 1}>"), namespace)
        except Exception as exc:
            raise AuthoringError(
                f"test setup (cell {s.index + 1}) for {question.id!r} failed: {type(exc).__name__}: {exc}"
            ) from None
        finally:
            testing._collector.reset(token)
        if collected:
            raise AuthoringError(f"test setup (cell {s.index + 1}) defines tests; put tests in test cells")
    return namespace


def collect_tests(question: Question) -> list[tuple[TestCell, testing.TestSpec]]:
    """Run the question's test cells, each in a fresh namespace after its setup cells, and return their tests."""
    found: list[tuple[TestCell, testing.TestSpec]] = []
    names: set[str] = set()
    for tc in question.test_cells:
        namespace = _setup_namespace(question, tc.visibility)
        collected: list[testing.TestSpec] = []
        token = testing._collector.set(collected)
        try:
            exec(_compiled(tc.source, test_filename(question.id, tc.index)), namespace)
        except Exception as exc:
            raise AuthoringError(
                f"tests of {question.id!r} (cell {tc.index + 1}) failed to load: {type(exc).__name__}: {exc}"
            ) from None
        finally:
            testing._collector.reset(token)
        for spec in collected:
            if spec.name in names:
                raise AuthoringError(f"question {question.id!r} has two tests named {spec.name!r}")
            names.add(spec.name)
            found.append((tc, spec))
    return found


def find_solution(name: str, solutions_dir: str | Path) -> Path:
    """``NAME`` -> ``SOLUTIONS_DIR/NAME.ipynb`` (a path to a notebook is used as is)."""
    candidate = Path(name)
    if candidate.suffix == ".ipynb" and candidate.is_file():
        return candidate
    path = Path(solutions_dir) / f"{candidate.name}.ipynb"
    if not path.is_file():
        available = sorted(p.stem for p in Path(solutions_dir).glob("*.ipynb")) if Path(solutions_dir).is_dir() else []
        hint = f"; available: {', '.join(available)}" if available else f" (no notebooks in {solutions_dir})"
        raise AuthoringError(f"no solution notebook for assignment {name!r} at {path}{hint}")
    return path
