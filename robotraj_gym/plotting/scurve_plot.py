"""LSPB against a jerk-limited S-curve on the same move: position, velocity, acceleration and jerk.

Draws two given trajectories of one joint; nothing is planned here. LSPB's
acceleration jumps where a blend starts or ends, so its jerk is an impulse
there: those instants are marked with arrows on the jerk axis (the jerk of
the piecewise parabola is zero everywhere else), next to the S-curve's
bounded jerk.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..planning import Trajectory
from .trajectory_plot import UNIT_LABELS

__all__ = ["acceleration_jumps", "plot_lspb_vs_scurve"]

# An acceleration that changes by more than this (relative to its peak) across a breakpoint jumps.
_JUMP_RTOL = 1e-9


def acceleration_jumps(traj: Trajectory, joint: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Times and sizes of the acceleration jumps of ``joint``: where its jerk is infinite.

    Compares the acceleration at the end of every piece with that at the
    start of the next (and at the two ends of the move, where the
    trajectory is at rest outside). Returns ``(times, jumps)``.
    """
    breaks, coeffs = traj.breakpoints, traj.coefficients[:, :, joint]
    width = np.diff(breaks)
    derivative = np.arange(coeffs.shape[1])[2:]
    # acceleration at the start and end of every piece
    start = 2.0 * coeffs[:, 2] if coeffs.shape[1] > 2 else np.zeros(len(width))
    end = (coeffs[:, 2:] * derivative * (derivative - 1) * width[:, None] ** (derivative - 2)).sum(axis=1)
    before = np.concatenate([[0.0], end])
    after = np.concatenate([start, [0.0]])
    jumps = after - before
    scale = max(np.abs(np.concatenate([start, end])).max(initial=0.0), 1e-300)
    keep = np.abs(jumps) > _JUMP_RTOL * scale
    return breaks[keep], jumps[keep]


def plot_lspb_vs_scurve(
    lspb_traj: Trajectory,
    scurve_traj: Trajectory,
    *,
    joint: int = 0,
    jerk_limit: float | None = None,
    unit: str | None = "rad",
    title: str | None = None,
    dt: float = 0.001,
) -> Figure:
    """Four stacked axes (position, velocity, acceleration, jerk) of ``joint`` in both trajectories.

    ``jerk_limit`` draws the S-curve's bound as dashed lines on the jerk
    axis. LSPB's infinite jerk at its acceleration jumps is drawn as arrows
    to the edge of the jerk axis, labelled with the jump in acceleration.
    """
    pos_u, vel_u, acc_u = UNIT_LABELS.get(unit, UNIT_LABELS[None])
    jerk_u = f"{pos_u}/s³" if pos_u else "1/s³"
    fig = Figure(figsize=(7.5, 8.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    curves = ((lspb_traj, "LSPB", "C0"), (scurve_traj, "S-curve", "C3"))
    for traj, name, color in curves:
        t = np.linspace(0.0, traj.duration, max(int(traj.duration / dt), 2) + 1)
        for order, ax in enumerate(axes):
            values = traj.evaluate(t, order)[:, joint]
            ax.plot(t, values, color=color, lw=1.8, label=f"{name} ({traj.duration:.3g} s)")
    ax_j = axes[3]
    if jerk_limit is not None:
        for sign in (1.0, -1.0):
            ax_j.axhline(
                sign * jerk_limit, color="C3", ls="--", lw=0.8, label="S-curve jerk limit" if sign > 0 else None
            )
        ax_j.set_ylim(-1.6 * jerk_limit, 1.6 * jerk_limit)
    _mark_impulses(ax_j, lspb_traj, joint, acc_u)
    extra = [h for h in ax_j.get_lines() if not h.get_label().startswith(("LSPB (", "S-curve (", "_"))]
    if extra:
        ax_j.legend(handles=extra, loc="upper center", fontsize="x-small")
    for ax, label in zip(
        axes, (f"position ({pos_u})", f"velocity ({vel_u})", f"acceleration ({acc_u})", f"jerk ({jerk_u})"), strict=True
    ):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="lower right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig


def _mark_impulses(ax, traj: Trajectory, joint: int, acc_unit: str) -> None:
    """Arrows at LSPB's acceleration jumps, up for a rise and down for a fall: an unbounded jerk."""
    times, jumps = acceleration_jumps(traj, joint)
    low, high = ax.get_ylim()
    for k, (t, jump) in enumerate(zip(times.tolist(), jumps.tolist(), strict=True)):
        tip = 0.92 * (high if jump > 0 else low)
        ax.annotate(
            "",
            xy=(t, tip),
            xytext=(t, 0.0),
            arrowprops={"arrowstyle": "-|>", "color": "C0", "lw": 1.5},
        )
        ax.text(t, tip, f" Δa = {jump:+.3g} {acc_unit}", color="C0", fontsize="x-small", va="center")
        if k == 0:
            ax.plot([], [], color="C0", lw=1.5, label="LSPB: infinite jerk (acceleration jumps)")
