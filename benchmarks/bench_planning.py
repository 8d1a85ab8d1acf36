"""Planning speed against roboticstoolbox-python and Ruckig, side by side.

Each case plans one move for 7 joints and samples it at the 5 ms servo period,
the same work on both sides (outputs are checked to agree before timing; the
via-point cases, whose peers blend differently, check what the schemes share).

Every row says its case. "general" is the chapter's general form: every joint
blends (or has its pieces) for its own time, as in Example 7.1, so each joint
is evaluated on its own breakpoints. "equal blends" is the special case where
every joint blends for the same time (3 pieces shared by all joints), e.g.
rtb's default cruise velocity 1.5 D / tf; those rows come last.
Run:  python benchmarks/bench_planning.py
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import compare, markdown_table

warnings.filterwarnings("ignore")
import roboticstoolbox as rtb  # noqa: E402
import ruckig  # noqa: E402

from robotraj_gym.planning import lspb, lspb_via, quintic  # noqa: E402

DT = 0.005
N_JOINTS = 7
Q0 = np.linspace(-1.0, 0.5, N_JOINTS)
QF = np.linspace(0.8, -0.4, N_JOINTS) + np.arange(N_JOINTS) * 0.3
A_MAX = np.full(N_JOINTS, 4.0)
V_MAX = np.full(N_JOINTS, 1.5)


def grid(tf: float) -> np.ndarray:
    return np.linspace(0.0, tf, round(tf / DT) + 1)


def lspb_vs_rtb(tf: float):
    """Equal blends: rtb's default cruise velocity 1.5 |D| / tf gives every joint tb = tf / 3."""
    speed = 1.5 * np.abs(QF - Q0) / tf

    def ours():
        return lspb(Q0, QF, tf=tf, v_max=speed).sample(DT)

    def peer():
        return rtb.mtraj(rtb.trapezoidal, Q0, QF, np.linspace(0.0, tf, round(tf / DT) + 1))

    assert np.allclose(ours().q, peer().q, atol=1e-9)
    return compare(
        f"equal blends: LSPB tf+v_max 7 joints, {tf:g} s ({len(grid(tf))} samples)",
        ours,
        "rtb mtraj(trapezoidal)",
        peer,
        40,
    )


def lspb_tf_acc_vs_rtb(tf: float):
    """General: eq. 7.6 with tf and one acc for all joints (Example 7.1), so every joint blends for its own time.

    rtb's trapezoidal takes a cruise velocity, not an acceleration: it gets
    each joint's cruise velocity acc * tb, which is the same move.
    """
    plan = lspb(Q0, QF, tf=tf, acc=A_MAX)
    cruise = np.abs(plan.v_max)
    assert len(np.unique(plan.tb)) == N_JOINTS
    times = grid(tf)

    def ours():
        return lspb(Q0, QF, tf=tf, acc=A_MAX).sample(DT)

    def peer():
        speeds = iter(cruise)  # mtraj plans joint by joint, in order
        return rtb.mtraj(lambda q0, qf, t: rtb.trapezoidal(q0, qf, t, V=next(speeds)), Q0, QF, times)

    a, b = ours(), peer()
    assert np.allclose(a.q, b.q, atol=1e-9) and np.allclose(a.qd, b.qd, atol=1e-9)
    return compare(
        f"general: LSPB tf+acc 7 joints, 7 blend times, {tf:g} s ({len(times)} samples)",
        ours,
        "rtb mtraj(trapezoidal), same move",
        peer,
        40,
    )


# Three different 7-joint quintic moves: (q0, qf, tf, qd0, qd1).
QUINTIC_MOVES = (
    (Q0, QF, 1.5, None, None),
    (np.linspace(0.3, -1.2, N_JOINTS), np.cos(np.arange(N_JOINTS)), 2.0, np.linspace(-0.2, 0.2, N_JOINTS), None),
    (np.sin(np.arange(N_JOINTS)), -0.5 * np.sin(np.arange(N_JOINTS)), 10.0, None, np.full(N_JOINTS, 0.05)),
)


def quintic_vs_rtb(index: int):
    """General (a quintic has one piece for all joints): three different moves, rest or moving at the ends."""
    q0, qf, tf, v0, vf = QUINTIC_MOVES[index]
    v0_, vf_ = (np.zeros(N_JOINTS) if v is None else v for v in (v0, vf))
    times = grid(tf)

    def ours():
        return quintic(q0, qf, tf, v0=v0_, vf=vf_).sample(DT)

    def peer():
        return rtb.jtraj(q0, qf, times, qd0=v0_, qd1=vf_)

    a, b = ours(), peer()
    assert np.allclose(a.q, b.q, atol=1e-9) and np.allclose(a.qdd, b.qdd, atol=1e-7)
    ends = "rest to rest" if v0 is None and vf is None else "moving at an end"
    return compare(
        f"general: quintic 7 joints, move {index + 1} ({ends}), {tf:g} s ({len(times)} samples)",
        ours,
        "rtb jtraj",
        peer,
        1.5,
    )


def ruckig_sampled(q0, qf, v_max, a_max):
    inp = ruckig.InputParameter(N_JOINTS)
    inp.current_position = list(q0)
    inp.target_position = list(qf)
    inp.max_velocity = list(v_max)
    inp.max_acceleration = list(a_max)
    inp.max_jerk = [float("inf")] * N_JOINTS
    otg = ruckig.Ruckig(N_JOINTS)
    traj = ruckig.Trajectory(N_JOINTS)
    otg.calculate(inp, traj)
    steps = int(traj.duration / DT + 1e-9)
    times = [k * DT for k in range(steps + 1)] + [traj.duration]
    return traj.duration, [traj.at_time(t) for t in times]


def same_move_limits(tf: float):
    """Velocity and acceleration limits under which the rtb rows' move is time-optimal:
    cruise 1.5 |D| / tf with blends of tf / 3 on every joint."""
    speed = 1.5 * np.abs(QF - Q0) / tf
    return speed, speed / (tf / 3.0)


def lspb_vs_ruckig(tf: float):
    v_max, a_max = same_move_limits(tf)

    def ours():
        return lspb(Q0, QF, acc=a_max, v_max=v_max).sample(DT)

    def peer():
        return ruckig_sampled(Q0, QF, v_max, a_max)

    duration, states = peer()
    s = ours()
    assert abs(s.t[-1] - duration) < 1e-6
    assert np.allclose(s.q[100], states[100][0], atol=1e-6)  # the same profile, not just the duration
    return compare(
        f"equal blends: min-time LSPB 7 joints, {duration:.3g} s", ours, "Ruckig calculate + at_time", peer, 2
    )


def lspb_vs_ruckig_distinct_blends(scale: float):
    """General: a move where every joint blends for its own time (7 blend times)."""
    q0, qf = Q0 * scale, QF * scale

    def ours():
        return lspb(q0, qf, acc=A_MAX, v_max=V_MAX).sample(DT)

    def peer():
        return ruckig_sampled(q0, qf, V_MAX, A_MAX)

    duration, _ = peer()
    assert abs(ours().t[-1] - duration) < 1e-6
    return compare(
        f"general: min-time LSPB 7 joints, 7 blend times, {duration:.3g} s", ours, "Ruckig calculate + at_time", peer, 2
    )


# Five points (start, three via points, goal) for the via-point cases: a path
# that bends differently for every joint, so each joint blends for its own time.
VIA = (
    Q0 + np.outer([0.0, 0.25, 0.5, 0.75, 1.0], QF - Q0) + 0.4 * np.outer([0, 1, -1, 1, 0], np.cos(np.arange(N_JOINTS)))
)
VIA_DURATIONS = np.array([1.0, 0.8, 0.8, 1.0])
VIA_ACC = 12.0


def via_vs_rtb(scale: float):
    """Craig's LSPB through via points against rtb mstraj with the same segment times.

    The blends differ: rtb joins its linear segments with quintic blends of one
    fixed duration tacc (the same for every joint), where Craig's blends are
    parabolas lasting |v_out - v_in| / |a| per joint; rtb's first and last
    segments also move at dq/tseg. Both arrive at the via times and share the
    interior linear segments, which is what is checked. tacc is set to the
    median of our blend durations, so both spend comparable time blending.
    """
    durations = VIA_DURATIONS * scale
    acc = VIA_ACC / scale**2  # the same shape of motion, slower
    plan = lspb_via(VIA, durations=durations, acc=acc)
    tacc = float(np.median(plan.tb))

    def ours():
        return lspb_via(VIA, durations=durations, acc=acc).sample(DT)

    def peer():
        return rtb.mstraj(VIA, dt=DT, tacc=tacc, tsegment=durations)

    a, b = ours(), peer()
    # rtb rounds its blend times up to whole ticks, so its arrivals drift by a tick or so per point
    assert np.allclose(b.arrive, plan.via_times[1:], atol=len(VIA) * DT) and abs(len(a.t) - len(b.t)) <= len(VIA)
    inside = (b.t > plan.via_times[2] + tacc) & (b.t < plan.via_times[3] - tacc)  # interior segment 2
    assert np.allclose(b.qd[inside], plan.v[2], atol=1e-9)
    return compare(
        f"general: LSPB via 5 points x 7 joints, every joint its own blends, {plan.duration:g} s ({len(a.t)} samples)",
        ours,
        "rtb mstraj",
        peer,
        40,
    )


def ruckig_through(points, velocities, v_max, a_max):
    """Ruckig point-to-point from each point to the next, arriving with the given velocity.

    Ruckig's open-source version has no intermediate waypoints, so a move
    through via points is one calculate per segment, sampled on one 5 ms grid.
    """
    inp = ruckig.InputParameter(N_JOINTS)
    inp.max_velocity = list(v_max)
    inp.max_acceleration = list(a_max)
    inp.max_jerk = [float("inf")] * N_JOINTS
    otg = ruckig.Ruckig(N_JOINTS)
    traj = ruckig.Trajectory(N_JOINTS)
    out, start, step = [], 0.0, 0
    for k in range(len(points) - 1):
        inp.current_position, inp.current_velocity = list(points[k]), list(velocities[k])
        inp.target_position, inp.target_velocity = list(points[k + 1]), list(velocities[k + 1])
        otg.calculate(inp, traj)
        end = start + traj.duration
        while step * DT <= end + 1e-9:
            out.append(traj.at_time(step * DT - start))
            step += 1
        start = end
    if out and step * DT - DT < start - 1e-9:
        out.append(traj.at_time(traj.duration))
    return start, out


def via_vs_ruckig(scale: float):
    """Time-scaled LSPB through via points (v_max, acc) against Ruckig through the same points.

    Ruckig gets the same limits, jerk unlimited, and passes every point with
    the velocity our trajectory has at its via times (so neither stops there);
    it passes through them exactly, where Craig's blends cut the corners.
    """
    points = VIA * scale
    plan = lspb_via(points, v_max=V_MAX, acc=A_MAX)
    velocities = plan.velocity(plan.via_times)

    def ours():
        return lspb_via(points, v_max=V_MAX, acc=A_MAX).sample(DT)

    def peer():
        return ruckig_through(points, velocities, V_MAX, A_MAX)

    duration, samples = peer()
    assert np.allclose(samples[-1][0], points[-1], atol=1e-9)
    assert 0.5 < duration / plan.duration < 2.0  # a comparable move
    a = ours()
    return compare(
        f"general: LSPB via 5 points x 7 joints, v_max/acc, {plan.duration:.3g} s ({len(a.t)} samples; "
        f"Ruckig {duration:.3g} s, "
        f"{len(samples)})",
        ours,
        "Ruckig calculate + at_time per segment",
        peer,
        2,
    )


def main() -> int:
    rows = [
        # the chapter's general case: every joint its own blend (or piece) times
        lspb_tf_acc_vs_rtb(1.5),
        lspb_tf_acc_vs_rtb(10.0),
        quintic_vs_rtb(0),
        quintic_vs_rtb(1),
        quintic_vs_rtb(2),
        lspb_vs_ruckig_distinct_blends(1.0),
        lspb_vs_ruckig_distinct_blends(6.0),
        via_vs_rtb(1.0),
        via_vs_rtb(4.0),
        via_vs_ruckig(1.0),
        via_vs_ruckig(4.0),
        # the special case: every joint blends for the same time
        lspb_vs_rtb(1.5),
        lspb_vs_rtb(10.0),
        lspb_vs_ruckig(1.5),
        lspb_vs_ruckig(10.0),
    ]
    print(markdown_table(rows))
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
