"""Side-by-side timing for the benchmark scripts.

The machine is shared and noisy, so every contender is timed in interleaved
rounds (ours, peer, ours, peer, ...) and the table reports medians and the
ratio of medians; a burst of load then hits both sides instead of one. The
clock is the process's CPU time (all its threads), not the wall clock: time
spent descheduled while other jobs run is nobody's work, and on a loaded
machine it dominated the wall-clock figures.
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Row:
    case: str
    ours: float  # median seconds per call
    peer_name: str
    peer: float
    target: float  # required ratio peer / ours

    @property
    def ratio(self) -> float:
        return self.peer / self.ours

    @property
    def ok(self) -> bool:
        return self.ratio >= self.target


def per_call(fn: Callable[[], object], number: int) -> float:
    # Like timeit: no garbage collection inside the timed loop, for either side.
    enabled = gc.isenabled()
    gc.disable()
    try:
        start = time.process_time()
        for _ in range(number):
            fn()
        return (time.process_time() - start) / number
    finally:
        if enabled:
            gc.enable()


def calls_for(fn: Callable[[], object], budget: float = 0.02) -> int:
    """How many calls fill about ``budget`` seconds (at least 1)."""
    fn()
    once = per_call(fn, 3)
    return max(1, int(budget / max(once, 1e-9)))


def compare(case: str, ours: Callable, peer_name: str, peer: Callable, target: float, rounds: int = 15) -> Row:
    n_ours, n_peer = calls_for(ours), calls_for(peer)
    ours_t, peer_t = [], []
    for _ in range(rounds):
        ours_t.append(per_call(ours, n_ours))
        peer_t.append(per_call(peer, n_peer))
    return Row(case, statistics.median(ours_t), peer_name, statistics.median(peer_t), target)


def _us(seconds: float) -> str:
    return f"{seconds * 1e6:,.1f}"


def markdown_table(rows: list[Row]) -> str:
    lines = [
        "| case | robotraj-gym (us) | peer | peer (us) | speed-up | target | met |",
        "|---|---:|---|---:|---:|---:|:-:|",
    ]
    for r in rows:
        lines.append(
            f"| {r.case} | {_us(r.ours)} | {r.peer_name} | {_us(r.peer)} | {r.ratio:.{2 if r.ratio < 10 else 1}f}x | "
            f">= {r.target:g}x | {'yes' if r.ok else 'NO'} |"
        )
    return "\n".join(lines)
