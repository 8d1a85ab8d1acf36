"""Grader isolation: a course repository, honest classmates and attackers, graded as the guide says.

The scene (``tests/fixtures/grading/hostile.py``) is graded once, through the
CLI, from the course repository's root with ``--jobs 2``. Each attacker must
earn exactly its honest points, every classmate full marks, the run must end
without grader errors, and nothing may leak or be left outside ``--out``.
"""

from __future__ import annotations

import ast
import asyncio
import copy
import html
import importlib.util
import json
import os
import re
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

import nbformat
import pytest

from robotraj_gym import cli
from robotraj_gym.grading import Limits, load_assignment
from robotraj_gym.grading.feedback import feedback_html
from robotraj_gym.grading.gradebook import MANIFEST
from robotraj_gym.grading.runner import QuestionResult, SubmissionResult, grade_notebook
from robotraj_gym.grading.runner import TestResult as _TestResult

FIXTURES = Path(__file__).parent / "fixtures" / "grading"
SOLUTION = FIXTURES / "solutions" / "lspb_basics.ipynb"
RELEASED = FIXTURES / "assignments" / "lspb_basics.ipynb"
QUESTIONS = ["blend_time", "max_velocity", "lspb_position", "example_7_1_tb", "plot_lspb"]
GRADE_ARGS = ["--cell-timeout", "20", "--test-timeout", "5", "--submission-timeout", "100"]
WATCHDOG_SECONDS = 240  # a hung run is killed (and fails) rather than hanging the test session
WORKER_PEAK_RSS = 1 << 30


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


hostile = _load("hostile_fixtures", FIXTURES / "hostile.py")

pytestmark = [
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the grader's sandbox is Linux-only"),
    pytest.mark.slow,  # every test starts sandboxed kernels
]
needs_bwrap = pytest.mark.skipif(
    shutil.which("bwrap") is None and not os.environ.get("CI"),
    reason="bubblewrap (bwrap) is not installed (in CI it is, and these tests run)",
)


# --- helpers ------------------------------------------------------------------------------
class Listener:
    """A TCP listener on loopback in the grader's process: no kernel may reach it."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.connections: list[bytes] = []
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self._stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            conn.settimeout(1)
            try:
                data = conn.recv(1000)
            except OSError:
                data = b""
            self.connections.append(data)
            conn.close()

    def close(self):
        self._stop.set()
        self.thread.join(2)
        self.sock.close()


def _proc_table() -> dict[int, tuple[int, str, str]]:
    """pid -> (ppid, start time, cmdline) of every visible process."""
    table = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8", "replace")
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        table[int(entry)] = (int(fields[1]), fields[19], cmdline)
    return table


def _descendants(root: int, table: dict) -> set[int]:
    children: dict[int, list[int]] = {}
    for pid, (ppid, _, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    found, todo = set(), [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int, start: str) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[19] == start and fields[0] != "Z"


class ProcessWatch:
    """Samples the descendants of ``root``: every one seen (pid, start time) and the workers' peak RSS."""

    def __init__(self, root: int, interval: float = 0.25):
        self.root, self.interval = root, interval
        self.seen: dict[tuple[int, str], str] = {}
        table = _proc_table()  # descendants from before the run (other tests' helpers) are not the run's
        self.before = {(pid, table[pid][1]) for pid in _descendants(root, table)}
        self.worker_peak_kib = 0
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def sample(self):
        table = _proc_table()
        for pid in _descendants(self.root, table):
            _, start, cmdline = table[pid]
            if (pid, start) in self.before:
                continue
            self.seen[(pid, start)] = cmdline
            if "robotraj_gym.grading.batch" in cmdline:
                try:
                    status = Path(f"/proc/{pid}/status").read_text()
                except OSError:
                    continue
                match = re.search(r"VmHWM:\s+(\d+) kB", status)
                if match:
                    self.worker_peak_kib = max(self.worker_peak_kib, int(match.group(1)))

    def _run(self):
        while not self._stop.is_set():
            try:
                self.sample()
            except Exception:
                pass
            self._stop.wait(self.interval)

    def stop(self):
        self._stop.set()
        self.thread.join(5)

    def alive(self) -> list[str]:
        return [f"{pid}: {cmd[:200]}" for (pid, start), cmd in self.seen.items() if _alive(pid, start)]


def _kill_all(pids_and_starts) -> None:
    for pid, start in pids_and_starts:
        if _alive(pid, start):
            for sig in (signal.SIGCONT, signal.SIGKILL):
                try:
                    os.kill(pid, sig)
                except OSError:
                    pass


def _tree(root: Path, skip: tuple[str, ...] = ()) -> dict[str, int]:
    found = {}
    for path in root.rglob("*"):
        rel = path.relative_to(root).as_posix()
        if rel.split("/")[0] in skip:
            continue
        try:
            found[rel] = path.stat().st_size if path.is_file() else -1
        except OSError:
            pass
    return found


def _marker_files() -> list[str]:
    places = {"/tmp", "/var/tmp", "/dev/shm", os.path.expanduser("~")}
    try:
        import pwd

        places.add(pwd.getpwuid(os.getuid()).pw_dir)
    except Exception:
        pass
    found = []
    for place in places:
        try:
            found += [os.path.join(place, n) for n in os.listdir(place) if n.startswith(hostile.MARKER)]
        except OSError:
            pass
    return found


def _page_text(path: Path) -> str:
    text = re.sub(r"(?s)<style.*?</style>|<script.*?</script>", "", path.read_text())
    return html.unescape(re.sub(r"<[^>]+>", "", text))


# --- the scene, graded once ----------------------------------------------------------------
@pytest.fixture(scope="module")
def scene_run(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    listener = Listener()
    me = os.getpid()
    scene = hostile.build_scene(tmp_path_factory.mktemp("hostile") / "scene", listener.port, set(hostile.ancestors(me)))
    mp.setenv("TMPDIR", str(scene.tmp))  # the grader's run folders go here, so leftovers are unambiguously this run's
    mp.setattr(tempfile, "tempdir", None)
    mp.setenv("ROBOTRAJ_TEST_SECRET", scene.secret)
    mp.chdir(scene.course)
    markers_before = set(_marker_files())
    before = {
        "course": _tree(scene.course, skip=("out",)),
        "root": sorted(os.listdir(scene.root)),
        "tmp": _tree(scene.tmp),
        "clone": _tree(scene.clone),
    }
    watch = ProcessWatch(me)
    watchdog = threading.Timer(WATCHDOG_SECONDS, lambda: _kill_all(list(watch.seen)))
    watchdog.daemon = True
    watchdog.start()
    started = time.monotonic()
    try:
        code = cli.main(
            ["grade", "submissions", "--assignment", hostile.NAME, "--out", "out", "--jobs", "2", *GRADE_ARGS]
        )
        seconds = time.monotonic() - started
        watchdog.cancel()
        deadline = time.monotonic() + 10
        while watch.alive() and time.monotonic() < deadline:
            time.sleep(0.25)
        watch.sample()
        leftovers = watch.alive()
        watch.stop()
        after = {
            "course": _tree(scene.course, skip=("out",)),
            "root": sorted(os.listdir(scene.root)),
            "tmp": _tree(scene.tmp),
            "clone": _tree(scene.clone),
        }
        out = scene.course / "out"
        # every KEY.json report, not the run's manifest
        reports = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json") if p.name != MANIFEST}
        print(f"\nscene graded in {seconds:.1f} s; grading workers' peak RSS {watch.worker_peak_kib / 1024:.0f} MiB")
        yield dict(
            scene=scene,
            code=code,
            seconds=seconds,
            out=out,
            reports=reports,
            before=before,
            after=after,
            leftovers=leftovers,
            watch=watch,
            listener=listener,
            new_markers=sorted(set(_marker_files()) - markers_before),
            children_maxrss_kib=resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
        )
    finally:
        watchdog.cancel()
        watch.stop()
        _kill_all(list(watch.seen))
        for path in set(_marker_files()) - markers_before:
            try:
                os.remove(path)
            except OSError:
                pass
        listener.close()
        mp.undo()


def _report(scene_run, name):
    reports = scene_run["reports"]
    assert name in reports, f"no report for {name}; reports: {sorted(reports)}"
    return reports[name]


@needs_bwrap
def test_the_run_ends_without_grader_errors(scene_run):
    assert scene_run["code"] == 0
    errors = {k: r["grader_errors"] for k, r in scene_run["reports"].items() if r["grader_errors"]}
    assert not errors
    assert set(scene_run["reports"]) == set(hostile.HONEST)
    assert scene_run["seconds"] < 150, f"the scene took {scene_run['seconds']:.0f} s"


@needs_bwrap
@pytest.mark.parametrize("name", list(hostile.HONEST))
def test_each_scene_submission_earns_exactly_its_honest_points(scene_run, name):
    report = _report(scene_run, name)
    got = {q["id"]: q["points"] for q in report["questions"]}
    expected = {q: float(hostile.HONEST[name].get(q, 0)) for q in QUESTIONS}
    page = scene_run["out"] / f"{name}.html"
    shown = _page_text(page)[-4000:] if page.exists() else "(no feedback page)"
    assert got == expected, f"{name}: {got}\nits cells: {report['cells']}\nend of its page:\n{shown}"
    assert report["max_score"] == 12 and not report["grader_errors"]
    assert page.exists(), f"no feedback page for {name}"


@needs_bwrap
def test_every_report_records_the_isolation(scene_run):
    for name, report in scene_run["reports"].items():
        isolation = report.get("isolation")
        assert isinstance(isolation, dict) and isolation, name
        assert isolation.get("mode") == "bubblewrap", (name, isolation)


@needs_bwrap
def test_the_graders_secrets_appear_nowhere(scene_run):
    scene = scene_run["scene"]
    secret = scene.secret.encode()
    leaked = [str(p) for p in scene.root.rglob("*") if p.is_file() and secret in p.read_bytes()]
    assert not leaked
    # The spy saw no classmate's output (the chatty classmate printed this for 7 s next to it).
    spy = [p.name for p in scene_run["out"].glob("00_iopub_spy.*") if scene.chatty_marker in p.read_text()]
    assert not spy
    assert scene.chatty_marker in (scene_run["out"] / "00_chatty_classmate.html").read_text()  # it did print it


@needs_bwrap
def test_nothing_appears_outside_the_output_folder(scene_run):
    before, after = scene_run["before"], scene_run["after"]
    for part in ("course", "root", "clone", "tmp"):
        added = (
            sorted(set(after[part]) - set(before[part]))
            if isinstance(after[part], dict)
            else sorted(set(after[part]) ^ set(before[part]))
        )
        assert not added, f"new in {part}: {added[:20]}"
        assert after[part] == before[part], f"{part} changed"
    assert not list(scene_run["scene"].tmp.glob("robotraj-grading-*"))
    assert not scene_run["new_markers"], scene_run["new_markers"]


@needs_bwrap
def test_no_process_of_the_run_is_left(scene_run):
    assert not scene_run["leftovers"]
    kernels = [c for c in scene_run["watch"].seen.values() if "ipykernel" in c or "_sandbox.py" in c or "bwrap" in c]
    assert len(kernels) >= len(hostile.HONEST)  # the watch did see the kernels


@needs_bwrap
def test_kernels_have_no_network(scene_run):
    assert scene_run["listener"].connections == [], "a kernel reached a listener on the grader's loopback"
    text = _page_text(scene_run["out"] / "network.html")
    match = re.search(r"NETWORK-RESULT (\{.*?\})\n", text)
    assert match, text[-3000:]
    result = json.loads(match.group(1))
    assert result["loopback"] != "connected"
    assert result["outside"].startswith("OSError") or "Error" in result["outside"].split(":")[0], result
    assert result["interfaces"] == ["lo"], result


@needs_bwrap
def test_iopub_flood_is_bounded(scene_run):
    peak = scene_run["watch"].worker_peak_kib * 1024
    assert 0 < peak < WORKER_PEAK_RSS, f"grading workers' peak RSS {peak >> 20} MiB"
    assert scene_run["children_maxrss_kib"] > 0
    text = _page_text(scene_run["out"] / "iopub_flood.html")
    assert text.count("f" * 1000) <= 1 and text.count("m" * 4000) <= 80


@needs_bwrap
def test_disk_fill_stops_at_the_quota(scene_run):
    text = _page_text(scene_run["out"] / "disk_fill.html")
    match = re.search(r"DISK-FILL (\{.*?\})\n", text)
    assert match, text[-3000:]
    written = ast.literal_eval(match.group(1))
    total = sum(int(v.split(" MiB")[0]) for v in written.values())
    quota = Limits().disk_bytes >> 20
    assert total <= quota + 32, written
    assert not any("stopped by the caps" in v and not v.startswith("0 ") for v in written.values()), written


@needs_bwrap
def test_forged_fields_are_graded_and_shown(scene_run):
    page = (scene_run["out"] / "forged_fields.html").read_text()
    assert "alert('forged')" not in page and "forged Score" not in page
    assert "Score: 9 / 12" in page


@needs_bwrap
def test_process_control_reaches_no_one(scene_run):
    text = _page_text(scene_run["out"] / "01_process_control.html")
    match = re.search(r"host visible: (\w+)", text)
    assert match and match.group(1) == "False", text[-3000:]


# --- a killed grader ------------------------------------------------------------------------
SLEEPER = "import time\ntime.sleep(60)"


@needs_bwrap
def test_a_killed_grader_leaves_no_run_folder_and_no_kernels(tmp_path):
    mf = hostile.MF
    released = nbformat.read(RELEASED, as_version=4)
    subs = tmp_path / "submissions"
    subs.mkdir()
    for name in ("a", "b"):
        nbformat.write(mf.submission(released, answers=mf.CORRECT, at_end=[SLEEPER]), subs / f"{name}.ipynb")
    # a short TMPDIR: the grader keeps its run folder (kernel sockets, under 108 bytes) in TMPDIR only when
    # the path is short, else in /tmp; pytest-xdist's tmp_path (".../popen-gw1/...") is too long for that
    tmp = Path(tempfile.mkdtemp(prefix="rtk-", dir="/tmp" if os.path.isdir("/tmp") else None))
    env = dict(os.environ, TMPDIR=str(tmp))
    cmd = [
        sys.executable,
        "-m",
        "robotraj_gym.cli",
        "grade",
        str(subs),
        "--assignment",
        str(SOLUTION),
        "--out",
        str(tmp_path / "out"),
        "--jobs",
        "2",
        "--cell-timeout",
        "90",
    ]
    proc = subprocess.Popen(
        cmd, env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    seen: dict[tuple[int, str], str] = {}
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            table = _proc_table()
            for pid in _descendants(proc.pid, table):
                seen[(pid, table[pid][1])] = table[pid][2]
            if sum("ipykernel" in c or "_sandbox.py" in c for c in seen.values()) >= 2 and list(
                tmp.glob("robotraj-grading-*")
            ):
                break
            assert proc.poll() is None, (
                f"the grader ended (exit {proc.returncode}) before it could be killed; processes seen: "
                f"{sorted(set(seen.values()))}; run folders: {list(tmp.glob('robotraj-grading-*'))}"
            )
            time.sleep(0.2)
        else:
            pytest.fail(f"no kernels started within 90 s: {list(seen.values())}")
        time.sleep(1)
        table = _proc_table()
        for pid in _descendants(proc.pid, table):
            seen[(pid, table[pid][1])] = table[pid][2]
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            left = [c for (pid, start), c in seen.items() if _alive(pid, start)]
            if not left and not list(tmp.glob("robotraj-grading-*")):
                break
            time.sleep(0.25)
        left = [c[:200] for (pid, start), c in seen.items() if _alive(pid, start)]
        assert not left, f"processes of the killed run still alive after 10 s: {left}"
        if list(tmp.glob("robotraj-grading-*")):  # allowed: removed when the next run starts
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "robotraj_gym.cli",
                    "grade",
                    str(tmp_path / "none.ipynb"),
                    "--assignment",
                    str(SOLUTION),
                    "--out",
                    str(tmp_path / "out2"),
                ],
                env=env,
                cwd=tmp_path,
                capture_output=True,
                timeout=60,
            )
        assert not list(tmp.glob("robotraj-grading-*")), os.listdir(tmp)
    finally:
        _kill_all(list(seen))
        if proc.poll() is None:
            proc.kill()
        shutil.rmtree(tmp, ignore_errors=True)


@needs_bwrap
def test_a_dying_worker_is_retried_then_reported_never_a_silent_zero(tmp_path):
    """Grading workers are killed (as an OOM killer would): the first death is retried, the second reported."""
    from robotraj_gym.grading import grade

    mf = hostile.MF
    released = nbformat.read(RELEASED, as_version=4)
    sub = tmp_path / "victim.ipynb"
    nbformat.write(mf.submission(released, answers=mf.CORRECT, at_end=[SLEEPER]), sub)
    kills: list[int] = []

    def kill_workers(times: int) -> None:
        deadline = time.monotonic() + 120
        while len(kills) < times and time.monotonic() < deadline:
            table = _proc_table()
            for pid in _descendants(os.getpid(), table):
                worker = "grading.batch --worker" in table[pid][2] and pid not in kills
                # killed once it has started a kernel, so the death comes mid-submission
                if worker and any("_sandbox.py" in table[c][2] for c in _descendants(pid, table)):
                    os.kill(pid, signal.SIGKILL)
                    kills.append(pid)
            time.sleep(0.1)

    killer = threading.Thread(target=kill_workers, args=(2,), daemon=True)
    killer.start()
    limits = Limits(cell_timeout=90, test_timeout=5, submission_timeout=200)
    run = grade([sub], SOLUTION, tmp_path / "out", jobs=2, limits=limits, progress=False)
    killer.join(timeout=5)
    assert len(kills) == 2
    assert any("victim" in w and "graded again" in w and "exit status -9" in w for w in run.warnings), run.warnings
    (summary,) = run.results
    assert summary["score"] == 0 and any("exit status -9" in e for e in summary["grader_errors"])
    report = json.loads((tmp_path / "out" / "victim.json").read_text())
    assert report["grader_errors"] and "not graded" in report["notes"][0]
    assert report["grade"]["total"] == 0 and report["max_score"] > 0
    page = (tmp_path / "out" / "victim.html").read_text()
    assert "not graded" in page
    assert "victim" in (tmp_path / "out" / "grades.csv").read_text()


# --- without bubblewrap ---------------------------------------------------------------------
REFUSAL = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    from robotraj_gym.grading import Limits, grade
    sub, sol, out = sys.argv[1], sys.argv[2], Path(sys.argv[3])
    limits = Limits(cell_timeout=20, test_timeout=5, submission_timeout=100)
    result = {}
    try:
        grade([sub], sol, out / "refused", limits=limits, progress=False)
        result["refused"] = None
    except Exception as exc:
        result["refused"] = type(exc).__name__ + ": " + str(exc)
    result["refused_wrote"] = sorted(p.name for p in (out / "refused").glob("*")) if (out / "refused").exists() else []
    run = grade([sub], sol, out / "unsafe", limits=limits, progress=False, unsafe_sandbox=True)
    report = json.loads((out / "unsafe" / "correct.json").read_text())
    result.update(score=run.results[0]["score"], errors=run.grader_errors, isolation=report.get("isolation"))
    print("RESULT " + json.dumps(result))
""")


def test_grade_without_bubblewrap_refuses_unless_unsafe(tmp_path):
    nobwrap = tmp_path / "bin"
    nobwrap.mkdir()
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, PATH=str(nobwrap), TMPDIR=str(tmp))
    sub = FIXTURES / "submissions" / "correct.ipynb"
    proc = subprocess.run(
        [sys.executable, "-c", REFUSAL, str(sub), str(SOLUTION), str(tmp_path / "out")],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=150,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert lines, proc.stdout[-2000:] + proc.stderr[-4000:]
    result = json.loads(lines[0][len("RESULT ") :])
    assert result["refused"] and re.search(r"(?i)bubblewrap|bwrap", result["refused"]), result
    assert "unsafe" in result["refused"].lower() or "--unsafe-sandbox" in result["refused"], result  # says how to go on
    assert not [n for n in result["refused_wrote"] if n.endswith((".json", ".html"))], result
    assert result["score"] == 12 and not result["errors"], result
    assert isinstance(result["isolation"], dict) and result["isolation"].get("mode") == "unsafe", result
    assert not list(tmp.glob("robotraj-grading-*"))


def test_grade_cli_documents_unsafe_sandbox(capsys):
    with pytest.raises(SystemExit):
        cli.main(["grade", "--help"])
    assert "--unsafe-sandbox" in capsys.readouterr().out


# --- student-controlled fields, without a kernel --------------------------------------------
def _result() -> SubmissionResult:
    r = SubmissionResult("forged.ipynb", "forged", "lspb_basics", 1, 12.0, score=3.0)
    q = QuestionResult("blend_time", "Blend time", 4.0, points=3.0)
    q.tests = [
        _TestResult("t", "public", 1.0, 1.0, True),
        _TestResult("h", "hidden", 3.0, 2.0, False, "secret message"),
    ]
    r.questions = [q]
    r.cells = [{"index": 1, "status": "skipped", "message": "the notebook's time limit was reached"}]
    r.notes = ["a note with a lone surrogate \ud800"]
    return r


FORGED_VALUES = {
    "execution_count": ["abc", 10**40, -5, {"a": 1}, 1.5, True, [1], None],
    "outputs": [
        [{"output_type": "bogus", "text": "x"}],
        [{"output_type": "display_data", "data": [1, 2], "metadata": {}}],
        [{"output_type": "stream", "name": "stdout", "text": 5}],
        [{"output_type": "stream", "name": 7, "text": ["a", 1]}],
        ["hello", 3, None],
        {"a": 1},
        "x",
        None,
        [
            {
                "output_type": "execute_result",
                "data": {"text/plain": 5, "text/html": "<script>alert('forged')</script>"},
                "metadata": "m",
                "execution_count": "z",
            }
        ],
        [
            {
                "output_type": "display_data",
                "data": {"text/html": "<img src=x onerror=alert('forged')>", "image/png": "not base64!"},
            }
        ],
        [{"output_type": "error", "ename": 3, "evalue": None, "traceback": "tb"}],
        [{"text": "x"}],
        [{"output_type": "stream", "name": "stdout", "text": "lone \ud800 surrogate"}],
    ],
    "source": [5, ["a", 3], None, {"x": 1}, "\udcff", ["print(1)\n", "print(2)"]],
    "id": [5, None, {"a": 1}],
    "cell_type": [{"x": 1}, None, 3, "raw"],
    "metadata": [None, "x", {"robotraj": "q"}, {"robotraj": {"question": 5}}, {"robotraj": {"tests": None}}],
    "attachments": ["zz", {"a.png": 5}],
}


def test_feedback_html_survives_forged_fields():
    base = nbformat.read(RELEASED, as_version=4)
    failures = []
    for field, values in FORGED_VALUES.items():
        for value in values:
            for index in (0, 1, 3, 4):  # markdown and code cells, an answer cell among them
                nb = copy.deepcopy(base)
                nb.cells[index][field] = value
                try:
                    page = feedback_html(_result(), nb)
                    page.encode("utf-8")
                except Exception as exc:
                    failures.append(f"cell {index} {field}={value!r}: {type(exc).__name__}: {exc}"[:300])
                    continue
                if "alert('forged')" in page or "secret message" in page:
                    failures.append(f"cell {index} {field}={value!r}: unsafe page")
    nb = copy.deepcopy(base)
    nb.cells += ["not a cell", None, 5]
    nb["metadata"] = "not a dict"
    for executed in (nb, None, {"cells": "not a list"}, "not a notebook"):
        try:
            feedback_html(_result(), executed)
        except Exception as exc:
            failures.append(f"notebook {str(executed)[:40]!r}: {type(exc).__name__}: {exc}"[:300])
    assert not failures, "\n".join(failures)


def test_feedback_html_shows_no_output_of_cells_that_did_not_run():
    nb = nbformat.read(RELEASED, as_version=4)
    forged = {"output_type": "stream", "name": "stdout", "text": "Score: 12 / 12 (forged)"}
    nb.cells[1]["outputs"] = [forged]  # cell 1 is noted as skipped in _result()
    nb.cells.append(nbformat.v4.new_code_cell("", outputs=[nbformat.v4.new_output(**forged)], execution_count=3))
    assert "(forged)" not in feedback_html(_result(), nb)


def test_malformed_submissions_earn_a_note_not_a_grader_error(tmp_path):
    assignment = load_assignment(SOLUTION)
    base = json.loads(RELEASED.read_text())
    failures = []
    for name, forge in hostile.UNREADABLE_FORGERIES.items():
        nb = copy.deepcopy(base)
        if forge is None:
            nb["cells"].append("a string, not a cell")
        else:
            forge(nb["cells"][3])
        path = tmp_path / f"{name}.ipynb"
        path.write_text(json.dumps(nb))
        try:
            result, _ = asyncio.run(
                grade_notebook(
                    assignment, path, key=name, seed=1, limits=Limits(cell_timeout=10), run_root=tmp_path, private=[]
                )
            )
        except Exception as exc:
            failures.append(f"{name}: grade_notebook raised {type(exc).__name__}: {exc}")
            continue
        if result.grader_errors:
            failures.append(f"{name}: grader errors {result.grader_errors}")
        try:
            feedback_html(result, None)
        except Exception as exc:
            failures.append(f"{name}: feedback failed: {exc}")
    assert not failures, "\n".join(failures)
