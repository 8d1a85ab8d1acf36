"""One student's kernel: sandboxed, restartable, asked only for plain data.

:class:`SandboxKernel` starts ``ipykernel`` through ``_sandbox.py``, runs
the submission's cells with nbclient under time and output limits, and
answers the tests' requests through the ``_robotraj_rpc`` agent. When the
kernel dies or stops responding it is started again and the cells that ran
before are replayed, so only what depended on the crash is lost.

Two ways to isolate it (``Limits.isolation``):

* ``"bubblewrap"`` (``robotraj grade``): the allow-list of
  :mod:`.isolation`, enforced by bwrap; the submission is copied into the
  sandbox's own tmpfs from memory, never read in place;
* ``"local"`` (``robotraj check`` on a student's laptop, and ``grade
  --unsafe-sandbox``): resource limits, no new processes and Landlock where
  the system has them, in a fresh directory holding only the submission.

Either way the channels are jupyter_client's ``ipc`` transport (Unix
sockets in a folder of this kernel's own; TCP on loopback on Windows), and
every message is size-bounded on the grader's side (:class:`Limits`
``iopub_message_bytes``, ``iopub_queue``): a larger one is dropped, counted
in the report, and whatever answer it carried fails.
"""

from __future__ import annotations

import asyncio
import functools
import json
import math
import os
import re
import secrets
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from queue import Empty
from typing import Any, BinaryIO

import nbformat
import zmq
import zmq.asyncio
from jupyter_client import AsyncKernelClient, AsyncKernelManager
from jupyter_client.kernelspec import KernelSpecManager
from nbclient import NotebookClient
from nbclient.exceptions import DeadKernelError
from zmq.utils.monitor import parse_monitor_message

from . import isolation, wire
from .testing import StudentError

_HERE = Path(__file__).resolve().parent
_SANDBOX_SCRIPT = _HERE / "_sandbox.py"
_RPC_SOURCE = (_HERE / "_kernel_rpc.py").read_text()
_SPEC_NAME = "robotraj-sandbox"
_TIMEOUT_ENAME = "GraderTimeout"
_KEPT_MIMETYPES = ("text/plain", "image/png", "image/jpeg")
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_CELL_LINE = re.compile(r"Cell In\[\d*\], line (\d+)")


def _error_line(traceback: Any) -> str:
    """`` (line N)`` of the cell's own line that raised, from IPython's traceback (the first frame in a cell)."""
    if not isinstance(traceback, list):
        return ""
    for frame in traceback[:50]:
        if isinstance(frame, str):
            found = _CELL_LINE.search(_ANSI.sub("", frame[:2000]))
            if found:
                return f" (line {found.group(1)})"
    return ""


@dataclass
class Limits:
    """Limits for one submission's kernel (seconds, bytes, counts)."""

    cell_timeout: float = 60.0
    test_timeout: float = 10.0
    submission_timeout: float = 900.0
    startup_timeout: float = 60.0
    cell_output_chars: int = 300_000
    total_output_chars: int = 3_000_000
    memory_bytes: int = 2 << 30
    file_size_bytes: int = 64 << 20
    open_files: int = 1024
    processes: int = 32
    max_restarts: int = 5
    reply_chars: int = wire.MAX_REPLY_CHARS
    reply_items: int = 2_000_000
    sandbox: bool = True
    #: "bubblewrap" (grade) or "local" (check, and grade --unsafe-sandbox); see the module docstring.
    isolation: str = "local"
    #: Size of the kernel's writable tmpfs under bubblewrap (work folder, HOME, TMPDIR).
    disk_bytes: int = 256 << 20
    #: Largest message the grader accepts from the kernel; a larger one is dropped (and counted).
    iopub_message_bytes: int = 16 << 20
    #: Messages the grader queues per channel before the kernel's further messages are dropped.
    iopub_queue: int = 16
    #: Messages per notebook the grader processes at all (beyond it they are ignored and counted).
    iopub_messages: int = 200_000

    def to_dict(self) -> dict:
        return dict(self.__dict__)

    def with_settings(self, settings: dict) -> Limits:
        """These limits with ``cell_timeout``/``test_timeout``/``submission_timeout``/``memory_mb`` replaced."""
        values = self.to_dict()
        for key, value in settings.items():
            if value is None:
                continue
            if key == "memory_mb":
                values["memory_bytes"] = int(value) << 20
            elif key in ("cell_timeout", "test_timeout", "submission_timeout"):
                values[key] = float(value)
            else:
                raise ValueError(f"unknown limit {key!r}")
        return Limits(**values)


@dataclass
class CellOutcome:
    """What happened when one submitted cell ran."""

    index: int
    status: str  # "ok", "error", "timeout", "crashed", "skipped"
    message: str = ""

    @property
    def replayable(self) -> bool:
        return self.status in ("ok", "error")


class _Client(NotebookClient):
    """nbclient that keeps at most ``cell_output_chars`` of output per cell
    (``total_output_chars`` per notebook), only plain-text and image
    outputs, and no widgets or display updates."""

    def __init__(self, nb, km, cell_output_chars: int, total_output_chars: int, messages: int, **kw):
        super().__init__(nb, km=km, **kw)
        self.cell_output_chars = cell_output_chars
        self.total_left = total_output_chars
        self.messages_left = messages
        self.ignored_messages = 0
        self.used_chars: dict[int, int] = {}
        self.last_reply: dict[str, Any] | None = None

    def process_message(self, msg, cell, cell_index):
        kind = msg.get("msg_type")
        if kind != "status":
            self.messages_left -= 1
            if self.messages_left < 0:
                self.ignored_messages += 1
                return None
        if kind == "update_display_data":
            return None  # outputs are kept as first shown: no later message may rewrite them
        content = msg.get("content")
        if isinstance(content, dict) and content.get("transient"):
            # Without display ids nothing can refer back to an output (nbclient then tracks none).
            msg = dict(msg, content=dict(content, transient=None))
        return super().process_message(msg, cell, cell_index)

    def output(self, outs, msg, display_id, cell_index):
        budget = self.cell_output_chars - self.used_chars.get(cell_index, 0)
        if budget < 0:
            return None  # already truncated
        size = _content_size(msg)
        if size > min(budget, self.total_left):
            budget = max(0, min(budget, self.total_left))
            self.used_chars[cell_index] = self.cell_output_chars + 1
            self.total_left -= budget
            if msg["msg_type"] == "stream":
                text = msg["content"].get("text", "")[:budget]
                outs.append(nbformat.v4.new_output("stream", name=msg["content"].get("name", "stdout"), text=text))
            outs.append(
                nbformat.v4.new_output(
                    "stream",
                    name="stderr",
                    text=f"\n[grader: output beyond {self.cell_output_chars:,} characters was dropped]\n",
                )
            )
            return None
        self.used_chars[cell_index] = self.cell_output_chars - budget + size
        self.total_left -= size
        out = super().output(outs, msg, None, cell_index)
        if out is not None and "data" in out:
            out["data"] = {k: v for k, v in out["data"].items() if k in _KEPT_MIMETYPES}
            out["metadata"] = {}
            if not out["data"] and outs and outs[-1] is out:
                outs.pop()  # nothing the feedback page may show (HTML, scripts, custom types)
                return None
        return out

    def handle_comm_msg(self, outs, msg, cell_index):
        return None  # widgets are not graded and not shown


def _content_size(msg: dict) -> int:
    content = msg.get("content", {})
    size = len(content.get("text", "") or "")
    for value in (content.get("data") or {}).values():
        size += len(value) if isinstance(value, str) else len(json.dumps(value))
    size += len(content.get("evalue", "") or "")
    size += sum(len(line) for line in content.get("traceback", []) or [])
    return size


def _kernel_sys_path() -> tuple[str, ...]:
    """sys.path of a fresh interpreter like the kernel's (the dirs imports must list)."""
    return isolation.interpreter_sys_path(sys.executable)


def _write_kernel_spec(spec_root: Path, argv: list[str], interrupt_mode: str) -> Path:
    spec_dir = spec_root / _SPEC_NAME
    spec_dir.mkdir(parents=True, exist_ok=True)
    spec = {
        "argv": argv,
        "display_name": "robotraj grading sandbox",
        "language": "python",
        "interrupt_mode": interrupt_mode,
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    return spec_root


@functools.cache
def _matplotlib_cache() -> Path | None:
    try:
        import matplotlib  # lazy: matplotlib is optional for the grader; this only warms its font cache
        from matplotlib import font_manager  # noqa: F401  (builds the font cache once)

        return Path(matplotlib.get_cachedir())
    except Exception:
        return None


class SandboxKernel:
    """A kernel for one submission, with its own folder ``base`` under ``run_root``.

    Under bubblewrap the kernel sees none of ``run_root`` except its channel
    folder. In the local mode ``private`` lists paths it must not read
    (solutions, the grader's output, other submissions); ``run_root`` is
    private too, except this kernel's own ``work`` and ``home`` directories.
    """

    def __init__(
        self, run_root: Path, submission: Path, limits: Limits, private: list[Path], agent_config: dict | None = None
    ):
        self.limits = limits
        #: JSON-able settings handed to the agent's ``install`` before any student code runs.
        self.agent_config = dict(agent_config or {})
        self.run_root = Path(run_root)
        self.base = Path(tempfile.mkdtemp(prefix="k-", dir=self.run_root))  # short: socket paths are limited
        self.bubblewrap = limits.isolation == "bubblewrap"
        self.submission_name = Path(submission).name
        self.submission_bytes = Path(submission).read_bytes()
        self.uid = isolation.kernel_uid() if self.bubblewrap else None
        self.work = self.base / "work"
        self.home = self.base / "home"
        if not self.bubblewrap:
            self.work.mkdir()
            self.home.mkdir()
            (self.work / self.submission_name).write_bytes(self.submission_bytes)
        self.private = [str(Path(p).resolve()) for p in private] + [str(self.run_root.resolve())]
        self.km: AsyncKernelManager | None = None
        self.kc: AsyncKernelClient | None = None
        self.client: _Client | None = None
        self.context: zmq.asyncio.Context | None = None
        self.history: list[str] = []  # sources of the cells that ran to the end, for replay
        self.restarts = 0
        self.dead_reason: str | None = None
        self.sandbox_report: dict = {}
        self.isolation_report: dict = {}
        self.dropped_messages = {"oversize": 0, "over_count": 0}
        self._monitors: list = []
        self._log: BinaryIO | None = None
        self.channels: Path | None = None

    # The kernel's parts, which start() makes and stop()/close() drop. Asking for one outside that
    # span is a bug of the grader's, not something a notebook can cause.
    def _running_km(self) -> AsyncKernelManager:
        if self.km is None:
            raise RuntimeError("the kernel is not running")
        return self.km

    def _running_kc(self) -> AsyncKernelClient:
        if self.kc is None:
            raise RuntimeError("the kernel's channels are not open")
        return self.kc

    def _running_client(self) -> _Client:
        if self.client is None:
            raise RuntimeError("the kernel was never started")
        return self.client

    def _channel_dir(self) -> Path:
        if self.channels is None:
            raise RuntimeError("the kernel has no channel folder")
        return self.channels

    # --- lifecycle ---------------------------------------------------------------------
    def _inner_config(self, report: Path) -> dict:
        """Settings for _sandbox.py, the last step before ipykernel."""
        lim = self.limits
        return {
            "python": sys.executable,
            "limits": {
                "memory_bytes": lim.memory_bytes,
                "cpu_seconds": int(lim.submission_timeout + 60),
                "file_size_bytes": lim.file_size_bytes,
                "open_files": lim.open_files,
                "processes": lim.processes,
            },
            "drop_to_uid": self.uid,
            "landlock": lim.sandbox and not self.bubblewrap,
            "no_fork": lim.sandbox,
            "private": self.private,
            "writable": [str(self.work), str(self.home), str(self.channels)],
            "import_dirs": list(_kernel_sys_path()),
            "report": str(report),
        }

    def _local_env(self) -> dict[str, str]:
        home = self.home
        for sub in ("tmp", ".ipython", ".matplotlib", ".jupyter"):
            (home / sub).mkdir(exist_ok=True)
        cache = _matplotlib_cache()
        if cache is not None:
            for font_list in cache.glob("fontlist-*.json"):
                shutil.copyfile(font_list, home / ".matplotlib" / font_list.name)
        env = {
            "PATH": os.environ.get("PATH", os.defpath),
            "HOME": str(home),
            "TMPDIR": str(home / "tmp"),
            "IPYTHONDIR": str(home / ".ipython"),
            "MPLCONFIGDIR": str(home / ".matplotlib"),
            "JUPYTER_CONFIG_DIR": str(home / ".jupyter"),
            "JUPYTER_DATA_DIR": str(home / ".jupyter"),
            "JUPYTER_RUNTIME_DIR": str(home / ".jupyter"),
        }
        if sys.platform == "win32" and "SYSTEMROOT" in os.environ:
            env["SYSTEMROOT"] = os.environ["SYSTEMROOT"]  # Windows' sockets need it
        env = isolation.kernel_environment(env)
        env["ROBOTRAJ_SANDBOX"] = json.dumps(self._inner_config(self.home / "sandbox.json"))
        return env

    def _new_channels(self) -> None:
        """A fresh channel folder (sockets and connection file) readable by this kernel only.

        It sits right in the run folder with a short name: a Unix socket's
        path must stay under 108 bytes.
        """
        self._drop_channels()
        while True:
            candidate = self.run_root / f"c{secrets.token_hex(3)}"
            try:
                candidate.mkdir(mode=0o700)
                break
            except FileExistsError:
                continue
        self.channels = candidate
        if self.uid is not None:
            os.chown(self.channels, self.uid, self.uid)
        os.chmod(self.channels, 0o700)

    def _kernel_manager(self, spec_root: Path) -> AsyncKernelManager:
        channels = self._channel_dir()
        ipc = sys.platform != "win32"
        settings = {"transport": "ipc", "ip": str(channels / "s")} if ipc else {}
        km = AsyncKernelManager(
            kernel_name=_SPEC_NAME,
            kernel_spec_manager=KernelSpecManager(kernel_dirs=[str(spec_root)]),
            connection_file=str(channels / "connection.json"),
            context=self.context,
            **settings,
        )
        km.write_connection_file()
        if self.uid is not None:
            os.chown(km.connection_file, self.uid, self.uid)
        return km

    def _bounded_context(self) -> zmq.asyncio.Context:
        """A zmq context whose sockets refuse oversized messages and queue few."""
        ctx = zmq.asyncio.Context()
        ctx.setsockopt(zmq.MAXMSGSIZE, int(self.limits.iopub_message_bytes))
        ctx.setsockopt(zmq.RCVHWM, int(self.limits.iopub_queue))
        ctx.setsockopt(zmq.LINGER, 0)
        return ctx

    async def _launch(self) -> None:
        spec_root = self.base / "spec"
        report_file = self._channel_dir() / "sandbox.json"
        if not self.bubblewrap:
            _write_kernel_spec(spec_root, [sys.executable, str(_SANDBOX_SCRIPT), "-f", "{connection_file}"], "signal")
            self.km = self._kernel_manager(spec_root)
            await self.km.start_kernel(cwd=str(self.work), env=self._local_env(), stdout=self._log, stderr=self._log)
            self.isolation_report = self._local_report()
            return
        env = isolation.kernel_environment({"ROBOTRAJ_SANDBOX": json.dumps(self._inner_config(report_file))})
        fonts = []
        cache = _matplotlib_cache()
        if cache is not None:
            fonts = [(str(f), f"{isolation.HOME_DIR}/.matplotlib/{f.name}") for f in cache.glob("fontlist-*.json")]
        data = os.memfd_create("submission", 0)
        try:
            os.write(data, self.submission_bytes)
            os.lseek(data, 0, os.SEEK_SET)
            launch = isolation.bwrap_command(
                kernel_argv=[sys.executable, str(_SANDBOX_SCRIPT), "-f", "{connection_file}"],
                channel_dir=str(self.channels),
                submission_fd=data,
                submission_name=self.submission_name,
                disk_bytes=self.limits.disk_bytes,
                env=env,
                uid=self.uid,
                extra_ro=fonts,
            )
            _write_kernel_spec(spec_root, launch.argv, "message")
            self.km = self._kernel_manager(spec_root)
            await self.km.start_kernel(
                cwd=str(self.base),
                env={"PATH": os.defpath},
                stdout=self._log,
                stderr=self._log,
                pass_fds=launch.pass_fds,
            )
        finally:
            os.close(data)
        self.isolation_report = dict(launch.report, bwrap_version=isolation.bwrap_version())

    def _local_report(self) -> dict:
        if self.limits.sandbox:
            return {
                "mode": "local",
                "namespaces": [],
                "network": "the host's",
                "filesystem": "the host's, narrowed by Landlock where available",
                "environment": "built from scratch",
            }
        return {"mode": "none", "namespaces": [], "network": "the host's", "filesystem": "the host's"}

    def _watch_for_drops(self) -> None:
        """Count, and recover from, the connections zmq closes over a message above ``iopub_message_bytes``.

        zmq drops such a connection and does not reconnect it by itself, so a
        watcher per channel connects again at once: the oversized message is
        lost (with what arrived while reconnecting), the channel is not.
        """
        self._monitors = []
        kc = self._running_kc()
        for channel in (kc.iopub_channel, kc.shell_channel):
            try:
                monitor = channel.socket.get_monitor_socket(zmq.EVENT_DISCONNECTED)
            except (zmq.ZMQError, AttributeError):
                continue
            task = asyncio.ensure_future(self._reconnect_on_drop(channel.socket, monitor))
            self._monitors.append((monitor, task))

    async def _reconnect_on_drop(self, socket, monitor) -> None:
        while True:
            try:
                event = parse_monitor_message(await monitor.recv_multipart())
            except (zmq.ZMQError, asyncio.CancelledError):
                return
            if self.km is None or not await self.km.is_alive():
                return  # the kernel ended: not a drop
            self.dropped_messages["oversize"] += 1
            endpoint = event["endpoint"].decode()
            try:
                socket.disconnect(endpoint)
            except zmq.ZMQError:
                pass
            socket.connect(endpoint)

    def message_report(self) -> dict:
        """The message bounds and what they dropped, for the report."""
        ignored = self.client.ignored_messages if self.client is not None else 0
        return {
            "max_bytes": self.limits.iopub_message_bytes,
            "queue": self.limits.iopub_queue,
            "per_notebook": self.limits.iopub_messages,
            "dropped_oversize": self.dropped_messages["oversize"],
            "ignored_over_count": ignored,
        }

    async def start(self) -> None:
        if self._log is None:
            self._log = open(self.base / "kernel.log", "ab")  # noqa: SIM115 - closed in close()
        if self.context is None:
            self.context = self._bounded_context()
        self._new_channels()
        try:
            await self._launch()
            self.kc = kc = self._running_km().client(context=self.context)
            kc.start_channels()
            await kc.wait_for_ready(timeout=self.limits.startup_timeout)
        except Exception as exc:
            raise StudentError(f"the kernel did not start ({type(exc).__name__}: {exc}); see the kernel log") from None
        self._watch_for_drops()
        report = (self._channel_dir() if self.bubblewrap else self.home) / "sandbox.json"
        try:
            self.sandbox_report = json.loads(report.read_text()[:100_000])
        except (OSError, ValueError):
            self.sandbox_report = {}
        self.isolation_report["inner"] = self.sandbox_report
        self.client = client = _Client(
            nbformat.v4.new_notebook(),
            self.km,
            self.limits.cell_output_chars,
            self.limits.total_output_chars,
            self.limits.iopub_messages,
            timeout=math.ceil(self.limits.cell_timeout),
            allow_errors=True,
            interrupt_on_timeout=True,
            error_on_timeout={"ename": _TIMEOUT_ENAME, "evalue": "time limit", "traceback": []},
            iopub_timeout=2,
            shell_timeout_interval=1,
            record_timing=False,
        )
        client.kc = kc
        client.on_cell_executed = self._remember_reply
        await self._bootstrap()

    def _remember_reply(self, cell=None, cell_index=None, execute_reply=None, **_):
        self._running_client().last_reply = execute_reply

    async def _bootstrap(self) -> None:
        code = (
            "import sys as __s, types as __t\n"
            "__m = __t.ModuleType('_robotraj_rpc')\n"
            f"exec(compile({_RPC_SOURCE!r}, '<robotraj_rpc>', 'exec'), __m.__dict__)\n"
            f"__m.install({json.dumps(self.agent_config)!r})\n"
            "__s.modules['_robotraj_rpc'] = __m\n"
            "del __s, __t, __m\n"
        )
        msg_id = self._running_kc().execute(code, silent=True, store_history=False, allow_stdin=False)
        reply = await self._shell_reply(msg_id, self.limits.startup_timeout)
        if reply is None or reply["content"].get("status") != "ok":
            raise StudentError("the grader's agent could not be installed in the kernel")

    async def stop(self) -> None:
        for monitor, task in self._monitors:
            task.cancel()
            monitor.close(linger=0)
        self._monitors = []
        if self.kc is not None:
            self.kc.stop_channels()
            self.kc = None
        if self.km is not None:
            try:
                await self.km.shutdown_kernel(now=True)
            except Exception:
                pass
            self.km = None

    def _drop_channels(self) -> None:
        channels = getattr(self, "channels", None)
        if channels is not None:
            shutil.rmtree(channels, ignore_errors=True)
            self.channels = None

    async def close(self) -> None:
        await self.stop()
        self._drop_channels()
        if self._log is not None:
            self._log.close()
            self._log = None
        if self.context is not None:
            self.context.destroy(linger=0)
            self.context = None
        shutil.rmtree(self.base, ignore_errors=True)

    async def _restart(self, why: str, deadline: float) -> None:
        """New kernel, then replay the cells that ran before (their outputs are not kept)."""
        await self.stop()
        self.restarts += 1
        if self.restarts > self.limits.max_restarts:
            self.dead_reason = (
                f"the kernel was restarted {self.limits.max_restarts} times ({why}); grading of this notebook stopped"
            )
            return
        try:
            await self.start()
        except StudentError as exc:
            self.dead_reason = str(exc)
            return
        replay, self.history = self.history, []
        scratch = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source) for source in replay])
        for position in range(len(scratch.cells)):
            if self.dead_reason is not None or time.monotonic() >= deadline:
                return
            outcome = await self.run_cell(scratch, position, deadline)
            if not outcome.replayable:
                return

    # --- cells ---------------------------------------------------------------------------
    async def run_cell(self, nb, index: int, deadline: float) -> CellOutcome:
        """Execute code cell ``nb.cells[index]`` (its outputs are written into it)."""
        cell = nb.cells[index]
        if self.dead_reason is not None:
            return CellOutcome(index, "skipped", self.dead_reason)
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return CellOutcome(index, "skipped", "the notebook's time limit was reached before this cell")
        client = self._running_client()
        client.nb = nb
        client.timeout = max(1, math.ceil(min(self.limits.cell_timeout, remaining)))
        client.last_reply = None
        client.used_chars.pop(index, None)
        drops_before = self.dropped_messages["oversize"]
        try:
            await client.async_execute_cell(cell, index, store_history=True)
            if self.dropped_messages["oversize"] > drops_before:
                note = f"\n[grader: a message over {self.limits.iopub_message_bytes:,} bytes was dropped]\n"
                cell.outputs.append(nbformat.v4.new_output("stream", name="stderr", text=note))
        except DeadKernelError:
            await self._restart("the kernel died", deadline)
            return CellOutcome(
                index,
                "crashed",
                "the kernel died while running this cell; it was restarted and the cells before it were run again",
            )
        except Exception as exc:
            await self._restart(type(exc).__name__, deadline)
            return CellOutcome(
                index,
                "crashed",
                f"the kernel stopped responding or sent unreadable messages ({type(exc).__name__}); it was restarted",
            )
        reply: dict[str, Any] | None = client.last_reply  # set by _remember_reply while the cell ran
        content = (reply or {}).get("content", {})
        if content.get("ename") == _TIMEOUT_ENAME:
            limit = f"{client.timeout} s"
            if not await self._responsive():
                await self._restart("a cell ignored the interrupt", deadline)
                return CellOutcome(
                    index, "timeout", f"stopped after {limit}; the kernel ignored the interrupt and was restarted"
                )
            return CellOutcome(index, "timeout", f"stopped after {limit} (the cell time limit)")
        self.history.append(cell.source)
        if content.get("status") == "error":
            error = f"{content.get('ename', 'Error')}: {content.get('evalue', '')}"[:500]
            return CellOutcome(index, "error", error + _error_line(content.get("traceback")))
        return CellOutcome(index, "ok")

    async def _responsive(self, wait: float = 3.0) -> bool:
        """After an interrupt: does the kernel answer a trivial request in time?"""
        try:
            msg_id = self._running_kc().execute("", silent=True, store_history=False)
            return await self._shell_reply(msg_id, wait) is not None
        except Exception:
            return False

    async def _shell_reply(self, msg_id: str, timeout: float) -> dict | None:
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            try:
                msg = await self._running_kc().get_shell_msg(timeout=min(remaining, 0.5))
            except Empty:
                if not await self._running_km().is_alive():
                    return None
                continue
            except Exception:
                return None
            if msg["parent_header"].get("msg_id") == msg_id:
                return msg

    # --- requests from tests -------------------------------------------------------------
    async def request(self, request: dict, timeout: float, deadline: float) -> Any:
        """Evaluate one request in the kernel; the decoded plain answer or StudentError."""
        if self.dead_reason is not None:
            raise StudentError(self.dead_reason)
        timeout = min(timeout, deadline - time.monotonic())
        if timeout <= 0:
            raise StudentError("the notebook's time limit was reached")
        nonce = secrets.token_hex(16)
        mimetype = wire.reply_mimetype(nonce)
        msg_id = self._running_kc().execute(
            wire.request_code(nonce, request), silent=False, store_history=False, allow_stdin=False
        )
        limit = time.monotonic() + timeout
        reply, replies = None, 0
        while True:
            remaining = limit - time.monotonic()
            if remaining <= 0:
                await self._stop_request(msg_id, deadline)
                raise StudentError(f"no answer within the time limit of {timeout:.3g} s")
            try:
                msg = await self._running_kc().get_iopub_msg(timeout=min(remaining, 0.5))
            except Empty:
                if not await self._running_km().is_alive():
                    await self._restart("the kernel died", deadline)
                    raise StudentError("the kernel died while answering; it was restarted") from None
                continue
            except Exception as exc:
                await self._restart(type(exc).__name__, deadline)
                raise StudentError(
                    f"the kernel's messages could not be read ({type(exc).__name__}); it was restarted"
                ) from None
            if msg["parent_header"].get("msg_id") != msg_id:
                continue
            kind, content = msg["msg_type"], msg["content"]
            if kind != "status":
                client = self._running_client()
                client.messages_left -= 1
                if client.messages_left < 0:
                    client.ignored_messages += 1
                    continue
            if kind == "display_data" and mimetype in (content.get("data") or {}):
                replies += 1
                reply = content["data"][mimetype]
            elif kind == "status" and content.get("execution_state") == "idle":
                break
        await self._shell_reply(msg_id, 2.0)
        if replies != 1:
            raise StudentError(
                "the kernel sent no answer" if replies == 0 else "the kernel sent more than one answer to one request"
            )
        return wire.decode_reply(reply, self.limits.reply_chars)

    async def _stop_request(self, msg_id: str, deadline: float) -> None:
        try:
            await self._running_km().interrupt_kernel()
        except Exception:
            pass
        end = time.monotonic() + 3.0
        while time.monotonic() < end:
            try:
                msg = await self._running_kc().get_iopub_msg(timeout=0.5)
            except Empty:
                if not await self._running_km().is_alive():
                    break
                continue
            except Exception:
                break
            if (
                msg["parent_header"].get("msg_id") == msg_id
                and msg["msg_type"] == "status"
                and msg["content"].get("execution_state") == "idle"
            ):
                await self._shell_reply(msg_id, 1.0)
                return
        await self._restart("a request ignored the interrupt", deadline)
