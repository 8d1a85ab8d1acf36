"""HTML feedback for one graded submission (nbconvert).

The page is the student's own notebook as it ran (outputs capped, only
text and images), with a summary at the top and each question's results
after the last cell of that question. Public tests show their name and
message; a hidden test shows only "hidden test: passed/failed" and its
points: no name, code, inputs, expected values or messages. Submitted test
cells are left out (the grader used the instructor's).

The page must be safe to open: raw HTML in the student's markdown is
escaped (markdown formatting still renders), script-like link targets are
neutralised, outputs are limited to plain text and base64 images by the
kernel client, and every text the grader adds is escaped.
"""

from __future__ import annotations

import functools
import html
import re
from typing import Any

import nbformat

from .runner import QuestionResult, SubmissionResult

_STATUS_NOTE = {
    "error": "this cell raised an error",
    "timeout": "this cell was stopped",
    "crashed": "this cell crashed the kernel",
    "skipped": "this cell was not run",
}


def _pts(x: float) -> str:
    return f"{x:.4g}"


def _test_rows(q: QuestionResult) -> str:
    rows = []
    for t in q.tests:
        verdict = "passed" if t.passed else ("partly passed" if t.points > 0 else "failed")
        points = f"{_pts(t.points)} / {_pts(t.max_points)}"
        if t.visibility == "hidden":
            label, message = f"hidden test: {verdict}", ""
        else:
            label, message = f"public test {t.name}: {verdict}", t.message
        shown = f"<code>{html.escape(message)}</code>" if message else ""
        rows.append(f"<tr><td>{html.escape(label)}</td><td>{html.escape(points)}</td><td>{shown}</td></tr>")
    return "\n".join(rows)


def question_block(q: QuestionResult) -> str:
    title = f"Question {q.id}" + (f": {q.title}" if q.title else "")
    parts = [
        f'<div class="robotraj-question"><h3>{html.escape(title)} ({_pts(q.points)} / {_pts(q.max_points)} points)</h3>'
    ]
    if q.forbidden:
        parts.append(f"<p><b>0 points: forbidden use.</b> <code>{html.escape(q.forbidden)}</code></p>")
    else:
        parts.append(f"<table>\n{_test_rows(q)}\n</table>")
    parts.append("</div>")
    return "\n".join(parts)


_STYLE = (
    "<style>.robotraj-summary table, .robotraj-question table {margin-left: 0; border-collapse: collapse}"
    " .robotraj-summary td, .robotraj-question td {text-align: left; vertical-align: top; padding: 2px 12px 2px 0}"
    " .robotraj-question code {white-space: pre-wrap} .robotraj-note code {color: #a33}</style>"
)


def summary_block(result: SubmissionResult) -> str:
    rows = "\n".join(
        f"<tr><td>{html.escape(q.id)}</td><td>{_pts(q.points)} / {_pts(q.max_points)}</td></tr>"
        for q in result.questions
    )
    notes = "".join(f"<p>{html.escape(n)}</p>" for n in result.notes)
    return (
        f'{_STYLE}<div class="robotraj-summary"><h2>Feedback: {html.escape(result.assignment)}</h2>'
        f"<p><b>Score: {_pts(result.score)} / {_pts(result.max_score)}</b></p>{notes}"
        f"<table>\n<tr><td><b>question</b></td><td><b>points</b></td></tr>\n{rows}\n</table>"
        "<p>Hidden tests count toward the grade; only whether each passed is shown.</p></div>"
    )


_SCRIPT_URL = re.compile(
    r"(?i)\b(j\s*a\s*v\s*a\s*s\s*c\s*r\s*i\s*p\s*t|v\s*b\s*s\s*c\s*r\s*i\s*p\s*t|d\s*a\s*t\s*a)\s*:"
)
_BASE64 = re.compile(r"^[A-Za-z0-9+/=\s]*$")


def safe_markdown(source: str) -> str:
    """Student markdown with raw HTML shown as text and script URLs disabled."""
    return _SCRIPT_URL.sub("blocked:", html.escape(source, quote=False))


# --- student-controlled fields -------------------------------------------------------------
# The executed notebook is the submission with the outputs of the cells that ran; everything
# else in it (cells that were not run, their outputs, counts, ids, metadata) is whatever the
# student's file says. The page reads those fields only through the helpers below, which turn
# anything malformed into something nbformat accepts, so a forged field can cost its own
# display but never the page.
_MAX_COUNT = 10**9
_IMAGE_MIMES = ("image/png", "image/jpeg")


def _clean_str(value: str) -> str:
    """``value`` without lone surrogates (they cannot be written as UTF-8)."""
    return value.encode("utf-8", "replace").decode("utf-8")


def _text(value: Any) -> str:
    """A string field of the notebook format (a string, or a list of strings), else empty."""
    if isinstance(value, str):
        return _clean_str(value)
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return _clean_str("".join(value))
    return ""


def _count(value: Any) -> int | None:
    """An execution count: a plausible non-negative integer, else none."""
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < _MAX_COUNT:
        return value
    return None


def _get(mapping: Any, key: str, default: Any = None) -> Any:
    return mapping.get(key, default) if isinstance(mapping, dict) else default


def _meta(cell: Any) -> dict:
    meta = _get(_get(cell, "metadata"), "robotraj")
    return meta if isinstance(meta, dict) else {}


def _is_test_cell(cell: Any) -> bool:
    return _get(cell, "cell_type") == "code" and "tests" in _meta(cell)


def _safe_output(out: Any):
    """One output rebuilt from its readable fields (text and base64 images only), or None."""
    kind = _get(out, "output_type")
    if kind == "stream":
        name = _get(out, "name")
        return nbformat.v4.new_output(
            "stream", name=name if name in ("stdout", "stderr") else "stdout", text=_text(_get(out, "text"))
        )
    if kind == "error":
        tb = _get(out, "traceback")
        lines = (
            [_clean_str(t) for t in tb if isinstance(t, str)]
            if isinstance(tb, list)
            else ([_clean_str(tb)] if isinstance(tb, str) else [])
        )
        return nbformat.v4.new_output(
            "error", ename=_text(_get(out, "ename")), evalue=_text(_get(out, "evalue")), traceback=lines
        )
    if kind not in ("display_data", "execute_result"):
        return None
    data = _get(out, "data")
    kept = {}
    if isinstance(data, dict):
        text = _text(data.get("text/plain")) if "text/plain" in data else None
        if text is not None:
            kept["text/plain"] = text
        for mime in _IMAGE_MIMES:
            value = data.get(mime)
            if isinstance(value, str) and _BASE64.match(value):
                kept[mime] = value
    if not kept:
        return None
    if kind == "execute_result":
        return nbformat.v4.new_output("execute_result", data=kept, execution_count=_count(_get(out, "execution_count")))
    return nbformat.v4.new_output("display_data", data=kept)


def _safe_outputs(outputs: Any) -> list:
    if not isinstance(outputs, list):
        return []
    return [kept for kept in map(_safe_output, outputs) if kept is not None]


def feedback_notebook(result: SubmissionResult, executed: Any):
    """The notebook that becomes the HTML page."""
    cells = [nbformat.v4.new_markdown_cell(summary_block(result))]
    by_question = {q.id: q for q in result.questions}
    last_cell: dict[str, int] = {}
    notes = {c["index"]: c for c in result.cells}
    source_cells = _get(executed, "cells", [])
    if not isinstance(source_cells, list):
        source_cells = []
    for index, cell in enumerate(source_cells):
        qid = _meta(cell).get("question")
        if isinstance(qid, str) and qid in by_question and not _is_test_cell(cell):
            last_cell[qid] = index
    placed_after: dict[int, list[str]] = {}
    for qid, index in last_cell.items():
        placed_after.setdefault(index, []).append(qid)
    for index, cell in enumerate(source_cells):
        kind = _get(cell, "cell_type")
        if _is_test_cell(cell) or kind not in ("code", "markdown"):
            continue
        source = _text(_get(cell, "source"))
        if kind == "code":
            skipped = not source.strip() or notes.get(index, {}).get("status") == "skipped"
            outputs = [] if skipped else _safe_outputs(_get(cell, "outputs"))  # a cell that did not run shows no output
            count = None if skipped else _count(_get(cell, "execution_count"))
            cells.append(nbformat.v4.new_code_cell(source, outputs=outputs, execution_count=count))
        else:
            cells.append(nbformat.v4.new_markdown_cell(safe_markdown(source)))
        if index in notes:
            note = notes[index]
            text = f"grader: {_STATUS_NOTE.get(note['status'], note['status'])}: {note['message']}"
            cells.append(
                nbformat.v4.new_markdown_cell(
                    f'<p class="robotraj-note"><code>{html.escape(_clean_str(text))}</code></p>'
                )
            )
        for qid in placed_after.get(index, []):
            cells.append(nbformat.v4.new_markdown_cell(question_block(by_question[qid])))
    unplaced = [q for q in result.questions if q.id not in last_cell]
    if unplaced:
        cells.append(nbformat.v4.new_markdown_cell("<h2>Questions not found in the notebook</h2>"))
        cells += [nbformat.v4.new_markdown_cell(question_block(q)) for q in unplaced]
    nb = nbformat.v4.new_notebook(cells=cells, metadata={"language_info": {"name": "python"}})
    return nb


@functools.lru_cache(maxsize=1)
def _exporter():
    from nbconvert import HTMLExporter  # lazy: nbconvert is heavy, and only pages need it

    # nbconvert's own sanitizer escapes headings and paragraphs too; the cells are made safe above.
    return HTMLExporter(template_name="classic")


def feedback_html(result: SubmissionResult, executed: Any) -> str:
    body, _ = _exporter().from_notebook_node(
        feedback_notebook(result, executed), resources={"metadata": {"name": f"Feedback {result.key}"}}
    )
    return _clean_str(body)  # the grader's notes quote the kernel's messages too
