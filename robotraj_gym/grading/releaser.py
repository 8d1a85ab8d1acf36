"""Student versions of solution notebooks: ``robotraj release``.

For every ``SOLUTIONS_DIR/*.ipynb``: solution regions become a stub
(``# YOUR CODE HERE`` / ``raise NotImplementedError()`` in code, ``YOUR
ANSWER HERE`` in markdown), hidden test cells and instructor cells are
dropped, outputs and execution counts cleared, and cell metadata reduced to
the ``robotraj`` entry (without the rubrics of written questions: the
grader and the review page read them from the solution) and tags. The output depends only on the input
notebooks, so a rerun writes byte-identical files and ``--check`` can tell
whether ``ASSIGNMENTS_DIR`` is up to date.

Before it writes a student version, ``release`` grades the solution notebook
against its own hidden and public tests, in the sandbox ``grade`` uses
(bubblewrap where it can run, else the local sandbox), and refuses to write
unless the solution earns every automatic point: a test that fails on the
solution, or raises anything but an assertion failure (a helper it cannot
see, an IndexError in the test), is an authoring error, reported with the
test's line and traceback. ``--check`` only compares files unless asked to
self-test too.
"""

from __future__ import annotations

import asyncio
import contextlib
import copy
import ctypes
import dataclasses
import hashlib
import math
import os
import secrets
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import nbformat

from . import isolation
from .authoring import BEGIN, META_KEY, cell_meta, load_assignment, solution_regions

if TYPE_CHECKING:  # the kernel machinery loads only when a self-test runs: --check stays light
    from .kernel import Limits
    from .runner import SubmissionResult

CODE_STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")
#: Cell metadata the student version leaves out: the marking scheme of a written answer stays with the instructor.
INSTRUCTOR_ONLY_KEYS = ("rubric", "rubric_items")
MARKDOWN_STUB = ("YOUR ANSWER HERE",)


def _stub_regions(source: str, stub: tuple[str, ...], path: Path, index: int) -> str:
    lines = source.splitlines()
    regions = solution_regions(source, path, index)
    for begin, end in reversed(regions):
        indent = lines[begin][: len(lines[begin]) - len(lines[begin].lstrip())]
        lines[begin : end + 1] = [indent + s for s in stub]
    return "\n".join(lines)


def _student_meta(cell) -> dict:
    meta: dict[str, object] = {}
    robotraj = {k: copy.deepcopy(v) for k, v in cell_meta(cell).items() if k not in INSTRUCTOR_ONLY_KEYS}
    if robotraj:
        meta[META_KEY] = robotraj
    tags = cell.get("metadata", {}).get("tags")
    if tags:
        meta["tags"] = list(tags)
    return meta


def _cell_id(name: str, index: int, cell) -> str:
    existing = cell.get("id")
    if isinstance(existing, str) and existing:
        return existing
    return hashlib.sha1(f"{name}:{index}".encode()).hexdigest()[:12]


def student_notebook(solution_path: str | Path):
    """The released notebook for one solution notebook (validated first)."""
    path = Path(solution_path)
    assignment = load_assignment(path, allow_empty=True)  # ungraded notebooks (demos) are released too
    nb = assignment.notebook
    cells = []
    for index, cell in enumerate(nb.cells):
        meta = cell_meta(cell)
        grader_only = "tests" in meta or "test_setup" in meta
        if meta.get("instructor") or (grader_only and meta.get("visibility") == "hidden"):
            continue
        cid = _cell_id(assignment.name, index, cell)
        if cell.cell_type == "code":
            source = _stub_regions(cell.source, CODE_STUB, path, index)
            new = nbformat.v4.new_code_cell(source, metadata=_student_meta(cell), id=cid)
        elif cell.cell_type == "markdown":
            source = _stub_regions(cell.source, MARKDOWN_STUB, path, index)
            new = nbformat.v4.new_markdown_cell(source, metadata=_student_meta(cell), id=cid)
        else:
            new = nbformat.v4.new_raw_cell(cell.source, metadata=_student_meta(cell), id=cid)
        cells.append(new)
    kernelspec = nb.metadata.get("kernelspec") or {"name": "python3", "display_name": "Python 3", "language": "python"}
    metadata = {
        "kernelspec": dict(kernelspec),
        "language_info": {"name": "python"},
        META_KEY: {"assignment": assignment.name, **({"limits": assignment.limits} if assignment.limits else {})},
    }
    out = nbformat.v4.new_notebook(cells=cells, metadata=metadata)
    out.nbformat, out.nbformat_minor = 4, 5
    nbformat.validate(out)
    return out


def release_bytes(solution_path: str | Path) -> bytes:
    text = nbformat.writes(student_notebook(solution_path))
    if BEGIN in text:  # a marker left over means a region was not replaced
        raise AssertionError(f"{solution_path}: solution marker left in the release")
    return (text if text.endswith("\n") else text + "\n").encode("utf-8")


@dataclass
class SelfTest:
    """A solution notebook graded against its own tests (``problems`` empty: full marks, no grader error)."""

    solution: Path
    score: float
    max_score: float
    seed: int
    isolation: str
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems

    def explain(self) -> str:
        head = (
            f"{self.solution.name}: the solution earns {self.score:g} of {self.max_score:g} automatic points "
            f"against its own tests (seed {self.seed}, {self.isolation} sandbox)"
        )
        return "\n".join([head, *("  " + p.replace("\n", "\n    ") for p in self.problems)])


def _problems(result: SubmissionResult) -> list[str]:
    problems = [f"authoring error in a test: {e}" for e in result.grader_errors]
    for q in result.questions:
        for t in q.tests:
            if not t.passed and not t.grader_error:
                problems.append(f"{q.id}: {t.visibility} test {t.name} fails on the solution: {t.message}")
    problems += [f"note: {n}" for n in result.notes]
    if problems:  # context: solution cells that raised (some may do so on purpose)
        problems += [f"cell {c['index'] + 1} of the solution: {c['status']}: {c['message']}" for c in result.cells]
    return problems


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers, so that text C code printed leaves before file descriptor 1 changes."""
    if os.name == "posix":
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def _stdout_to_stderr():
    """File descriptor 1 on stderr while test code runs: C code it calls (PyBullet's banner) prints there."""
    sys.stdout.flush()
    _flush_c_stdio()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)


def sandbox_mode() -> str:
    """The isolation ``grade`` would use here: bubblewrap when it can run, else the local sandbox."""
    try:
        isolation.require()
    except isolation.SandboxUnavailableError:
        return "local"
    return "bubblewrap"


def self_test(
    solution_path: str | Path, *, limits: Limits | None = None, seed: int | None = None, mode: str | None = None
) -> SelfTest:
    """Grade a solution notebook against its own hidden and public tests, as ``grade`` would."""
    from .kernel import Limits  # lazy: jupyter_client, zmq and nbclient
    from .rundir import RunFolder
    from .runner import grade_notebook

    path = Path(solution_path).resolve()
    assignment = load_assignment(path, allow_empty=True)
    seed = secrets.randbits(63) if seed is None else int(seed)
    mode = mode or sandbox_mode()
    if not assignment.questions:
        return SelfTest(path, 0.0, 0.0, seed, mode)  # an ungraded demo: nothing to earn
    limits = dataclasses.replace((limits or Limits()).with_settings(assignment.limits), isolation=mode)
    with RunFolder() as run_folder, _stdout_to_stderr():
        result, _ = asyncio.run(
            grade_notebook(
                assignment, path, key=path.stem, seed=seed, limits=limits, run_root=run_folder.path, private=[]
            )
        )
    # Written answers are scored in review, so the solution can only earn (and must earn) the automatic points.
    automatic = assignment.automatic_points
    problems = _problems(result)
    if not problems and not math.isclose(result.score, automatic, rel_tol=1e-9, abs_tol=1e-9):
        problems.append(f"the score is {result.score:g}, not {automatic:g} (every automatic point)")
    return SelfTest(path, result.score, automatic, seed, mode, problems)


@dataclass
class ReleaseStatus:
    written: list[Path]
    stale: list[Path]  # out of date or missing (for --check)
    extra: list[Path]  # released notebooks without a solution
    self_tests: list[SelfTest] = field(default_factory=list)

    @property
    def refused(self) -> list[SelfTest]:
        """Solutions whose self-test failed: their student versions were not written."""
        return [t for t in self.self_tests if not t.passed]


def release(
    solutions_dir: str | Path,
    assignments_dir: str | Path,
    check: bool = False,
    *,
    self_test_solutions: bool | None = None,
    limits: Limits | None = None,
    seed: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> ReleaseStatus:
    """Write (or with ``check``, only compare) every student notebook.

    ``self_test_solutions`` (default: when writing, not with ``check``)
    first grades every graded solution against its own tests (see
    :func:`self_test`); a solution that does not earn full marks is not
    written (it is listed in :attr:`ReleaseStatus.refused`, and with
    ``check`` it counts as out of date). ``progress`` is told the name of
    each notebook before its self-test.
    """
    solutions_dir, assignments_dir = Path(solutions_dir), Path(assignments_dir)
    sources = sorted(p for p in solutions_dir.glob("*.ipynb") if p.is_file())
    if not sources:
        raise FileNotFoundError(f"no solution notebooks in {solutions_dir}")
    with _stdout_to_stderr():  # loading runs the test cells, and some build a simulator
        released = {source: release_bytes(source) for source in sources}  # validates every notebook first
    run_self_test = (not check) if self_test_solutions is None else self_test_solutions
    tests: list[SelfTest] = []
    if run_self_test:
        mode = sandbox_mode()
        for source in sources:
            if progress is not None:
                progress(source.stem)
            tests.append(self_test(source, limits=limits, seed=seed, mode=mode))
    refused = {t.solution for t in tests if not t.passed}
    written, stale = [], []
    for source, data in released.items():
        target = assignments_dir / source.name
        current = target.read_bytes() if target.is_file() else None
        if current == data:
            continue
        stale.append(target)
        if not check and source.resolve() not in refused:
            assignments_dir.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            written.append(target)
    names = {p.name for p in sources}
    extra = (
        sorted(p for p in assignments_dir.glob("*.ipynb") if p.name not in names) if assignments_dir.is_dir() else []
    )
    return ReleaseStatus(written, stale, extra, tests)
