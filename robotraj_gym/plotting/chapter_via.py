"""The chapter's via-point figures: 7.5 (two cubic segments) and 7.11 (a four-segment LSPB).

The helpers that mark via points, the acceleration jumps of cubic segments
and the straight lines of an LSPB are public, so notebooks can draw the same
marks on their own plans.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..chapter import FIG_7_5, FIG_7_11
from ..planning import Trajectory, cubic_via, lspb_via
from .trajectory_plot import shade_blends

__all__ = ["draw_straight_segments", "fig_7_5", "fig_7_11", "mark_acceleration_jumps", "mark_via_points"]

# Just either side of a junction, to read an acceleration from each piece.
_SIDE = 1e-9


def mark_via_points(ax, times, values, labels: Sequence[str] | None = None, color="C3") -> None:
    """Dots at the (time, position) of the points, with their names next to them."""
    ax.plot(times, values, "o", color=color, ms=6, zorder=5)
    for t, q, name in zip(times, values, labels or [], strict=False):
        ax.annotate(
            name, (t, q), textcoords="offset points", xytext=(0, 8), ha="center", color=color, fontweight="bold"
        )


def mark_acceleration_jumps(ax, traj: Trajectory, times, joint: int = 0, color="C3") -> list[tuple[float, float]]:
    """Draw the jump of the acceleration at each of ``times``; returns (before, after) pairs."""
    jumps = []
    for t in times:
        before, after = traj.acceleration([t - _SIDE, t + _SIDE])[:, joint]
        ax.annotate(
            "", xy=(t, after), xytext=(t, before), arrowprops={"arrowstyle": "->", "color": color, "lw": 2}, zorder=5
        )
        ax.plot([t, t], [before, after], "o", color=color, ms=4)
        ax.annotate(
            f"jump at t = {t:g} s\n{before:.2f} → {after:.2f}",
            (t, 0.5 * (before + after)),
            textcoords="offset points",
            xytext=(8, 0),
            va="center",
            color=color,
        )
        jumps.append((float(before), float(after)))
    return jumps


def draw_straight_segments(ax, times, values, **style) -> None:
    """The straight lines between consecutive points (what LSPB follows between its blends)."""
    ax.plot(times, values, **{"color": "0.45", "lw": 1, "ls": "--", "label": "straight lines between points", **style})


def fig_7_5() -> Figure:
    points, times = FIG_7_5["points"], FIG_7_5["times"]
    traj = cubic_via(points, times)
    s = traj.sample()
    fig = Figure(figsize=(7.0, 7.0), layout="constrained")
    ax_q, ax_v, ax_a = fig.subplots(3, 1, sharex=True)
    ax_q.plot(s.t, s.q[:, 0], color="C0", lw=2, label="θ(t)")
    mark_via_points(ax_q, times, points, ["start", "via", "goal"])
    ax_v.plot(s.t, s.qd[:, 0], color="C0", lw=2)
    v_via = float(traj.via_velocities[1, 0])
    ax_v.plot([times[1]], [v_via], "o", color="C3")
    ax_v.annotate(
        f"via velocity {v_via:g} deg/s\n(mean of the two slopes)",
        (times[1], v_via),
        textcoords="offset points",
        xytext=(8, -28),
        color="C3",
    )
    ax_a.plot(s.t, s.qdd[:, 0], color="C0", lw=2)
    mark_acceleration_jumps(ax_a, traj, [times[1]])
    ax_a.axhline(0.0, color="0.3", lw=0.6)
    for ax in (ax_q, ax_v, ax_a):
        ax.axvline(times[1], color="0.5", ls=":", lw=1)
        ax.grid(True, alpha=0.3)
    ax_q.set_ylabel("θ (deg)")
    ax_v.set_ylabel("θ̇ (deg/s)")
    ax_a.set_ylabel("θ̈ (deg/s²)")
    ax_a.set_xlabel("time (s)")
    ax_a.set_xticks(sorted({*range(int(times[-1]) + 1), times[1]}))
    ax_q.margins(y=0.15)
    fig.suptitle(
        f"Fig. 7.5: two cubic segments for one joint, {points[0]:g}° → {points[1]:g}° → {points[2]:g}°\n"
        f"the first ends at t = {times[1]:g} s, where the acceleration jumps"
    )
    return fig


def fig_7_11() -> Figure:
    points, durations, acc = FIG_7_11["points"], FIG_7_11["durations"], FIG_7_11["acc"]
    traj = lspb_via(points, durations=durations, acc=acc)
    s = traj.sample()
    T = traj.via_times
    fig = Figure(figsize=(7.5, 6.2), layout="constrained")
    ax_q, ax_v = fig.subplots(2, 1, sharex=True, height_ratios=[2.2, 1])
    draw_straight_segments(ax_q, T, points)
    ax_q.plot(s.t, s.q[:, 0], color="C0", lw=3, label="LSPB trajectory")
    shade_blends(ax_q, traj, [0], ["C1"])
    mark_via_points(ax_q, T, points, list(FIG_7_11["labels"]))
    worst = 1 + int(np.argmax(np.abs(traj.position(T[1:-1])[:, 0] - np.asarray(points[1:-1]))))
    ax_q.annotate(
        f"misses via point {FIG_7_11['labels'][worst]} by {traj.via_error:.2f}°\n(= |a| t_b² / 8)",
        (T[worst], float(traj.position(T[worst])[0])),
        textcoords="offset points",
        xytext=(-24, 6 if points[worst] > points[worst - 1] else -12),
        ha="right",
        arrowprops={"arrowstyle": "->", "color": "0.3"},
        fontsize="small",
    )
    ax_v.plot(s.t, s.qd[:, 0], color="C0", lw=2)
    shade_blends(ax_v, traj, [0], ["C1"])
    for k, v in enumerate(traj.v[:, 0]):
        mid = 0.5 * (traj.blend_intervals[k, 1, 0] + traj.blend_intervals[k + 1, 0, 0])
        below = -12 if v >= 0 else 5
        ax_v.annotate(
            f"{v:.1f}", (mid, v), textcoords="offset points", xytext=(0, below), ha="center", fontsize="small"
        )
    for k, tb in enumerate(traj.tb[:, 0]):
        start = traj.blend_intervals[k, 0, 0]
        where = ax_v.get_xaxis_transform()  # x in seconds, y as a fraction of the axes
        ax_v.text(start + tb / 2, 0.04, f"t_b={tb:.2f}", transform=where, ha="center", fontsize="x-small", color="C1")
    ax_v.axhline(0.0, color="0.3", lw=0.6)
    ax_v.margins(y=0.3)
    for ax in (ax_q, ax_v):
        for t in T:
            ax.axvline(t, color="0.6", ls=":", lw=0.8)
        ax.grid(True, alpha=0.3)
    ax_q.margins(y=0.12)
    ax_q.legend(loc="lower right", fontsize="small")
    ax_q.set_ylabel("θ (deg)")
    ax_v.set_ylabel("θ̇ (deg/s)")
    ax_v.set_xlabel("time (s)")
    ax_v.set_xticks(T, [f"{t:g}\n{name}" for t, name in zip(T, FIG_7_11["labels"], strict=False)])
    fig.suptitle(
        f"Fig. 7.11: a four-segment LSPB through via points B, C, D (|acc| = {acc:g} deg/s²)\n"
        "blends (shaded) centred on the via points: the path passes near, not through, them"
    )
    return fig
