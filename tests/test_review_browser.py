"""The review page and the feedback page in a real headless browser (Debian's chromium, driven by Playwright).

Scores two submissions on the review page, reloads it and finds them kept
(in the page and in review.json); then opens a feedback page offline and
checks that KaTeX typeset the math, ``<`` and ``&`` included, with no
error element. Screenshots go to the test's temporary folder.
"""

from __future__ import annotations

import json
import shutil
import sys
import threading
from pathlib import Path

import pytest
from conftest import grade_sandbox_options

pytestmark = pytest.mark.slow  # grades notebooks in kernels, then drives a browser

sys.path.insert(0, str(Path(__file__).parent / "fixtures" / "grading" / "written"))
import make_written  # noqa: E402

CHROMIUM = shutil.which("chromium")


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    from robotraj_gym.grading import grade

    folder = tmp_path_factory.mktemp("written")
    paths = make_written.build(folder)
    out = folder / "out"
    run = grade([paths["submissions"]], paths["solution"], out, jobs=2, progress=False, **grade_sandbox_options())
    assert not run.grader_errors, run.grader_errors
    return out


@pytest.fixture(scope="module")
def server(graded):
    from werkzeug.serving import make_server

    from robotraj_gym.grading.review import create_app

    httpd = make_server("127.0.0.1", 0, create_app(graded), threaded=True)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{httpd.server_port}"
    httpd.shutdown()


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("no chromium on PATH (.ci/run installs Debian's chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


def _card(page, key):
    return page.locator(f'section.sub[data-key="{key}"]')


def test_review_page_scores_two_submissions_and_keeps_them(server, browser, graded, tmp_path):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.goto(f"{server}/")
    assert page.url.endswith("/q/why")
    assert page.locator("#progress").inner_text() == "0 of 6 reviewed"
    assert page.locator(".katex").count() > 0 and page.locator(".katex-error").count() == 0
    partial = _card(page, "partial")
    answer_tex = partial.locator("annotation").evaluate_all("els => els.map(e => e.textContent)")
    assert "2x - x = x > 0" in answer_tex  # the student's answer, typeset, "<" and "&" intact
    # keyboard: j moves to the next submission, e focuses its points, Enter saves and moves on
    page.keyboard.press("j")
    assert page.locator("section.sub.current").get_attribute("data-key") == "full"
    page.keyboard.press("e")
    page.keyboard.type("2")
    page.keyboard.press("Enter")
    _card(page, "full").locator(".status", has_text="saved").wait_for()
    partial.locator("textarea").fill("Only $x > 0$ & no negative case.")
    partial.locator("input.points").fill("1.5")
    partial.locator("input.points").press("Enter")
    partial.locator(".status", has_text="saved").wait_for()
    page.locator("#progress", has_text="2 of 6 reviewed").wait_for()
    page.screenshot(path=str(tmp_path / "review.png"), full_page=True)

    page.reload()
    assert _card(page, "full").locator("input.points").input_value() == "2"
    assert _card(page, "partial").locator("input.points").input_value() == "1.5"
    assert _card(page, "partial").locator("textarea").input_value() == "Only $x > 0$ & no negative case."
    assert page.locator("#progress").inner_text() == "2 of 6 reviewed"
    saved = json.loads((graded / "review.json").read_text())["scores"]
    assert saved["full"]["why"]["points"] == 2 and saved["partial"]["why"]["points"] == 1.5

    # an out-of-range score is refused with the bound, and nothing is saved
    _card(page, "blank").locator("input.points").fill("7")
    _card(page, "blank").locator("input.points").press("Enter")
    _card(page, "blank").locator(".status.error").wait_for()
    assert "must be in [0, 2], got 7" in _card(page, "blank").locator(".status").inner_text()
    assert "blank" not in json.loads((graded / "review.json").read_text())["scores"]
    page.close()


def test_feedback_page_renders_math_offline(graded, browser, tmp_path, server):
    # the review above (or this one, when run alone) gives partial its written score and comment
    from robotraj_gym.grading.review import record

    record(graded, "partial", "why", 1.5, "Only $x > 0$ & no negative case.")
    context = browser.new_context(offline=True)
    page = context.new_page()
    page.goto((graded / "partial.html").as_uri())
    page.locator(".katex").first.wait_for()
    assert page.locator(".katex-error").count() == 0
    tex = page.locator("annotation[encoding='application/x-tex']").evaluate_all("els => els.map(e => e.textContent)")
    assert "l_2 < l_1" in tex and "a > b" in tex  # the notebook's own text, escaped once
    assert "2x - x = x > 0" in tex  # the student's answer
    assert "x > 0" in tex  # the reviewer's comment
    text = page.locator("body").inner_text()
    assert "Written answer, graded by hand: 1.5 / 2 points." in text
    assert "pending review" in text  # "derive" is not reviewed yet
    assert "Score: 2.5 / 5" in text and "1 point still to be reviewed" in text
    assert "&amp;" not in page.content().split("<style>")[0]
    page.locator(".robotraj-comment").scroll_into_view_if_needed()
    page.screenshot(path=str(tmp_path / "feedback.png"), full_page=True)
    context.close()
