"""How a student's kernel is isolated: the allow-list, and the bubblewrap command that enforces it.

``robotraj grade`` starts every kernel inside bubblewrap (``bwrap``, the
sandbox Flatpak uses). What the kernel *can* reach is listed here, and
nothing else exists for it:

* read-only: the Python installation the grader runs (the interpreter, its
  shared library, the standard library and every ``site-packages`` folder of
  its ``sys.path``), the ``robotraj_gym`` package folder alone (not the
  repository around it), and the system libraries (``/usr/lib*``,
  ``/etc/ld.so.cache``), each at the same path as on the host;
* read-write: ``/sandbox``, a fresh tmpfs of ``Limits.disk_bytes`` (its work
  folder, ``HOME`` and ``TMPDIR``), which holds a copy of its own submission
  and disappears with the sandbox;
* its own channel folder (jupyter_client's ``ipc`` transport: Unix sockets
  and the connection file), which no other kernel can see;
* a new ``/proc`` (its own PID namespace: the grader and other kernels do
  not exist for it), a minimal ``/dev``, a network namespace holding only
  its own loopback, and new IPC, UTS and cgroup namespaces;
* an environment built from scratch (:func:`kernel_environment`).

When the grader runs as root the kernel drops to an unprivileged uid of its
own before any student code runs; otherwise it runs in a user namespace of
its own. Either way it holds no privilege over any process outside its
sandbox, and resource limits (rlimits, a seccomp filter against new
processes and namespaces) are set by ``_sandbox.py`` before ipykernel starts.

:func:`require` checks once per process that bubblewrap works on this system
and raises :class:`SandboxUnavailableError`, naming what is missing, when it
does not.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: The read-write tmpfs inside the sandbox, and its folders.
SANDBOX_ROOT = "/sandbox"
WORK_DIR = SANDBOX_ROOT + "/work"
HOME_DIR = SANDBOX_ROOT + "/home"
TMP_DIR = SANDBOX_ROOT + "/tmp"

#: Kernels of a root grader run as uid/gid KERNEL_UID_BASE + (worker pid mod KERNEL_UID_SPAN):
#: far above any account, and different for kernels graded in parallel.
KERNEL_UID_BASE = 2_000_000_000
KERNEL_UID_SPAN = 4_000_000

_SYSTEM_LIBRARIES = ("/usr/lib", "/usr/lib64", "/usr/lib32", "/usr/libx32")
_TOP_LEVEL_LINKS = ("/lib", "/lib64", "/lib32", "/libx32", "/bin", "/sbin")
_SYSTEM_FILES = ("/etc/ld.so.cache", "/etc/ld.so.conf")

INSTALL_HINT = (
    "install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap; Fedora: dnf install bubblewrap; "
    "Arch: pacman -S bubblewrap) and make sure the kernel allows it to create namespaces "
    "(unprivileged user namespaces when grading as a normal user: sysctl kernel.unprivileged_userns_clone=1, "
    "and on Ubuntu >= 23.10 an AppArmor profile for bwrap); or pass --unsafe-sandbox to grade without "
    "this isolation (recorded in every report)"
)


class SandboxUnavailableError(RuntimeError):
    """The system cannot isolate kernels as ``grade`` requires."""


@dataclass(frozen=True)
class FileView:
    """The host paths a kernel sees read-only (each at the same path inside)."""

    read_only: tuple[str, ...]
    links: tuple[tuple[str, str], ...]  # (target, link) for top-level symlinks such as /lib -> usr/lib
    left_out: tuple[str, ...]  # sys.path entries of the grader's Python that the kernel does not see
    python: str

    def to_dict(self) -> dict:
        return {
            "read_only": list(self.read_only),
            "links": [list(x) for x in self.links],
            "left_out_of_sys_path": list(self.left_out),
            "python": self.python,
        }


def _real(path: str | Path) -> str:
    return os.path.realpath(path)


def _is_within(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip("/") + "/")


@functools.cache
def interpreter_sys_path(python: str) -> tuple[str, ...]:
    """``sys.path`` of a fresh ``python`` started in an empty folder with an empty environment."""
    with tempfile.TemporaryDirectory() as empty:
        out = subprocess.run(
            [python, "-c", "import json, sys; print(json.dumps(sys.path))"],
            cwd=empty,
            env={"PATH": os.defpath, "HOME": empty},
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
    return tuple(p for p in json.loads(out.stdout) if p and p != empty)


def _package_dir(name: str) -> str | None:
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        return None
    return _real(next(iter(spec.submodule_search_locations)))


def _shared_libpython() -> list[str]:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return []
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    names = {sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")}
    return [os.path.join(libdir, n) for n in names if n and os.path.exists(os.path.join(libdir, n))]


@functools.cache
def file_view(python: str = sys.executable) -> FileView:
    """The allow-list: what a kernel run by ``python`` may read, computed from the installation."""
    prefixes = {_real(sys.prefix), _real(sys.base_prefix)}
    paths: list[str] = []
    left_out: list[str] = []
    for entry in interpreter_sys_path(python):
        real = _real(entry)
        name = os.path.basename(real.rstrip("/"))
        if name in ("site-packages", "dist-packages") or any(_is_within(real, p) for p in prefixes):
            paths.append(real)
        else:
            left_out.append(entry)  # e.g. a source checkout put on sys.path by an editable install
    package = _package_dir("robotraj_gym")
    if package:
        paths.append(package)
    paths.append(python)  # bound at its own path; bwrap resolves a symlink to the real binary
    paths.append(_real(python))
    venv_cfg = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(python))), "pyvenv.cfg")
    if os.path.isfile(venv_cfg):
        paths.append(venv_cfg)
    paths += _shared_libpython()
    paths += [p for p in _SYSTEM_LIBRARIES + _SYSTEM_FILES if os.path.exists(p)]
    links = tuple((os.readlink(p), p) for p in _TOP_LEVEL_LINKS if os.path.islink(p))
    paths += [p for p in _TOP_LEVEL_LINKS if os.path.isdir(p) and not os.path.islink(p) and p not in ("/bin", "/sbin")]
    unique: list[str] = []
    for p in paths:
        if os.path.exists(p) and p not in unique:
            unique.append(p)
    # A path inside another one is bound anyway (after it), which is harmless; keep order: parents first.
    unique.sort(key=lambda p: (p.count("/"), p))
    return FileView(tuple(unique), links, tuple(left_out), python)


def kernel_uid() -> int | None:
    """The uid a root grader's kernels drop to (None: not root, the user namespace isolates)."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return None
    return KERNEL_UID_BASE + os.getpid() % KERNEL_UID_SPAN


def kernel_environment(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The kernel's whole environment: nothing is inherited from the grader."""
    home = HOME_DIR
    env = {
        "PATH": "/usr/bin:/bin",
        "LANG": "C.UTF-8",
        "HOME": home,
        "USER": "student",
        "LOGNAME": "student",
        "TMPDIR": TMP_DIR,
        "IPYTHONDIR": home + "/.ipython",
        "MPLCONFIGDIR": home + "/.matplotlib",
        "MPLBACKEND": "agg",
        "JUPYTER_CONFIG_DIR": home + "/.jupyter",
        "JUPYTER_DATA_DIR": home + "/.jupyter",
        "JUPYTER_RUNTIME_DIR": home + "/.jupyter",
        "JUPYTER_PLATFORM_DIRS": "1",
        "PYDEVD_DISABLE_FILE_VALIDATION": "1",
        "PYTHONDONTWRITEBYTECODE": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "ROBOTRAJ_GRADING": "1",
    }
    env.update(extra or {})
    return env


@dataclass
class BwrapLaunch:
    """One kernel's bubblewrap command line (see :func:`bwrap_command`)."""

    argv: list[str]
    pass_fds: tuple[int, ...]
    report: dict = field(default_factory=dict)


def _bwrap() -> str | None:
    return shutil.which("bwrap")


def bwrap_command(
    *,
    kernel_argv: list[str],
    channel_dir: str,
    submission_fd: int,
    submission_name: str,
    disk_bytes: int,
    env: dict[str, str],
    uid: int | None,
    extra_ro: Sequence[tuple[str, str]] = (),
    view: FileView | None = None,
) -> BwrapLaunch:
    """The bwrap argv that runs ``kernel_argv`` with exactly the allow-list of this module.

    ``submission_fd`` is read by bwrap into ``/sandbox/work/<submission_name>``
    (read-only); ``extra_ro`` are further (host file, path inside) pairs, such
    as matplotlib's font cache.
    """
    bwrap = _bwrap()
    if bwrap is None:
        raise SandboxUnavailableError("bubblewrap (bwrap) is not installed: " + INSTALL_HINT)
    view = view or file_view()
    argv = [
        bwrap,
        "--unshare-pid",
        "--unshare-net",
        "--unshare-ipc",
        "--unshare-uts",
        "--unshare-cgroup-try",
        "--hostname",
        "sandbox",
        "--die-with-parent",
        "--new-session",
        "--clearenv",
    ]
    if uid is None:
        argv += ["--unshare-user", "--disable-userns"]
        namespaces = ["user", "pid", "net", "ipc", "uts", "mount", "cgroup"]
    else:
        # Real root on the host: bwrap mounts with root's rights, then _sandbox.py drops to ``uid``.
        argv += ["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"]
        namespaces = ["pid", "net", "ipc", "uts", "mount", "cgroup"]
    # bwrap would create missing parents as 0700 root: a kernel that drops to its own uid could not pass them.
    for parent in _ancestors([*view.read_only, channel_dir]):
        argv += ["--perms", "0755", "--dir", parent]
    for path in view.read_only:
        argv += ["--ro-bind", path, path]
    for target, link in view.links:
        argv += ["--symlink", target, link]
    argv += ["--proc", "/proc", "--dev", "/dev"]
    argv += ["--size", str(int(disk_bytes)), "--perms", "0755", "--tmpfs", SANDBOX_ROOT]
    for sub in (WORK_DIR, HOME_DIR, TMP_DIR, HOME_DIR + "/.matplotlib", HOME_DIR + "/.ipython", HOME_DIR + "/.jupyter"):
        argv += ["--perms", "01777", "--dir", sub]
    for host, inside in extra_ro:
        argv += ["--ro-bind", host, inside]
    argv += ["--bind", channel_dir, channel_dir]
    argv += ["--perms", "0444", "--ro-bind-data", str(submission_fd), f"{WORK_DIR}/{submission_name}"]
    argv += ["--remount-ro", "/", "--chdir", WORK_DIR]
    for key, value in env.items():
        argv += ["--setenv", key, value]
    argv += list(kernel_argv)
    report = {
        "mode": "bubblewrap",
        "namespaces": namespaces,
        "kernel_uid": uid if uid is not None else "the grader's uid, inside a user namespace of its own",
        "filesystem": view.to_dict() | {"read_write": {SANDBOX_ROOT: int(disk_bytes)}, "channels": channel_dir},
        "network": "none: a network namespace of its own with only its loopback",
        "environment": sorted(env),
    }
    return BwrapLaunch(argv, (submission_fd,), report)


def _ancestors(paths: list[str]) -> list[str]:
    """Every proper ancestor folder of ``paths`` (but ``/``), parents first."""
    found: list[str] = []
    for path in paths:
        parent = os.path.dirname(path.rstrip("/"))
        chain = []
        while parent not in ("/", ""):
            chain.append(parent)
            parent = os.path.dirname(parent)
        for folder in reversed(chain):
            if folder not in found:
                found.append(folder)
    links = {link for link in _TOP_LEVEL_LINKS if os.path.islink(link)}
    return [f for f in found if not any(_is_within(f, link) for link in links)]


@functools.cache
def bwrap_version() -> str:
    bwrap = _bwrap()
    if bwrap is None:
        return ""
    try:
        return subprocess.run([bwrap, "--version"], capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


@functools.cache
def _probe(python: str, uid: int | None) -> str | None:
    """None when a trivial sandbox like a kernel's starts here; else why not."""
    if not sys.platform.startswith("linux"):
        return f"bubblewrap needs Linux namespaces; this is {sys.platform}"
    if _bwrap() is None:
        return "bubblewrap (bwrap) is not installed"
    with tempfile.TemporaryDirectory(prefix="robotraj-probe-") as channel:
        read, write = os.pipe()
        os.write(write, b"probe")
        os.close(write)
        try:
            launch = bwrap_command(
                kernel_argv=[
                    python,
                    "-c",
                    "import os, sys; sys.exit(0 if os.path.exists('/sandbox/work/probe') else 3)",
                ],
                channel_dir=channel,
                submission_fd=read,
                submission_name="probe",
                disk_bytes=1 << 20,
                env=kernel_environment(),
                uid=None if uid is None else uid,
            )
            done = subprocess.run(launch.argv, pass_fds=launch.pass_fds, capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as exc:
            return f"bubblewrap could not be started ({exc})"
        finally:
            os.close(read)
    if done.returncode != 0:
        return f"bubblewrap failed to create the sandbox (exit {done.returncode}): {done.stderr.strip()[:300]}"
    return None


def require(python: str = sys.executable) -> None:
    """Raise :class:`SandboxUnavailableError` unless kernels can be isolated here."""
    problem = _probe(python, kernel_uid())
    if problem is not None:
        raise SandboxUnavailableError(f"kernels cannot be isolated on this system: {problem}; {INSTALL_HINT}")
