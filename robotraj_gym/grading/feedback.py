"""HTML feedback for one graded submission.

The page is the student's own notebook as it ran (outputs capped, only
text and images), with a summary at the top and each question's results
after the last cell of that question. Public tests show their name and
message; a hidden test shows only "hidden test: passed/failed" and its
points: no name, code, inputs, expected values or messages. A test that
crashed (``grader_error``) reads "grader error", the grader's mistake and
not the student's failure. Submitted test and test-setup cells are left
out (the grader used the instructor's). A written (manual)
question shows "pending review" until it is scored, then its points and
the reviewer's comment.

The page must be safe to open: raw HTML in the student's markdown is
escaped (markdown formatting and math still render), harmful link targets
are neutralised, outputs are limited to plain text and base64 images by
the kernel client, and every text the grader adds is escaped. Math is
escaped exactly once (``$l_2 < l_1$`` arrives in the browser as written)
and typeset by KaTeX, which the page carries inline (script, style and
fonts), so it renders offline and as a single file.

The page is built from the report (``KEY.json``) and the submission's
sanitised cells (:func:`student_cells`), which ``grade`` keeps in
``OUT/.feedback/`` so that a review can re-render it.
"""

from __future__ import annotations

import base64
import functools
import html
import re
from pathlib import Path
from typing import Any

import nbformat

_ASSETS = Path(__file__).with_name("static_assets")
_GRADER_BLOCK = "robotraj_feedback"  # cell metadata of the blocks the grader writes (HTML, passed through)

_STATUS_NOTE = {
    "error": "this cell raised an error",
    "timeout": "this cell was stopped",
    "crashed": "this cell crashed the kernel",
    "skipped": "this cell was not run",
}


def _pts(x: float) -> str:
    return f"{x:.4g}"


def points_phrase(x: float) -> str:
    """``1 point``, ``0 points``, ``2.5 points``."""
    return f"{_pts(x)} point" + ("" if x == 1 else "s")


def _score(points: float, top: float) -> str:
    return f'<span class="pts">{_pts(points)} / {_pts(top)}</span>'


def _as_dict(result: Any) -> dict:
    return result if isinstance(result, dict) else result.to_dict()


def _title(q: dict) -> str:
    """A question's title as inline HTML (markdown and math allowed, escaped once), else its id."""
    return inline_markdown(q.get("title") or q["id"])


def inline_markdown(text: str) -> str:
    rendered = render_markdown(text).strip()
    if rendered.startswith("<p>") and rendered.endswith("</p>") and rendered.count("<p>") == 1:
        rendered = rendered[3:-4]
    return rendered


# --- the grader's blocks ------------------------------------------------------------------
#: What a hidden test that crashed says (its own message could name the test's internals).
HIDDEN_GRADER_ERROR = "the test itself failed, so it could not judge your answer: the grader's mistake, not yours"


def _verdict(t: dict) -> str:
    if t.get("grader_error"):  # the instructor's test raised: not the student's failure
        return "grader error"
    return "passed" if t["passed"] else ("partly passed" if t["points"] > 0 else "failed")


def _test_rows(q: dict) -> str:
    rows = []
    for t in q.get("tests", []):
        verdict = _verdict(t)
        if t["visibility"] == "hidden":
            label, message = f"hidden test: {verdict}", HIDDEN_GRADER_ERROR if t.get("grader_error") else ""
        else:
            label, message = f"public test {t['name']}: {verdict}", t["message"]
        shown = f"<code>{html.escape(message)}</code>" if message else ""
        kind = ' class="grader-error"' if t.get("grader_error") else ""
        rows.append(
            f"<tr{kind}><td>{html.escape(label)}</td><td>{_score(t['points'], t['max_points'])}</td>"
            f"<td>{shown}</td></tr>"
        )
    return "\n".join(rows)


def _manual_body(q: dict) -> str:
    if q.get("status") != "reviewed":
        return (
            f"<p><b>Written answer, graded by hand: pending review</b> "
            f"(worth {html.escape(points_phrase(q['max_points']))}).</p>"
        )
    parts = [f"<p><b>Written answer, graded by hand: {_score(q['points'], q['max_points'])} points.</b></p>"]
    if q.get("comment"):
        # The reviewer's comment is markdown with math, escaped like the student's text.
        parts.append(f'<div class="robotraj-comment"><b>Comment:</b> {render_markdown(q["comment"])}</div>')
    return "\n".join(parts)


def _heading_points(q: dict) -> str:
    if q.get("status") == "pending":
        return f"pending review, {html.escape(points_phrase(q['max_points']))}"
    return f"{_pts(q['points'])} / {html.escape(points_phrase(q['max_points']))}"


def question_block(q: Any) -> str:
    q = _as_dict(q)
    heading = html.escape(f"Question {q['id']}") + (f": {inline_markdown(q['title'])}" if q.get("title") else "")
    parts = [f'<div class="robotraj-question"><h3>{heading} <span class="pts">({_heading_points(q)})</span></h3>']
    if q.get("manual"):
        parts.append(_manual_body(q))
    elif q.get("forbidden"):
        parts.append(f"<p><b>0 points: forbidden use.</b> <code>{html.escape(q['forbidden'])}</code></p>")
    else:
        parts.append(f"<table>\n{_test_rows(q)}\n</table>")
    parts.append("</div>")
    return "\n".join(parts)


def _late_line(report: dict) -> str:
    late, grade = report.get("late"), report.get("grade") or {}
    if not late:
        return ""
    if not late["days_late"]:
        return f"<p>Submitted {html.escape(late['submitted'])}, on time (deadline {html.escape(late['deadline'])}).</p>"
    days = late["days_late"]
    return (
        f"<p>Submitted {html.escape(late['submitted'])}, {days} day{'s' if days != 1 else ''} after the deadline "
        f"{html.escape(late['deadline'])}: late penalty {late['penalty_fraction']:.0%} of the points earned, "
        f"{html.escape(points_phrase(grade.get('late_penalty', 0.0)))} deducted.</p>"
    )


def summary_block(result: Any) -> str:
    report = _as_dict(result)
    grade = report.get("grade") or {}
    total = grade.get("total", report["score"])
    top = grade.get("max", report["max_score"])
    rows = "\n".join(
        f'<tr><td>{_title(q)}</td><td class="pts">'
        + ("pending review" if q.get("status") == "pending" else f"{_pts(q['points'])} / {_pts(q['max_points'])}")
        + "</td></tr>"
        for q in report["questions"]
    )
    detail = ""
    if grade.get("manual_max"):
        detail = (
            f" (tests {_pts(grade['automatic'])} / {_pts(grade['automatic_max'])}, written answers "
            f"{_pts(grade['manual'])} / {_pts(grade['manual_max'])}"
            + (f"; {html.escape(points_phrase(grade['pending']))} still to be reviewed" if grade["pending"] else "")
            + ")"
        )
    student = report.get("student") or {}
    who = f"<p>{html.escape(student.get('name') or student.get('student_id', ''))}</p>" if student else ""
    notes = "".join(f"<p>{html.escape(n)}</p>" for n in report.get("notes", []))
    return (
        f'<div class="robotraj-summary"><h2>Feedback: {html.escape(report["assignment"])}</h2>{who}'
        f"<p><b>Score: {_pts(total)} / {_pts(top)}</b>{detail}</p>{_late_line(report)}{notes}"
        f"<table>\n<tr><th>question</th><th>points</th></tr>\n{rows}\n</table>"
        "<p>Hidden tests count toward the grade; only whether each passed is shown.</p></div>"
    )


# --- student markdown ---------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _markdown():
    import mistune  # nbconvert's markdown parser, so no new dependency

    # escape=True: raw HTML is shown as text; mistune also neutralises javascript:/vbscript:/data: links.
    return mistune.create_markdown(escape=True, plugins=["math", "table", "strikethrough"])


_SCRIPT_URL = re.compile(r"(?i)\b(j\s*a\s*v\s*a\s*s\s*c\s*r\s*i\s*p\s*t|v\s*b\s*s\s*c\s*r\s*i\s*p\s*t)\s*:")
_BASE64 = re.compile(r"^[A-Za-z0-9+/=\s]*$")


def render_markdown(source: str) -> str:
    """Markdown (a student's, or the notebook's own text) as safe HTML; math kept for KaTeX, escaped once."""
    return _SCRIPT_URL.sub("blocked:", str(_markdown()(_clean_str(source))))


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
    """A submitted test or test-setup cell: never shown (the grader ran the instructor's)."""
    meta = _meta(cell)
    return _get(cell, "cell_type") == "code" and ("tests" in meta or "test_setup" in meta)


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


def student_cells(executed: Any, cell_notes: list[dict] | None = None) -> list[dict]:
    """The submission's cells as the page shows them: sanitised, JSON-safe, test cells left out.

    Each is ``{"index", "cell_type", "source", "outputs", "execution_count",
    "question", "note"}``; a code cell that did not run shows no output.
    """
    notes = {c["index"]: c for c in cell_notes or []}
    source_cells = _get(executed, "cells", [])
    if not isinstance(source_cells, list):
        return []
    cells = []
    for index, cell in enumerate(source_cells):
        kind = _get(cell, "cell_type")
        if _is_test_cell(cell) or kind not in ("code", "markdown"):
            continue
        source = _text(_get(cell, "source"))
        qid = _meta(cell).get("question")
        entry = {
            "index": index,
            "cell_type": kind,
            "source": source,
            "outputs": [],
            "execution_count": None,
            "question": _clean_str(qid) if isinstance(qid, str) else None,
            "note": None,
        }
        if kind == "code":
            skipped = not source.strip() or notes.get(index, {}).get("status") == "skipped"
            entry["outputs"] = [] if skipped else _safe_outputs(_get(cell, "outputs"))
            entry["execution_count"] = None if skipped else _count(_get(cell, "execution_count"))
        if index in notes:
            note = notes[index]
            entry["note"] = _clean_str(f"grader: {_STATUS_NOTE.get(note['status'], note['status'])}: {note['message']}")
        cells.append(entry)
    return cells


def _grader_cell(html_text: str):
    return nbformat.v4.new_markdown_cell(html_text, metadata={_GRADER_BLOCK: True})


def feedback_notebook(result: Any, executed: Any = None, cells: list[dict] | None = None):
    """The notebook that becomes the HTML page (grader blocks are marked and passed through as HTML)."""
    report = _as_dict(result)
    if cells is None:
        cells = student_cells(executed, report.get("cells"))
    by_question = {q["id"]: q for q in report["questions"]}
    last_cell = {c["question"]: c["index"] for c in cells if c["question"] in by_question}
    placed_after: dict[int, list[str]] = {}
    for qid, index in last_cell.items():
        placed_after.setdefault(index, []).append(qid)
    out = [_grader_cell(summary_block(report))]
    for c in cells:
        if c["cell_type"] == "code":
            outputs = [nbformat.from_dict(o) for o in c["outputs"]]
            out.append(nbformat.v4.new_code_cell(c["source"], outputs=outputs, execution_count=c["execution_count"]))
        else:
            out.append(nbformat.v4.new_markdown_cell(c["source"]))
        if c["note"]:
            out.append(_grader_cell(f'<p class="robotraj-note"><code>{html.escape(c["note"])}</code></p>'))
        for qid in placed_after.get(c["index"], []):
            out.append(_grader_cell(question_block(by_question[qid])))
    unplaced = [q for q in report["questions"] if q["id"] not in last_cell]
    if unplaced:
        out.append(_grader_cell("<h2>Questions not found in the notebook</h2>"))
        out += [_grader_cell(question_block(q)) for q in unplaced]
    return nbformat.v4.new_notebook(cells=out, metadata={"language_info": {"name": "python"}})


def _markdown_filter(context, source):
    """nbconvert's markdown2html for this page: grader blocks as they are, everything else escaped."""
    cell = context.get("cell", {})
    if cell.get("metadata", {}).get(_GRADER_BLOCK):
        return source
    return render_markdown(source)


@functools.lru_cache(maxsize=1)
def _exporter():
    import jinja2
    from nbconvert import HTMLExporter  # lazy: nbconvert is heavy, and only pages need it

    # "basic": the cells only; the document around them (styles, KaTeX) is ours, with nothing from a CDN.
    return HTMLExporter(template_name="basic", filters={"markdown2html": jinja2.pass_context(_markdown_filter)})


@functools.lru_cache(maxsize=1)
def katex_css() -> str:
    """KaTeX's stylesheet with its woff2 fonts inlined as data URIs (the woff/ttf fallbacks dropped)."""
    css = (_ASSETS / "katex" / "katex.min.css").read_text()

    def inline(match: re.Match) -> str:
        data = base64.b64encode((_ASSETS / "katex" / "fonts" / f"{match.group(1)}.woff2").read_bytes()).decode()
        return f'src:url(data:font/woff2;base64,{data}) format("woff2")'

    return re.sub(r'src:url\(fonts/([A-Za-z0-9_-]+)\.woff2\) format\("woff2"\)[^;}]*', inline, css)


@functools.lru_cache(maxsize=1)
def katex_js() -> str:
    return (_ASSETS / "katex" / "katex.min.js").read_text()


#: Typesets every element the markdown renderer marked as math (nothing else: a "$5" in text stays text).
RENDER_MATH_JS = r"""
(function () {
  var els = document.querySelectorAll(".math");
  for (var i = 0; i < els.length; i++) {
    var el = els[i], tex = el.textContent.trim(), display = el.tagName === "DIV";
    if (tex.slice(0, 2) === "$$" && tex.slice(-2) === "$$") { tex = tex.slice(2, -2); display = true; }
    else if (tex.slice(0, 2) === "\\[" || tex.slice(0, 2) === "\\(") { tex = tex.slice(2, -2); }
    else if (tex[0] === "$" && tex.slice(-1) === "$") { tex = tex.slice(1, -1); }
    katex.render(tex, el, {displayMode: display, throwOnError: false});
  }
})();
"""

PAGE_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;max-width:62rem;margin:1.5rem auto;padding:0 1rem;
line-height:1.45;color:#1f2328}
.cell{margin:.5rem 0}.prompt{color:#57606a;font:12px monospace;min-width:6em}
.input_area,.highlight{background:#f6f8fa;border:1px solid #d0d7de;border-radius:4px;overflow-x:auto}
.highlight pre{margin:0;padding:.45rem .6rem;font-size:13px}
.output_area pre{margin:0;padding:.25rem .6rem;white-space:pre-wrap;font-size:13px}
.output_stderr pre{background:#fff1f0}.output_png img,.output_jpeg img{max-width:100%}
.text_cell_render table{border-collapse:collapse}.text_cell_render td,.text_cell_render th{border:1px solid #d0d7de;
padding:2px 8px}
.robotraj-summary,.robotraj-question{border-left:4px solid #0969da;background:#f3f8ff;padding:.4rem .9rem;margin:.8rem 0}
.robotraj-summary table,.robotraj-question table{border-collapse:collapse}
.robotraj-summary td,.robotraj-summary th,.robotraj-question td{text-align:left;vertical-align:top;padding:2px 14px 2px 0}
.pts{white-space:nowrap}.robotraj-question code{white-space:pre-wrap}.robotraj-note code{color:#a33}
.robotraj-comment{background:#fff;border:1px solid #d0d7de;padding:.3rem .6rem}
.ansi-red-fg{color:#c33}.ansi-green-fg{color:#2a2}.ansi-blue-fg{color:#36c}.ansi-cyan-fg{color:#088}
"""


@functools.lru_cache(maxsize=1)
def _pygments_css() -> str:
    from pygments.formatters import HtmlFormatter  # type: ignore[import-untyped]

    return HtmlFormatter(style="default").get_style_defs(".highlight")


def page(title: str, body: str) -> str:
    """A standalone HTML document around ``body``: our styles, KaTeX inline, math typeset on load."""
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{html.escape(title)}</title>\n<style>{PAGE_CSS}{_pygments_css()}</style>\n"
        f"<style>{katex_css()}</style>\n</head>\n<body>\n{body}\n"
        f"<script>{katex_js()}</script>\n<script>{RENDER_MATH_JS}</script>\n</body></html>\n"
    )


def render_feedback(report: dict, cells: list[dict]) -> str:
    """The page of one report and its sanitised cells (used after a review, without the notebook)."""
    body, _ = _exporter().from_notebook_node(feedback_notebook(report, cells=cells))
    return _clean_str(page(f"Feedback {report['key']}", body))  # the grader's notes quote the kernel's messages too


def feedback_html(result: Any, executed: Any) -> str:
    report = _as_dict(result)
    return render_feedback(report, student_cells(executed, report.get("cells")))
