"""Grading speed under bubblewrap: one 5-question submission, 10 with --jobs 1 and 2, the sandbox's start.

Targets (issue I): one submission in at most 10 s including sandbox and
kernel start; ``--jobs 2`` over 10 submissions at least 1.6x faster than
``--jobs 1``. Each grading case is a whole ``grade()`` call (bubblewrap
probe, worker start, sandboxed kernel start, the notebook's cells, every
test, the JSON and HTML reports), timed as wall-clock seconds; the best of
``--rounds`` is shown. The sandbox's own start is reported apart: a kernel
started and answering under bubblewrap against the same kernel in the local
sandbox (``--unsafe-sandbox``), and bwrap running a bare ``python -c pass``
against the same command without it (medians).
Uses the sample assignment in ``tests/fixtures/grading``.
Run:  python benchmarks/bench_grading.py [--rounds N]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from robotraj_gym.grading import Limits, grade, isolation
from robotraj_gym.grading.kernel import SandboxKernel

FIXTURES = Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "grading"
SOLUTION = FIXTURES / "solutions" / "lspb_basics.ipynb"
# A class of ten: complete, partly done and untouched notebooks.
CLASS = ["correct"] * 4 + ["partial"] * 3 + ["blank"] * 3


def _class_folder(root: Path) -> Path:
    folder = root / "submissions"
    folder.mkdir()
    for i, name in enumerate(CLASS):
        shutil.copyfile(FIXTURES / "submissions" / f"{name}.ipynb", folder / f"student{i:02d}_{name}.ipynb")
    return folder


def _time_grade(submissions, jobs: int, root: Path, unsafe: bool = False) -> float:
    out = Path(tempfile.mkdtemp(dir=root))
    start = time.perf_counter()
    run = grade(submissions, SOLUTION, out, jobs=jobs, limits=Limits(), progress=False, unsafe_sandbox=unsafe)
    seconds = time.perf_counter() - start
    if run.grader_errors:
        raise SystemExit(f"grader errors: {run.grader_errors}")
    return seconds


def _kernel_start(mode: str, root: Path) -> float:
    """Seconds until a fresh kernel answers kernel_info (agent installed), then it is closed."""

    async def run() -> float:
        kernel = SandboxKernel(root, FIXTURES / "submissions" / "correct.ipynb", Limits(isolation=mode), [])
        start = time.perf_counter()
        await kernel.start()
        seconds = time.perf_counter() - start
        await kernel.close()
        return seconds

    return asyncio.run(run())


def _bare_bwrap(wrapped: bool, root: Path) -> float:
    """Seconds for ``python -c pass``, inside the kernel's bwrap command line or not."""
    argv = [sys.executable, "-c", "pass"]
    fds: tuple = ()
    read = None
    if wrapped:
        read, write = os.pipe()
        os.close(write)
        launch = isolation.bwrap_command(
            kernel_argv=argv,
            channel_dir=str(root),
            submission_fd=read,
            submission_name="x.ipynb",
            disk_bytes=1 << 20,
            env=isolation.kernel_environment(),
            uid=None,
        )
        argv, fds = launch.argv, launch.pass_fds
    start = time.perf_counter()
    subprocess.run(argv, pass_fds=fds, check=True)
    seconds = time.perf_counter() - start
    if read is not None:
        os.close(read)
    return seconds


def _sandbox_rows(rounds: int, root: Path) -> list[tuple]:
    kernels = {"bubblewrap": [], "local": []}
    bare = {True: [], False: []}
    for _ in range(max(rounds, 5)):
        for mode in kernels:
            kernels[mode].append(_kernel_start(mode, root))
        for wrapped in bare:
            bare[wrapped].append(_bare_bwrap(wrapped, root))
    kb, kl = statistics.median(kernels["bubblewrap"]), statistics.median(kernels["local"])
    bb, bl = statistics.median(bare[True]), statistics.median(bare[False])
    return [
        ("kernel start + agent, bubblewrap (median)", f"{kb:.2f} s", "", None),
        ("kernel start + agent, local sandbox (median)", f"{kl:.2f} s", "", None),
        ("sandbox start cost (difference)", f"{kb - kl:+.2f} s", "", None),
        ("`python -c pass` in bwrap / without (medians)", f"{bb * 1000:.0f} / {bl * 1000:.0f} ms", "", None),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="repetitions; the best is reported (default 3)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        folder = _class_folder(root)
        one = [FIXTURES / "submissions" / "correct.ipynb"]
        single, unsafe, serial, parallel = [], [], [], []
        for _ in range(args.rounds):
            single.append(_time_grade(one, 1, root))
            unsafe.append(_time_grade(one, 1, root, unsafe=True))
            serial.append(_time_grade([folder], 1, root))
            parallel.append(_time_grade([folder], 2, root))
        sandbox = _sandbox_rows(args.rounds, root)
    s1, u1, j1, j2 = min(single), min(unsafe), min(serial), min(parallel)
    speedup = j1 / j2
    rows = [
        ("one 5-question submission, --jobs 1", f"{s1:.1f} s", "<= 10 s", s1 <= 10),
        ("the same with --unsafe-sandbox (no bubblewrap)", f"{u1:.1f} s", "", None),
        ("10 submissions, --jobs 1", f"{j1:.1f} s", "", None),
        ("10 submissions, --jobs 2", f"{j2:.1f} s", "", None),
        ("speed-up of --jobs 2", f"{speedup:.2f}x", ">= 1.6x", speedup >= 1.6),
        *sandbox,
    ]
    print("| case | time | target | met |")
    print("|---|---:|---:|:-:|")
    for case, value, target, ok in rows:
        met = "" if ok is None else ("yes" if ok else "NO")
        print(f"| {case} | {value} | {target} | {met} |")
    return 0 if s1 <= 10 and speedup >= 1.6 else 1


if __name__ == "__main__":
    sys.exit(main())
