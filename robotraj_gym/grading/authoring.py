"""The authoring format of ``solutions/*.ipynb``, read into an :class:`Assignment`.

Everything the grader needs lives in the ``robotraj`` entry of cell metadata:

* an **answer cell** declares a question:
  ``{"robotraj": {"question": "blend_time", "points": 4, "forbid": ["robotraj_gym.planning"]}}``
  (``forbid`` is optional; more cells of the same question carry just
  ``{"question": "blend_time"}``). Its solution sits between the lines
  ``### BEGIN SOLUTION`` and ``### END SOLUTION``;
* a **test cell** holds tests of one question:
  ``{"robotraj": {"tests": "blend_time", "visibility": "public"}}`` or
  ``"hidden"``. Its code defines functions decorated with
  ``@test(points=...)`` (see :mod:`robotraj_gym.grading.testing`); the test
  points of a question must add up to the question's points;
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
_ANSWER_KEYS = {"question", "points", "forbid", "title"}
_TEST_KEYS = {"tests", "visibility"}


class AuthoringError(ValueError):
    """A solution notebook does not follow the authoring format."""


@dataclass
class TestCell:
    question: str
    visibility: str
    source: str
    index: int  # position in the solution notebook


@dataclass
class Question:
    id: str
    points: float
    title: str = ""
    forbid: tuple[str, ...] = ()
    answer_cells: list[int] = field(default_factory=list)
    test_cells: list[TestCell] = field(default_factory=list)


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

    def question(self, qid: str) -> Question:
        for q in self.questions:
            if q.id == qid:
                return q
        raise KeyError(qid)


def cell_meta(cell) -> dict:
    meta = cell.get("metadata", {}).get(META_KEY)
    return meta if isinstance(meta, dict) else {}


def is_test_cell(cell) -> bool:
    return cell.get("cell_type") == "code" and "tests" in cell_meta(cell)


def _fail(path: Path, index: int | None, message: str) -> AuthoringError:
    where = f"{path.name}" + (f", cell {index}" if index is not None else "")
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
    tests are gone, so points need not add up and solution markers are not
    required to balance. ``allow_empty=True`` accepts a notebook without
    questions (an ungraded demo, which ``release`` still publishes); grading
    keeps refusing one.
    """
    path = Path(path)
    nb = read_notebook(path)
    questions: dict[str, Question] = {}
    pending_tests: list[TestCell] = []
    extra_cells: list[tuple[str, int]] = []
    for index, cell in enumerate(nb.cells):
        meta = cell_meta(cell)
        if strict and cell.cell_type in ("code", "markdown"):
            solution_regions(cell.source, path, index)
        if not meta:
            continue
        if "tests" in meta:
            pending_tests.append(_test_cell(cell, meta, path, index, strict))
        elif "question" in meta:
            question = _question_cell(meta, path, index, questions)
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
        compile(cell.source, f"<tests, cell {index}>", "exec")
    except SyntaxError as exc:
        raise _fail(path, index, f"test code does not compile: {exc}") from None
    return TestCell(str(meta["tests"]), visibility, cell.source, index)


def _question_cell(meta: dict, path: Path, index: int, questions: dict[str, Question]) -> Question | None:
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
    return Question(qid, float(meta["points"]), str(meta.get("title", "")), tuple(forbid), [index])


def _check_points_add_up(q: Question, path: Path) -> None:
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
    return load_assignment(path, strict=False)


def test_namespace() -> dict:
    """What a test cell sees before its own imports."""
    ns = {name: getattr(testing, name) for name in testing.__all__}
    ns.update({"np": np, "numpy": np, "__name__": "robotraj_tests"})
    return ns


def collect_tests(question: Question) -> list[tuple[TestCell, testing.TestSpec]]:
    """Run the question's test cells in fresh namespaces and return their tests in order."""
    found: list[tuple[TestCell, testing.TestSpec]] = []
    names: set[str] = set()
    for tc in question.test_cells:
        collected: list[testing.TestSpec] = []
        token = testing._collector.set(collected)
        try:
            exec(compile(tc.source, f"<tests of {question.id}, cell {tc.index}>", "exec"), test_namespace())
        except Exception as exc:
            raise AuthoringError(
                f"tests of {question.id!r} (cell {tc.index}) failed to load: {type(exc).__name__}: {exc}"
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
