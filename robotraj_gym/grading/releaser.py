"""Student versions of solution notebooks: ``robotraj release``.

For every ``SOLUTIONS_DIR/*.ipynb``: solution regions become a stub
(``# YOUR CODE HERE`` / ``raise NotImplementedError()`` in code, ``YOUR
ANSWER HERE`` in markdown), hidden test cells and instructor cells are
dropped, outputs and execution counts cleared, and cell metadata reduced to
the ``robotraj`` entry and tags. The output depends only on the input
notebooks, so a rerun writes byte-identical files and ``--check`` can tell
whether ``ASSIGNMENTS_DIR`` is up to date.
"""

from __future__ import annotations

import copy
import hashlib
from dataclasses import dataclass
from pathlib import Path

import nbformat

from .authoring import BEGIN, META_KEY, cell_meta, load_assignment, solution_regions

CODE_STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")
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
    if cell_meta(cell):
        meta[META_KEY] = copy.deepcopy(cell_meta(cell))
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
        if meta.get("instructor") or ("tests" in meta and meta.get("visibility") == "hidden"):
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
class ReleaseStatus:
    written: list[Path]
    stale: list[Path]  # out of date or missing (for --check)
    extra: list[Path]  # released notebooks without a solution


def release(solutions_dir: str | Path, assignments_dir: str | Path, check: bool = False) -> ReleaseStatus:
    """Write (or with ``check``, only compare) every student notebook."""
    solutions_dir, assignments_dir = Path(solutions_dir), Path(assignments_dir)
    sources = sorted(p for p in solutions_dir.glob("*.ipynb") if p.is_file())
    if not sources:
        raise FileNotFoundError(f"no solution notebooks in {solutions_dir}")
    written, stale = [], []
    for source in sources:
        target = assignments_dir / source.name
        data = release_bytes(source)
        current = target.read_bytes() if target.is_file() else None
        if current == data:
            continue
        stale.append(target)
        if not check:
            assignments_dir.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
            written.append(target)
    names = {p.name for p in sources}
    extra = (
        sorted(p for p in assignments_dir.glob("*.ipynb") if p.name not in names) if assignments_dir.is_dir() else []
    )
    return ReleaseStatus(written, stale, extra)
