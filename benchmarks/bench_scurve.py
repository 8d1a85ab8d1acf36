"""Jerk-limited S-curves against Ruckig, side by side: plan one rest-to-rest move and sample it every 5 ms.

The same job on both sides: the same limits (velocity, acceleration, jerk
per joint), time synchronisation, and setpoints (position, velocity,
acceleration) on the 5 ms grid ending at the duration; Ruckig through its
Python API (calculate, then at_time per tick). Before timing, each case
checks that both give the same duration and the same positions.
Run:  python benchmarks/bench_scurve.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ruckig
from _timing import compare, markdown_table

from robotraj_gym.planning import scurve

DT = 0.005
TARGET = 2.0


def job(n: int):
    """A move of ``n`` joints in which every joint has its own distance and limits, so only the
    slowest runs at its minimum time and every other joint is re-planned to that duration."""
    k = np.arange(n)
    q0 = np.linspace(-1.0, 0.5, n)
    qf = np.linspace(0.8, -0.4, n) + k * 0.3
    v_max = 1.5 + 0.1 * k
    acc = 4.0 - 0.2 * k
    jerk = 30.0 + 5.0 * k
    return q0, qf, v_max, acc, jerk


def ruckig_sampled(q0, qf, v_max, acc, jerk):
    n = len(q0)
    inp = ruckig.InputParameter(n)
    inp.current_position = list(q0)
    inp.target_position = list(qf)
    inp.max_velocity = list(v_max)
    inp.max_acceleration = list(acc)
    inp.max_jerk = list(jerk)
    inp.synchronization = ruckig.Synchronization.Time
    otg = ruckig.Ruckig(n)
    traj = ruckig.Trajectory(n)
    otg.calculate(inp, traj)
    steps = int(traj.duration / DT + 1e-9)
    times = [k * DT for k in range(steps + 1)]
    if traj.duration - times[-1] > 1e-9:
        times.append(traj.duration)
    return traj.duration, times, [traj.at_time(t) for t in times]


def case(n: int):
    q0, qf, v_max, acc, jerk = job(n)

    def ours():
        return scurve(q0, qf, v_max=v_max, acc=acc, jerk=jerk).sample(DT)

    def peer():
        return ruckig_sampled(q0, qf, v_max, acc, jerk)

    duration, times, states = peer()
    s = ours()
    assert abs(s.t[-1] - duration) < 1e-6, (s.t[-1], duration)
    assert len(s.t) == len(times)
    np.testing.assert_allclose(s.q, [state[0] for state in states], atol=1e-9)
    np.testing.assert_allclose(s.qd, [state[1] for state in states], atol=1e-9)
    return compare(
        f"S-curve {n} joint{'s' if n > 1 else ''}, {duration:.3g} s ({len(times)} samples)",
        ours,
        "Ruckig calculate + at_time",
        peer,
        TARGET,
    )


def main() -> int:
    rows = [case(n) for n in (1, 3, 7)]
    print(markdown_table(rows))
    return 0 if all(row.ok for row in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
