"""The demo notebook's widgets in a real browser: JupyterLab on 127.0.0.1, headless Chromium, a slider dragged.

The test serves a copy of ``solutions/00_instructor_demo.ipynb`` with
JupyterLab (a free port, a token, its own config, runtime and kernel
folders), opens it in the system ``chromium`` through Playwright, runs all
cells, drags the LSPB explorer's acceleration slider to its low end, and
checks that the plot changed (screenshots of the plot before and after
differ) and that the planner's error with the bound appears in the page.
It skips only where no ``chromium`` is installed (``.ci/run`` installs it).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK = ROOT / "solutions" / "00_instructor_demo.ipynb"
TOKEN = "robotraj-widget-test"
ACC_LABEL = "|θ̈| (°/s²)"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _isolated_env(home: Path) -> dict[str, str]:
    """Config, data, runtime and lab folders of our own, and a python3 kernel that is this interpreter."""
    kernels = home / "data" / "kernels" / "python3"
    kernels.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3",
        "language": "python",
    }
    (kernels / "kernel.json").write_text(json.dumps(spec))
    news = home / "lab-settings" / "@jupyterlab" / "apputils-extension"
    news.mkdir(parents=True)
    (news / "notification.jupyterlab-settings").write_text('{"fetchNews": "false", "checkForUpdates": false}')
    env = dict(os.environ)
    env.update(
        JUPYTER_CONFIG_DIR=str(home / "config"),
        JUPYTER_PATH=str(home / "data"),
        JUPYTER_RUNTIME_DIR=str(home / "runtime"),
        JUPYTERLAB_SETTINGS_DIR=str(home / "lab-settings"),
        JUPYTERLAB_WORKSPACES_DIR=str(home / "lab-workspaces"),
        MPLBACKEND="Agg",
    )
    return env


def _wait_for_server(url: str, server: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(f"JupyterLab exited with {server.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=5) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise TimeoutError(f"JupyterLab did not answer {url} within {timeout:g} s")


@pytest.fixture
def lab(tmp_path):
    """A JupyterLab serving a copy of the demo notebook: yields its base URL."""
    work = tmp_path / "lab"
    work.mkdir()
    shutil.copy(NOTEBOOK, work / "demo.ipynb")
    port = _free_port()
    log = (tmp_path / "jupyterlab.log").open("w")
    server = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "jupyter",
            "lab",
            "--no-browser",
            "--ip=127.0.0.1",
            f"--port={port}",
            f"--IdentityProvider.token={TOKEN}",
            f"--ServerApp.root_dir={work}",
            "--LabApp.expose_app_in_browser=True",
            "--allow-root",  # CI containers run as root; the server still listens on 127.0.0.1 only
            "--ServerApp.disable_check_xsrf=False",
        ],
        cwd=work,
        env=_isolated_env(tmp_path / "jupyter"),
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        _wait_for_server(f"{base}/api/status?token={TOKEN}", server, timeout=180)
        yield base
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


def _acc_slider(page):
    """The LSPB explorer's |acc| slider (the first slider labelled with it)."""
    return page.locator(".widget-hslider", has=page.locator(".widget-label", has_text=ACC_LABEL)).first


def test_dragging_the_acceleration_slider_changes_the_plot(lab, tmp_path):
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("no chromium on PATH (.ci/run installs Debian's chromium where it can)")
    sync_api = pytest.importorskip("playwright.sync_api")
    shots = tmp_path / "screenshots"
    shots.mkdir()
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.set_default_timeout(300_000)  # a shared CI machine: kernels and plots can be slow
            page.goto(f"{lab}/lab/tree/demo.ipynb?token={TOKEN}")
            page.wait_for_function("window.jupyterapp && document.querySelector('.jp-Notebook .jp-Cell')")
            page.wait_for_function(
                "() => { const w = window.jupyterapp.shell.currentWidget;"
                " return w && w.sessionContext && w.sessionContext.session && w.sessionContext.session.kernel"
                " && w.sessionContext.session.kernel.status === 'idle'; }"
            )
            page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
            slider = _acc_slider(page)
            slider.wait_for(state="visible")
            explorer = page.locator(".jp-OutputArea-output", has=slider).first
            plot = explorer.locator("img.widget-image").first
            page.wait_for_function(
                "el => el.naturalWidth > 0", arg=plot.element_handle()
            )  # the first picture has arrived
            plot.scroll_into_view_if_needed()
            page.screenshot(path=shots / "page-before.png")
            before = plot.screenshot(path=shots / "plot-before.png")
            assert "below the minimum" not in explorer.inner_text()

            handle = slider.locator(".noUi-handle").first
            handle.scroll_into_view_if_needed()
            box = handle.bounding_box()
            track = slider.locator(".noUi-target").first.bounding_box()
            y = box["y"] + box["height"] / 2
            page.mouse.move(box["x"] + box["width"] / 2, y)
            page.mouse.down()
            page.mouse.move(track["x"] - 20, y, steps=8)  # past the low end of the track: |acc| = 10
            page.mouse.up()
            readout = slider.locator(".widget-readout").first
            if "10.0" not in readout.inner_text():  # the drag missed the handle: the keyboard does the same
                handle.focus()
                page.keyboard.press("Home")

            # the planner's message, with the bound, appears in the widget once the kernel has caught up
            explorer.get_by_text("below the minimum").first.wait_for(state="visible")
            page.wait_for_function("el => el.textContent.includes('10.0')", arg=readout.element_handle())
            time.sleep(2.0)  # the last picture follows the message in the same update
            page.screenshot(path=shots / "page-after.png")
            after = plot.screenshot(path=shots / "plot-after.png")
            text_after = explorer.inner_text()
        finally:
            browser.close()
    assert after != before, f"the plot did not change; screenshots in {shots}"
    assert "142.2" in text_after  # the bound of Example 7.1's joint 1, 4 * 80 / 1.5^2 deg/s^2
