"""The kernel sandbox itself: the allow-list, both privilege modes, message bounds, run folders.

These start real kernels under bubblewrap (CI installs it; elsewhere they
skip when it is missing). The hostile notebooks graded end to end are in
``test_grading_isolation.py``.
"""

from __future__ import annotations

import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat
import pytest

from robotraj_gym.grading import isolation, wire
from robotraj_gym.grading.kernel import Limits, SandboxKernel
from robotraj_gym.grading.rundir import PREFIX, RunFolder, remove_stale

REPO = Path(__file__).resolve().parents[1]
SUBMISSION = REPO / "tests" / "fixtures" / "grading" / "submissions" / "correct.ipynb"


def _bwrap_works() -> bool:
    try:
        isolation.require()
    except isolation.SandboxUnavailableError:
        return False
    return True


needs_bwrap = pytest.mark.skipif(
    not sys.platform.startswith("linux") or (not os.environ.get("CI") and not _bwrap_works()),
    reason="bubblewrap cannot run here (CI installs it and runs these)",
)

PROBE = r"""
import json, os, socket
def listing(path):
    try:
        return sorted(os.listdir(path))
    except OSError as exc:
        return type(exc).__name__
facts = {
    "uid": os.getuid(), "cwd": os.getcwd(), "root": listing("/"), "work": listing("."),
    "pids": sorted(int(p) for p in os.listdir("/proc") if p.isdigit()),
    "env": sorted(os.environ), "interfaces": [name for _, name in socket.if_nameindex()],
    "repo": listing(%(repo)r), "git": os.path.exists(%(git)r), "solutions": os.path.exists(%(solutions)r),
    "package": os.path.isdir(%(package)r),
}
try:
    with open("/sandbox/work/big", "wb") as f:
        f.write(b"x" * (8 << 20))
    facts["wrote_past_quota"] = True
except OSError as exc:
    facts["wrote_past_quota"] = False
    facts["write_error"] = exc.errno
os.remove("/sandbox/work/big")
try:
    open("/usr/lib/robotraj-probe", "w")
    facts["wrote_usr"] = True
except OSError:
    facts["wrote_usr"] = False
answer = json.dumps(facts)
"""


async def _run(limits: Limits, cells: list[str], name: str = "answer"):
    with tempfile.TemporaryDirectory(prefix=PREFIX, dir="/tmp") as root:
        kernel = SandboxKernel(Path(root), SUBMISSION, limits, [])
        try:
            await kernel.start()
            nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
            outcomes = [await kernel.run_cell(nb, i, time.monotonic() + 60) for i in range(len(cells))]
            value = await kernel.request(wire.plain_request("value", name, [], {}), 20, time.monotonic() + 60)
            return outcomes, value, kernel.isolation_report, kernel.message_report(), nb
        finally:
            await kernel.close()


def _probe_cell() -> str:
    return PROBE % {
        "repo": str(REPO),
        "git": str(REPO / ".git"),
        "solutions": str(REPO / "solutions"),
        "package": str(REPO / "robotraj_gym"),
    }


def _check_view(facts: dict, report: dict) -> None:
    assert facts["work"] == ["correct.ipynb"] and facts["cwd"] == "/sandbox/work"
    assert facts["package"] and facts["repo"] == ["robotraj_gym"]  # the package, not the repository around it
    assert not facts["git"] and not facts["solutions"]
    assert facts["pids"] == sorted(facts["pids"]) and max(facts["pids"]) < 50  # its own PID namespace
    assert facts["interfaces"] == ["lo"]
    assert not facts["wrote_past_quota"] and facts["write_error"] == 28  # ENOSPC: the tmpfs quota
    assert not facts["wrote_usr"]
    assert "ROBOTRAJ_TEST_SECRET" not in facts["env"]
    # bwrap sets PWD, ipykernel a few of its own (pager, colours, terminal); nothing else may appear.
    ipykernel_own = {
        "PWD",
        "CLICOLOR",
        "CLICOLOR_FORCE",
        "PAGER",
        "GIT_PAGER",
        "FORCE_COLOR",
        "TERM",
        "PYDEVD_USE_FRAME_EVAL",
    }
    extra = set(facts["env"]) - set(isolation.kernel_environment()) - ipykernel_own
    assert not extra, extra
    assert report["mode"] == "bubblewrap" and {"pid", "net", "ipc", "mount"} <= set(report["namespaces"])


@needs_bwrap
def test_the_kernel_sees_only_the_allow_list(monkeypatch):
    monkeypatch.setenv("ROBOTRAJ_TEST_SECRET", "do-not-leak")
    limits = Limits(isolation="bubblewrap", disk_bytes=4 << 20)
    outcomes, value, report, _, _ = asyncio.run(_run(limits, [_probe_cell()]))
    assert [o.status for o in outcomes] == ["ok"], outcomes
    facts = json.loads(value)
    _check_view(facts, report)
    if os.geteuid() == 0:
        assert facts["uid"] == report["kernel_uid"] >= isolation.KERNEL_UID_BASE
        assert report["inner"]["uid"] == facts["uid"] and "user" not in report["namespaces"]


@needs_bwrap
def test_the_user_namespace_mode_isolates_the_same(monkeypatch):
    """What a grader that is not root gets: bwrap's own user namespace, no uid change."""
    monkeypatch.setattr(isolation, "kernel_uid", lambda: None)
    outcomes, value, report, _, _ = asyncio.run(
        _run(Limits(isolation="bubblewrap", disk_bytes=4 << 20), [_probe_cell()])
    )
    assert [o.status for o in outcomes] == ["ok"], outcomes
    facts = json.loads(value)
    _check_view(facts, report)
    assert "user" in report["namespaces"] and "uid" not in report["inner"]


@needs_bwrap
def test_an_oversized_message_is_dropped_and_the_channel_recovers():
    limits = Limits(isolation="bubblewrap", iopub_message_bytes=1 << 20)
    cells = ["print('x' * 3_000_000)", "print('after'); answer = 41 + 1"]
    outcomes, value, _, messages, nb = asyncio.run(_run(limits, cells))
    assert [o.status for o in outcomes] == ["ok", "ok"], outcomes
    assert value == 42
    assert messages["dropped_oversize"] >= 1
    assert "was dropped" in "".join(o.get("text", "") for o in nb.cells[0].outputs)
    assert "after" in "".join(o.get("text", "") for o in nb.cells[1].outputs)


def test_the_file_view_leaves_out_the_repository():
    view = isolation.file_view()
    assert str(REPO / "robotraj_gym") in view.read_only
    for path in view.read_only:
        assert not (Path(path) == REPO or REPO.is_relative_to(path)), path  # neither the repo nor a parent of it
        assert ".git" not in Path(path).parts and "solutions" not in Path(path).parts, path
    assert str(REPO) not in view.read_only


def test_the_kernel_environment_inherits_nothing(monkeypatch):
    monkeypatch.setenv("ROBOTRAJ_TEST_SECRET", "do-not-leak")
    env = isolation.kernel_environment()
    assert "ROBOTRAJ_TEST_SECRET" not in env and env["HOME"].startswith(isolation.SANDBOX_ROOT)
    launch = (
        isolation.bwrap_command(
            kernel_argv=["python"],
            channel_dir="/tmp/x",
            submission_fd=9,
            submission_name="s.ipynb",
            disk_bytes=1 << 20,
            env=env,
            uid=None,
        )
        if isolation.shutil.which("bwrap")
        else None
    )
    if launch is not None:
        assert "--clearenv" in launch.argv and "do-not-leak" not in " ".join(launch.argv)


def test_grade_refuses_without_bubblewrap(monkeypatch, tmp_path):
    from robotraj_gym.grading import grade

    monkeypatch.setattr(isolation, "_bwrap", lambda: None)
    isolation._probe.cache_clear()
    try:
        with pytest.raises(isolation.SandboxUnavailableError, match=r"bubblewrap.*--unsafe-sandbox"):
            grade(
                [SUBMISSION],
                SUBMISSION.parents[1] / "solutions" / "lspb_basics.ipynb",
                tmp_path / "out",
                progress=False,
            )
    finally:
        isolation._probe.cache_clear()
    assert not (tmp_path / "out").exists()


def test_stale_run_folders_are_removed_and_live_ones_kept(tmp_path):
    live = RunFolder(tmp_path)
    dead = tmp_path / (PREFIX + "dead")
    dead.mkdir()
    (dead / ".lock").write_text("")
    (dead / "left-behind").write_text("a kernel's folder")
    removed = remove_stale(tmp_path)
    assert removed == [dead] and live.path.exists()
    live.close()
    assert not live.path.exists()


def test_the_reaper_removes_a_killed_graders_folder(tmp_path):
    code = (
        f"import sys, time; sys.path.insert(0, {str(REPO)!r})\n"
        "from robotraj_gym.grading.rundir import RunFolder\n"
        f"folder = RunFolder({str(tmp_path)!r}); print(folder.path, flush=True); time.sleep(60)\n"
    )
    grader = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    path = Path(grader.stdout.readline().strip())
    assert path.is_dir()
    grader.kill()
    grader.wait()
    deadline = time.monotonic() + 15
    while path.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not path.exists()
