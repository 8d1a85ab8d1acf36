"""Start a kernel process under resource limits and a filesystem sandbox.

This file runs as a script (``python _sandbox.py ARGS...``) between the
grader and the student's kernel: it reads its settings from the environment
variable ``ROBOTRAJ_SANDBOX`` (JSON), removes that variable, restricts the
process, and replaces itself with ``python -m ipykernel_launcher ARGS...``.
Everything it sets is inherited by the kernel and can't be lifted from inside:

* under bubblewrap started by a root grader (``drop_to_uid``): it drops to
  that unprivileged uid/gid (no supplementary groups, no capabilities left)
  before anything else;
* resource limits (``setrlimit``): address space, CPU seconds, file size,
  open files, no core dumps, and the process count where it is enforced
  (it is not for root);
* a seccomp filter that refuses to create processes (``fork``, ``vfork``,
  ``clone`` without ``CLONE_THREAD``) and namespaces (``unshare``,
  ``setns``), so a fork loop fails at once even for root; threads are still
  allowed;
* Landlock (Linux >= 5.13), when not under bubblewrap (``robotraj check``
  and ``grade --unsafe-sandbox``): the kernel may read the whole filesystem
  except the private paths (solutions, other submissions, grader output),
  may write only in its own directories, and may not signal or ptrace
  processes outside its sandbox (Landlock ABI 6 and later). Under
  bubblewrap the kernel's whole file system is already an allow-list.

Only the standard library is used here, and each layer that the running
system lacks is skipped; the layers actually applied are written to the
file named by ``report`` so the grader can record them.
"""

from __future__ import annotations

import ctypes
import json
import os
import platform
import struct
import sys

try:
    import resource
except ImportError:  # Windows: no resource limits, the kernel starts unrestricted
    resource = None  # type: ignore[assignment]  # the usual optional-import idiom: None where it is missing

ENV_VAR = "ROBOTRAJ_SANDBOX"

# --- Landlock -------------------------------------------------------------------------
_SYS_LANDLOCK_CREATE_RULESET = 444  # the same number on every architecture
_SYS_LANDLOCK_ADD_RULE = 445
_SYS_LANDLOCK_RESTRICT_SELF = 446
_LANDLOCK_CREATE_RULESET_VERSION = 1
_LANDLOCK_RULE_PATH_BENEATH = 1

_FS_EXECUTE = 1 << 0
_FS_WRITE_FILE = 1 << 1
_FS_READ_FILE = 1 << 2
_FS_READ_DIR = 1 << 3
_FS_TRUNCATE = 1 << 14  # ABI 3
_FS_REFER = 1 << 13  # ABI 2
_FILE_RIGHTS = _FS_EXECUTE | _FS_WRITE_FILE | _FS_READ_FILE | _FS_TRUNCATE
_READ_RIGHTS = _FS_EXECUTE | _FS_READ_FILE | _FS_READ_DIR
_SCOPE_ABSTRACT_UNIX_SOCKET = 1 << 0  # ABI 6
_SCOPE_SIGNAL = 1 << 1  # ABI 6

_PR_SET_NO_NEW_PRIVS = 38
_PR_SET_SECCOMP = 22
_SECCOMP_MODE_FILTER = 2

_LINUX = sys.platform.startswith("linux")
_libc: ctypes.CDLL = ctypes.CDLL(None, use_errno=True) if _LINUX else None  # type: ignore[assignment]  # None off Linux, where main() calls nothing that uses it
if _LINUX:
    _libc.syscall.restype = ctypes.c_long
    _libc.prctl.restype = ctypes.c_int


def _handled_fs_rights(abi: int) -> int:
    rights = (1 << 13) - 1  # ABI 1: execute .. make_sym
    if abi >= 2:
        rights |= _FS_REFER
    if abi >= 3:
        rights |= _FS_TRUNCATE
    # IOCTL_DEV (ABI 5) is left unhandled: Python's isatty() checks need ioctl.
    return rights


def _landlock_abi() -> int:
    abi = _libc.syscall(_SYS_LANDLOCK_CREATE_RULESET, None, ctypes.c_size_t(0), _LANDLOCK_CREATE_RULESET_VERSION)
    return max(int(abi), 0)


def _realpath(path: str) -> str:
    return os.path.realpath(path)


def _is_within(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip("/") + "/")


def readable_roots(private: list[str], import_dirs: list[str]) -> tuple[list[str], list[str]]:
    """Split ``/`` into the largest subtrees that contain no private path.

    Returns ``(roots, listable)``: ``roots`` get full read access; the
    directories on the way down to a private path get none, except those in
    ``import_dirs`` (entries of ``sys.path``), which may be listed so the
    import system keeps working; their files stay protected by the split.
    """
    private = sorted({_realpath(p) for p in private})
    imports = {_realpath(p) for p in import_dirs}
    roots: list[str] = []
    listable: list[str] = []

    def visit(directory: str) -> None:
        if directory in imports:
            listable.append(directory)
        try:
            names = sorted(os.listdir(directory))
        except OSError:
            return
        for name in names:
            child = os.path.join(directory, name)
            real = _realpath(child)
            if any(_is_within(real, p) for p in private):
                continue  # the private path itself, or a link into it
            if any(_is_within(p, real) for p in private):
                if real == child:  # an ancestor of a private path: split it further
                    visit(child)
                continue  # a link to an ancestor: granting it would grant the private path
            roots.append(child)

    visit("/")
    return roots, listable


def _add_rule(ruleset_fd: int, path: str, rights: int) -> bool:
    try:
        fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        if not os.path.isdir(path):
            rights &= _FILE_RIGHTS
        attr = struct.pack("=Qi", rights, fd)
        buf = ctypes.create_string_buffer(attr, len(attr))
        return _libc.syscall(_SYS_LANDLOCK_ADD_RULE, ruleset_fd, _LANDLOCK_RULE_PATH_BENEATH, buf, 0) == 0
    finally:
        os.close(fd)


def apply_landlock(private: list[str], writable: list[str], import_dirs: list[str]) -> dict:
    abi = _landlock_abi()
    if abi < 1:
        return {"landlock": False, "landlock_reason": "Landlock is not available on this system"}
    handled = _handled_fs_rights(abi)
    scoped = (_SCOPE_ABSTRACT_UNIX_SOCKET | _SCOPE_SIGNAL) if abi >= 6 else 0
    attr = struct.pack("=QQQ", handled, 0, scoped) if abi >= 6 else struct.pack("=Q", handled)
    buf = ctypes.create_string_buffer(attr, len(attr))
    ruleset_fd = _libc.syscall(_SYS_LANDLOCK_CREATE_RULESET, buf, ctypes.c_size_t(len(attr)), 0)
    if ruleset_fd < 0:
        return {
            "landlock": False,
            "landlock_reason": f"landlock_create_ruleset failed: {os.strerror(ctypes.get_errno())}",
        }
    try:
        roots, listable = readable_roots(private + writable, import_dirs)
        for root in roots:
            _add_rule(ruleset_fd, root, _READ_RIGHTS)
        for directory in listable:
            _add_rule(ruleset_fd, directory, _FS_READ_DIR)
        for directory in writable:
            _add_rule(ruleset_fd, directory, handled)
        _add_rule(ruleset_fd, "/dev/null", _FS_READ_FILE | _FS_WRITE_FILE | (_FS_TRUNCATE if abi >= 3 else 0))
        if _libc.syscall(_SYS_LANDLOCK_RESTRICT_SELF, ruleset_fd, 0) != 0:
            return {
                "landlock": False,
                "landlock_reason": f"landlock_restrict_self failed: {os.strerror(ctypes.get_errno())}",
            }
    finally:
        os.close(ruleset_fd)
    return {"landlock": True, "landlock_abi": abi, "signal_scope": bool(scoped)}


# --- seccomp: no new processes ---------------------------------------------------------
_AUDIT_ARCH = {"x86_64": 0xC000003E, "aarch64": 0xC00000B7}
# (clone, clone3, fork or None, vfork or None)
_PROCESS_SYSCALLS = {"x86_64": (56, 435, 57, 58), "aarch64": (220, 435, None, None)}
# (unshare, setns): new or other namespaces are refused too
_NAMESPACE_SYSCALLS = {"x86_64": (272, 308), "aarch64": (97, 268)}
_CLONE_THREAD = 0x00010000
_RET_ALLOW = 0x7FFF0000
_RET_ERRNO = 0x00050000
_EAGAIN, _ENOSYS, _EPERM = 11, 38, 1


def _bpf(code: int, jt: int, jf: int, k: int) -> bytes:
    return struct.pack("=HBBI", code, jt, jf, k)


def _no_fork_program(machine: str) -> list[bytes]:
    ld_abs, jeq, jge, jset, ret = 0x20, 0x15, 0x35, 0x45, 0x06
    clone, clone3, fork, vfork = _PROCESS_SYSCALLS[machine]
    deny = _RET_ERRNO | _EAGAIN
    prog = [
        _bpf(ld_abs, 0, 0, 4),  # arch
        _bpf(jeq, 1, 0, _AUDIT_ARCH[machine]),
        _bpf(ret, 0, 0, _RET_ERRNO | _EPERM),  # foreign syscall ABI (e.g. int 0x80): refuse
        _bpf(ld_abs, 0, 0, 0),  # syscall number
    ]
    if machine == "x86_64":
        prog += [_bpf(jge, 0, 1, 0x40000000), _bpf(ret, 0, 0, _RET_ERRNO | _EPERM)]  # x32 ABI
    for number in (fork, vfork, *_NAMESPACE_SYSCALLS[machine]):
        if number is not None:
            prog += [_bpf(jeq, 0, 1, number), _bpf(ret, 0, 0, deny)]
    # clone3 passes its flags in memory the filter cannot read: ENOSYS makes libc fall back to clone.
    prog += [_bpf(jeq, 0, 1, clone3), _bpf(ret, 0, 0, _RET_ERRNO | _ENOSYS)]
    prog += [
        _bpf(jeq, 0, 3, clone),
        _bpf(ld_abs, 0, 0, 16),  # low 32 bits of args[0]: the clone flags
        _bpf(jset, 1, 0, _CLONE_THREAD),
        _bpf(ret, 0, 0, deny),
        _bpf(ret, 0, 0, _RET_ALLOW),
    ]
    return prog


class _SockFprog(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]


def apply_no_fork() -> dict:
    machine = platform.machine()
    if machine not in _PROCESS_SYSCALLS:
        return {"no_fork": False, "no_fork_reason": f"no seccomp filter for {machine}"}
    program = b"".join(_no_fork_program(machine))
    buf = ctypes.create_string_buffer(program, len(program))
    fprog = _SockFprog(len(program) // 8, ctypes.cast(buf, ctypes.c_void_p))
    if _libc.prctl(_PR_SET_SECCOMP, _SECCOMP_MODE_FILTER, ctypes.byref(fprog), 0, 0) != 0:
        return {"no_fork": False, "no_fork_reason": f"seccomp failed: {os.strerror(ctypes.get_errno())}"}
    return {"no_fork": True}


# --- resource limits -------------------------------------------------------------------
def _count_user_tasks(uid: int) -> int:
    count = 0
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                if os.stat(f"/proc/{pid}").st_uid == uid:
                    count += len(os.listdir(f"/proc/{pid}/task"))
            except OSError:
                pass
    return count


def apply_rlimits(limits: dict) -> dict:
    applied: dict = {}
    if resource is None:
        return applied

    def limit(name: str, resource_id: int, value) -> None:
        if value is None:
            return
        value = int(value)
        try:
            _, hard = resource.getrlimit(resource_id)
            if hard != resource.RLIM_INFINITY:
                value = min(value, hard)
            resource.setrlimit(resource_id, (value, value))
            applied[name] = value
        except (ValueError, OSError):
            pass

    limit("address_space", resource.RLIMIT_AS, limits.get("memory_bytes"))
    limit("cpu_seconds", resource.RLIMIT_CPU, limits.get("cpu_seconds"))
    limit("file_size", resource.RLIMIT_FSIZE, limits.get("file_size_bytes"))
    limit("open_files", resource.RLIMIT_NOFILE, limits.get("open_files"))
    limit("core", resource.RLIMIT_CORE, 0)
    extra = limits.get("processes")
    if extra is not None and _LINUX and os.getuid() != 0:  # root ignores RLIMIT_NPROC; seccomp covers it
        # The limit counts every thread of this user, so it is set above what runs now.
        limit("processes", resource.RLIMIT_NPROC, _count_user_tasks(os.getuid()) + int(extra))
    return applied


def drop_privileges(uid: int) -> dict:
    """Become ``uid``/``uid`` with no supplementary groups (root loses every capability here)."""
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    if os.getuid() != uid or os.geteuid() != uid or os.getegid() != uid:
        raise SystemExit("robotraj sandbox: could not drop privileges")
    return {"uid": uid, "gid": uid}


def main(argv: list[str]) -> None:
    config = json.loads(os.environ.pop(ENV_VAR, "{}"))
    report: dict = {}
    if config.get("drop_to_uid") is not None:
        report.update(drop_privileges(int(config["drop_to_uid"])))
    report["rlimits"] = apply_rlimits(config.get("limits", {}))
    if _LINUX and _libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) == 0:
        if config.get("landlock", True):
            report.update(
                apply_landlock(config.get("private", []), config.get("writable", []), config.get("import_dirs", []))
            )
        if config.get("no_fork", True):
            report.update(apply_no_fork())
    if config.get("report"):
        with open(config["report"], "w") as f:
            json.dump(report, f)
    python = config.get("python") or sys.executable
    os.execv(python, [python, "-m", "ipykernel_launcher", *argv])


if __name__ == "__main__":
    main(sys.argv[1:])
