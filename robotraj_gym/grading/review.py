"""Scoring written (manual) answers: ``robotraj review GRADES_DIR``.

Every score lives in one file, ``GRADES_DIR/review.json``::

    {"version": 1, "assignment": "03_lspb",
     "scores": {"<submission key>": {"<question id>": {"points": 2.0, "comment": "...", "at": "<ISO time>"}}}}

It is the only state of a review: the reports, ``grades.csv`` and the
feedback pages are re-rendered from it after each score. Each change is
read-modify-write under an exclusive lock (``review.json.lock``, flock) and
written through a temporary file and ``os.replace``, so concurrent edits (two
browser tabs, the command line beside the server) never lose one another's
scores, and a killed server loses nothing already saved.

:func:`record` is the scriptable entry (``--submission --question --points
[--comment]``); :func:`create_app` is the local web page (Flask) of
``--serve``: one question at a time across all submissions, the answer
rendered with its math, the rubric beside it, saved as you type.
"""

from __future__ import annotations

import contextlib
import html
import json
import secrets
import threading
from datetime import datetime
from pathlib import Path

from .. import validation
from . import gradebook

REVIEW_FILE = "review.json"
_THREAD_LOCK = threading.Lock()  # flock excludes other processes (and other open files); this, our own threads


@contextlib.contextmanager
def locked(grades_dir: Path):
    """Hold the review lock of ``grades_dir`` (exclusive, across processes where fcntl exists)."""
    with _THREAD_LOCK, open(grades_dir / f"{REVIEW_FILE}.lock", "a+") as handle:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: one process at a time is the user's job there
            yield
            return
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _read(grades_dir: Path) -> dict:
    path = Path(grades_dir) / REVIEW_FILE
    if not path.is_file():
        return {"version": 1, "scores": {}}
    data = json.loads(path.read_text())
    data.setdefault("scores", {})
    return data


def load_reviews(grades_dir: str | Path) -> dict[str, dict[str, dict]]:
    """submission key -> question id -> ``{"points", "comment", "at"}`` (empty when nothing is reviewed)."""
    return _read(Path(grades_dir))["scores"]


def _check(manifest: gradebook.Manifest, submission: str, question: str, points) -> tuple[dict, float | None]:
    validation.choice("submission", submission, manifest.keys, hint=f"the submissions of {manifest.assignment}")
    ids = [q["id"] for q in manifest.questions]
    if question in ids and question not in manifest.manual_ids:
        raise validation.InvalidArgumentError(
            f"question {question!r} is scored by its tests, not in review; "
            f"the written questions are {', '.join(manifest.manual_ids) or 'none'}",
            argument="question",
            asked=question,
        )
    validation.choice("question", question, manifest.manual_ids, hint="the written (manual) questions")
    meta = manifest.question(question)
    if points is None:
        return meta, None
    value = validation.in_range("points", points, 0.0, meta["points"], what=f"the score of {question}")
    return meta, value


def record(
    grades_dir: str | Path,
    submission: str,
    question: str,
    points: float | None,
    comment: str | None = None,
    *,
    render: bool = True,
) -> dict:
    """Score (``points`` None: clear) one written answer; re-renders that submission. Returns :func:`progress`.

    ``comment=None`` keeps the comment already given. Raises
    :class:`~robotraj_gym.validation.InvalidArgumentError` for an unknown
    submission or question, or points outside ``0..max``.
    """
    grades_dir = Path(grades_dir)
    manifest = gradebook.Manifest.load(grades_dir)
    _check(manifest, submission, question, points)
    with locked(grades_dir):
        data = _read(grades_dir)
        data["assignment"] = manifest.assignment
        entries = data["scores"].setdefault(submission, {})
        old = entries.get(question, {})
        if points is None:
            entries.pop(question, None)
        else:
            entries[question] = {
                "points": float(points),
                "comment": old.get("comment", "") if comment is None else str(comment),
                "at": datetime.now().astimezone().isoformat(timespec="seconds"),
            }
        if not entries:
            data["scores"].pop(submission, None)
        gradebook.write_json(grades_dir / REVIEW_FILE, data)
        if render:
            rerender(grades_dir, [submission], manifest=manifest, reviews=data["scores"])
    return progress(grades_dir, manifest)


def progress(grades_dir: str | Path, manifest: gradebook.Manifest | None = None) -> dict:
    """How many written answers are scored: in all, and per question."""
    manifest = manifest or gradebook.Manifest.load(grades_dir)
    reviews = load_reviews(grades_dir)
    per = {qid: sum(1 for k in manifest.keys if qid in reviews.get(k, {})) for qid in manifest.manual_ids}
    return {
        "reviewed": sum(per.values()),
        "total": len(manifest.keys) * len(manifest.manual_ids),
        "per_question": per,
        "submissions": len(manifest.keys),
    }


def rerender(
    grades_dir: str | Path,
    keys: list[str] | None = None,
    *,
    manifest: gradebook.Manifest | None = None,
    reviews: dict | None = None,
) -> None:
    """Merge the reviews into the reports of ``keys`` (default all), their pages, and grades.csv."""
    from .feedback import render_feedback  # lazy: nbconvert

    grades_dir = Path(grades_dir)
    manifest = manifest or gradebook.Manifest.load(grades_dir)
    reviews = load_reviews(grades_dir) if reviews is None else reviews
    for key in manifest.keys if keys is None else keys:
        path = grades_dir / f"{key}.json"
        if not path.is_file():
            continue
        report = json.loads(path.read_text())
        gradebook.merge(report, manifest.questions, reviews.get(key, {}), report.get("late"))
        gradebook.write_json(path, report)
        cells_path = grades_dir / gradebook.CELLS_DIR / f"{key}.json"
        if cells_path.is_file() and (grades_dir / f"{key}.html").is_file():
            cells = json.loads(cells_path.read_text())
            gradebook.write_atomic(grades_dir / f"{key}.html", render_feedback(report, cells))
    gradebook.write_grades_csv(grades_dir, manifest, gradebook.load_reports(grades_dir, manifest))


# --- the review page ----------------------------------------------------------------------------------
def _cells(grades_dir: Path, key: str) -> list[dict]:
    path = grades_dir / gradebook.CELLS_DIR / f"{key}.json"
    return json.loads(path.read_text()) if path.is_file() else []


def answer_html(cells: list[dict], question: str) -> tuple[str, bool]:
    """The student's answer cells of ``question`` as safe HTML, and whether they hold anything of theirs."""
    from .feedback import render_markdown

    parts, answered = [], False
    for c in cells:
        if c.get("question") != question:
            continue
        source = c.get("source", "")
        if source.strip() and "YOUR ANSWER HERE" not in source and "YOUR CODE HERE" not in source:
            answered = True
        if c["cell_type"] == "markdown":
            parts.append(f'<div class="md">{render_markdown(source)}</div>')
        else:
            parts.append(_code_html(c))
    if not parts:
        return '<p class="missing">No cell of this submission belongs to this question.</p>', False
    return "\n".join(parts), answered


def _code_html(cell: dict) -> str:
    from pygments import highlight  # type: ignore[import-untyped]
    from pygments.formatters import HtmlFormatter  # type: ignore[import-untyped]
    from pygments.lexers import PythonLexer  # type: ignore[import-untyped]

    shown = [highlight(cell.get("source", ""), PythonLexer(), HtmlFormatter())]
    for out in cell.get("outputs", []):
        text = out.get("text") if out.get("output_type") == "stream" else (out.get("data") or {}).get("text/plain")
        if out.get("output_type") == "error":
            text = f"{out.get('ename', '')}: {out.get('evalue', '')}"
        image = (out.get("data") or {}).get("image/png")
        if image:
            shown.append(f'<img alt="output" src="data:image/png;base64,{html.escape(image)}">')
        elif text:
            shown.append(f'<pre class="out">{html.escape(text)}</pre>')
    return '<div class="code">' + "".join(shown) + "</div>"


def create_app(grades_dir: str | Path):
    """The Flask app of ``robotraj review --serve`` (bind it to 127.0.0.1 only)."""
    from flask import Flask, abort, jsonify, redirect, request

    grades_dir = Path(grades_dir).resolve()
    manifest = gradebook.Manifest.load(grades_dir)
    token = secrets.token_urlsafe(24)  # the page's own requests carry it; other sites cannot read it
    app = Flask(__name__, static_folder=str(Path(__file__).with_name("static_assets")), static_url_path="/static")
    app.config["REVIEW_TOKEN"] = token

    @app.before_request
    def _local_only():
        host = (request.host or "").rsplit(":", 1)[0]
        if host not in ("127.0.0.1", "localhost", "[::1]"):
            abort(403)  # a page of another site reached us through DNS rebinding

    @app.get("/")
    def index():
        if not manifest.manual_ids:
            return _page(
                manifest, "Nothing to review", "<p>This assignment has no written (manual) questions.</p>", token
            )
        return redirect(f"/q/{manifest.manual_ids[0]}")

    @app.get("/q/<question>")
    def question_page(question: str):
        if question not in manifest.manual_ids:
            abort(404)
        return _question_page(grades_dir, manifest, question, token)

    @app.post("/api/score")
    def score():
        if not request.is_json or request.headers.get("X-Review-Token") != token:
            abort(403)
        body = request.get_json(silent=True) or {}
        points = body.get("points")
        try:
            state = record(
                grades_dir, str(body.get("submission")), str(body.get("question")), points, body.get("comment")
            )
        except ValueError as exc:
            return jsonify({"ok": False, "error": str(exc)}), 400
        return jsonify({"ok": True, "progress": state})

    return app


def serve(grades_dir: str | Path, port: int = 8765, *, quiet: bool = False) -> None:  # pragma: no cover - a server
    app = create_app(grades_dir)
    if not quiet:
        print(f"review page: http://127.0.0.1:{port}/  (Ctrl+C stops; every score is saved as you go)")
    app.run(host="127.0.0.1", port=port, threaded=True, use_reloader=False)


_REVIEW_CSS = """
body{font-family:system-ui,sans-serif;margin:0;color:#1f2328;background:#f6f8fa}
header{position:sticky;top:0;z-index:2;background:#24292f;color:#fff;padding:.5rem 1rem;display:flex;gap:1.2rem;
align-items:center;flex-wrap:wrap}header a{color:#9ecbff}#progress{font-weight:600}
main{display:grid;grid-template-columns:minmax(0,1fr) 22rem;gap:1rem;padding:1rem}
aside{position:sticky;top:3.5rem;align-self:start;background:#fff;border:1px solid #d0d7de;border-radius:6px;
padding:.6rem .9rem}aside li{margin:.2rem 0}
.sub{background:#fff;border:1px solid #d0d7de;border-radius:6px;padding:.6rem .9rem;margin-bottom:1rem;outline:none}
.sub.current{border-color:#0969da;box-shadow:0 0 0 3px #0969da33}.sub h3{margin:.1rem 0 .4rem;font-size:1rem}
.badge{font-size:.75rem;padding:1px 6px;border-radius:8px;background:#eaeef2;margin-left:.4rem}
.badge.done{background:#dafbe1}.badge.empty{background:#fff8c5}
.answer{border-left:3px solid #d0d7de;padding:.1rem .8rem;margin:.4rem 0}
.controls{display:flex;gap:.8rem;align-items:flex-start;flex-wrap:wrap}
.controls input{width:5rem;font-size:1rem}.controls textarea{flex:1;min-width:16rem;height:3.2rem}
.status{font-size:.8rem;color:#57606a;min-width:5rem}.status.error{color:#cf222e}
.highlight{background:#f6f8fa}.highlight pre,pre.out{margin:0;padding:.3rem .5rem;white-space:pre-wrap}
kbd{border:1px solid #8c959f;border-radius:3px;padding:0 3px;font-size:.8rem}
"""

_REVIEW_JS = r"""
const TOKEN = document.body.dataset.token, QUESTION = document.body.dataset.question;
const subs = Array.from(document.querySelectorAll(".sub"));
let current = 0;
function focusSub(i) {
  if (!subs.length) return;
  current = Math.max(0, Math.min(subs.length - 1, i));
  subs.forEach((s, j) => s.classList.toggle("current", j === current));
  subs[current].scrollIntoView({block: "nearest"});
  subs[current].focus({preventScroll: true});
}
async function save(sub) {
  const status = sub.querySelector(".status"), pts = sub.querySelector("input.points");
  const text = pts.value.trim();
  const body = {submission: sub.dataset.key, question: QUESTION,
                points: text === "" ? null : Number(text), comment: sub.querySelector("textarea").value};
  status.textContent = "saving..."; status.classList.remove("error");
  try {
    const r = await fetch("/api/score", {method: "POST", headers: {"Content-Type": "application/json",
                          "X-Review-Token": TOKEN}, body: JSON.stringify(body)});
    const data = await r.json();
    if (!data.ok) throw new Error(data.error);
    status.textContent = text === "" ? "not scored" : "saved";
    sub.querySelector(".badge.state").textContent = text === "" ? "pending" : "reviewed";
    sub.querySelector(".badge.state").classList.toggle("done", text !== "");
    const p = data.progress;
    document.getElementById("progress").textContent = p.reviewed + " of " + p.total + " reviewed";
    document.getElementById("qprogress").textContent =
      p.per_question[QUESTION] + " of " + p.submissions + " for this question";
  } catch (e) { status.textContent = String(e.message || e); status.classList.add("error"); }
}
subs.forEach((sub, i) => {
  sub.addEventListener("click", () => { current = i; subs.forEach((s, j) => s.classList.toggle("current", j === i)); });
  sub.querySelectorAll("input.points, textarea").forEach(el => el.addEventListener("change", () => save(sub)));
  sub.querySelectorAll("button.give").forEach(b => b.addEventListener("click", () => {
    sub.querySelector("input.points").value = b.dataset.points; save(sub); }));
  sub.querySelector("input.points").addEventListener("keydown", e => {
    if (e.key === "Enter") { e.preventDefault(); save(sub); focusSub(i + 1);
                             subs[current].querySelector("input.points").focus(); }
  });
});
document.addEventListener("keydown", e => {
  const typing = ["INPUT", "TEXTAREA"].includes(document.activeElement.tagName);
  if (e.key === "Escape" && typing) { document.activeElement.blur(); focusSub(current); return; }
  if (typing || e.ctrlKey || e.metaKey || e.altKey) return;
  if (e.key === "j" || e.key === "ArrowDown") { e.preventDefault(); focusSub(current + 1); }
  else if (e.key === "k" || e.key === "ArrowUp") { e.preventDefault(); focusSub(current - 1); }
  else if (e.key === "Enter" || e.key === "e") { e.preventDefault(); subs[current].querySelector("input.points").focus(); }
  else if (e.key === "c") { e.preventDefault(); subs[current].querySelector("textarea").focus(); }
  else if (e.key === "n" && document.getElementById("next")) { location.href = document.getElementById("next").href; }
  else if (e.key === "p" && document.getElementById("prev")) { location.href = document.getElementById("prev").href; }
});
focusSub(0);
"""


def _page(manifest: gradebook.Manifest, title: str, body: str, token: str, question: str = "") -> str:
    from .feedback import RENDER_MATH_JS

    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)} · review {html.escape(manifest.assignment)}</title>"
        '<link rel="stylesheet" href="/static/katex/katex.min.css">'
        f"<style>{_REVIEW_CSS}{_pygments()}</style></head>\n"
        f'<body data-token="{html.escape(token)}" data-question="{html.escape(question)}">\n{body}\n'
        f'<script src="/static/katex/katex.min.js"></script><script>{RENDER_MATH_JS}</script>'
        f"<script>{_REVIEW_JS}</script></body></html>\n"
    )


def _pygments() -> str:
    from pygments.formatters import HtmlFormatter

    return HtmlFormatter().get_style_defs(".highlight")


def _question_page(grades_dir: Path, manifest: gradebook.Manifest, question: str, token: str) -> str:
    from .feedback import inline_markdown, points_phrase, render_markdown

    meta = manifest.question(question)
    reviews = load_reviews(grades_dir)
    state = progress(grades_dir, manifest)
    ids = manifest.manual_ids
    at = ids.index(question)
    nav = []
    if at > 0:
        nav.append(f'<a id="prev" href="/q/{html.escape(ids[at - 1])}">&larr; previous question (p)</a>')
    if at + 1 < len(ids):
        nav.append(f'<a id="next" href="/q/{html.escape(ids[at + 1])}">next question (n) &rarr;</a>')
    reports = gradebook.load_reports(grades_dir, manifest)
    cards = []
    for key in manifest.keys:
        given = reviews.get(key, {}).get(question)
        answer, answered = answer_html(_cells(grades_dir, key), question)
        student = (reports.get(key) or {}).get("student") or {}
        who = f" · {html.escape(student.get('name') or student.get('student_id', ''))}" if student else ""
        buttons = "".join(
            f'<button type="button" class="give" data-points="{p:g}">{p:g}</button>'
            for p in sorted({0.0, meta["points"], *(i["points"] for i in meta["rubric_items"])})
        )
        cards.append(
            f'<section class="sub" tabindex="-1" data-key="{html.escape(key)}">'
            f"<h3>{html.escape(key)}{who}"
            f'<span class="badge state{" done" if given else ""}">{"reviewed" if given else "pending"}</span>'
            + ("" if answered else '<span class="badge empty">no answer written</span>')
            + f'</h3><div class="answer">{answer}</div><div class="controls">'
            f'<label>points (0 to {meta["points"]:g}) <input class="points" type="number" min="0" '
            f'max="{meta["points"]:g}" step="any" value="{"" if not given else format(given["points"], "g")}"></label>'
            f"<span>{buttons}</span>"
            f'<textarea placeholder="comment for the student (optional)">{html.escape((given or {}).get("comment", ""))}</textarea>'
            f'<span class="status">{"saved" if given else "not scored"}</span></div></section>'
        )
    items = "".join(
        f"<li><b>{html.escape(points_phrase(i['points']))}</b>: {inline_markdown(i['text'])}</li>"
        for i in meta["rubric_items"]
    )
    header = (
        f"<header><b>{html.escape(manifest.assignment)}</b>"
        f"<span>question {at + 1} of {len(ids)}: {inline_markdown(meta['title'] or question)} "
        f"({html.escape(points_phrase(meta['points']))})</span>"
        f'<span id="progress">{state["reviewed"]} of {state["total"]} reviewed</span>'
        f'<span id="qprogress">{state["per_question"][question]} of {state["submissions"]} for this question</span>'
        f"{' '.join(nav)}</header>"
    )
    aside = (
        f"<aside><h2>Rubric</h2>{render_markdown(meta['rubric'])}"
        + (f"<ul>{items}</ul>" if items else "")
        + "<p><kbd>j</kbd>/<kbd>k</kbd> next/previous submission, <kbd>e</kbd> or <kbd>Enter</kbd> points, "
        "<kbd>c</kbd> comment, <kbd>Esc</kbd> leave a field, <kbd>Enter</kbd> in points saves and moves on, "
        "<kbd>n</kbd>/<kbd>p</kbd> next/previous question. Scores save when a field changes.</p></aside>"
    )
    body = f"{header}<main><div>{''.join(cards)}</div>{aside}</main>"
    return _page(manifest, meta["title"] or question, body, token, question)
