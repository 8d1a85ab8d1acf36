"""Run folders that do not outlive their grader.

A grading run keeps its kernels' folders (channels, kernel specs, logs) in
one ``robotraj-grading-*`` folder of the system's temporary directory.
Three things remove it:

* the run itself, when it ends normally (:meth:`RunFolder.close`);
* a reaper process started with the folder, in a session of its own: it
  waits for the end of a pipe that only the grader holds, so when the grader
  dies by any means, even SIGKILL, the reaper removes the folder;
* the next run's start (:func:`remove_stale`): a folder whose lock no live
  process holds is removed, in case the reaper was killed too.

Run as ``python rundir.py --reap FOLDER`` (this file, by path: it needs
nothing but the standard library) it is the reaper.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PREFIX = "robotraj-grading-"
_LOCK = ".lock"
#: Longest parent folder for run folders: a kernel's socket, PARENT/robotraj-grading-XXXXXXXX/cXXXXXX/s-N,
#: must stay under 108 bytes (longer parents fall back to /tmp).
MAX_PARENT_CHARS = 68

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; the reaper and close() still clean up
    _HAVE_FLOCK = False
else:
    _HAVE_FLOCK = True


def _locked_by_someone(folder: Path) -> bool:
    """Does a live process hold ``folder``'s lock? (False when it has none, or it is free.)"""
    if not _HAVE_FLOCK:
        return True  # cannot tell: leave it
    try:
        fd = os.open(folder / _LOCK, os.O_RDWR)
    except OSError:
        # No lock file: a folder being created right now, or one from before locks existed.
        try:
            return time.time() - folder.stat().st_mtime < 60
        except OSError:
            return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def remove_stale(parent: Path | None = None) -> list[Path]:
    """Remove run folders left by graders that died; returns what was removed."""
    parent = Path(parent or tempfile.gettempdir())
    removed = []
    for folder in parent.glob(PREFIX + "*"):
        if folder.is_dir() and not folder.is_symlink() and not _locked_by_someone(folder):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


class RunFolder:
    """A run folder, locked for its owner's lifetime and watched by a reaper."""

    def __init__(self, parent: Path | None = None):
        parent = Path(parent or tempfile.gettempdir())
        if len(str(parent)) > MAX_PARENT_CHARS and os.path.isdir("/tmp"):
            parent = Path("/tmp")
        remove_stale(parent)
        self.path = Path(tempfile.mkdtemp(prefix=PREFIX, dir=parent))
        self._lock_fd = None
        if _HAVE_FLOCK:
            self._lock_fd = os.open(self.path / _LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX)
        self._reaper = self._start_reaper()

    def _start_reaper(self):
        try:
            return subprocess.Popen(
                [sys.executable, os.path.abspath(__file__), "--reap", str(self.path)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
                close_fds=True,
            )
        except OSError:
            return None  # remove_stale at the next start still cleans up

    def close(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None
        if self._reaper is not None:
            try:
                self._reaper.stdin.close()  # the reaper finds the folder gone and exits
                self._reaper.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self._reaper.kill()
            self._reaper = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _reap(folder: str) -> None:
    """Wait until the grader's end of stdin closes, then remove ``folder``."""
    try:
        while sys.stdin.buffer.read(4096):
            pass
    except OSError:
        pass
    # Kernels die with their grader (bwrap --die-with-parent); give them a moment to let go of files.
    for _ in range(20):
        shutil.rmtree(folder, ignore_errors=True)
        if not os.path.exists(folder):
            return
        time.sleep(0.25)


if __name__ == "__main__" and sys.argv[1:2] == ["--reap"] and len(sys.argv) == 3:
    _reap(sys.argv[2])
