"""Figures drawn from simulator runs: tracking plots and the chapter's Fig. 7.10.

Both draw from data they are given: :class:`~robotraj_gym.sim.ExecutionLog`
objects (plain arrays) and, for Fig. 7.10, the runs that
:func:`robotraj_gym.apps.sim_demo.figure_7_10_runs` executes. Nothing here
runs the simulator.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from .trajectory_plot import joint_colors

__all__ = ["plot_fig_7_10", "plot_tracking"]


def plot_tracking(log, *, title: str | None = None) -> Figure:
    """Desired against measured joints of a run: angles, tracking error, velocities (degrees)."""
    deg = np.degrees
    fig = Figure(figsize=(7.5, 7.0), layout="constrained")
    ax_q, ax_e, ax_v = fig.subplots(3, 1, sharex=True, height_ratios=[2, 1.2, 1.2])
    colors = joint_colors(log.n_joints)
    for j, (name, color) in enumerate(zip(log.joint_names, colors, strict=False)):
        ax_q.plot(log.t, deg(log.q_des[:, j]), color=color, ls="--", lw=1.5, label=f"{name} desired")
        ax_q.plot(log.t, deg(log.q[:, j]), color=color, lw=2.5, alpha=0.45, label=f"{name} measured")
        rms = deg(log.rms_error[j])
        label = f"{name}: RMS {rms:.4f}°, max {deg(log.max_error[j]):.4f}°"
        ax_e.plot(log.t, deg(log.error[:, j]), color=color, label=label)
        ax_v.plot(log.t, deg(log.qd_des[:, j]), color=color, ls="--", lw=1.5)
        ax_v.plot(log.t, deg(log.qd[:, j]), color=color, lw=2.5, alpha=0.45)
    ax_q.set_ylabel("joint angle (deg)")
    ax_e.set_ylabel("error q_des − q (deg)")
    ax_v.set_ylabel("velocity (deg/s)")
    ax_v.set_xlabel("time (s)")
    for ax in (ax_q, ax_e, ax_v):
        ax.grid(True, alpha=0.3)
    ax_q.legend(loc="best", fontsize="small", ncol=2)
    ax_e.legend(loc="best", fontsize="small")
    ax_q.set_title(
        title or f"{log.robot}: desired (dashed) vs measured (solid), servo period {log.servo_dt * 1e3:g} ms"
    )
    return fig


def _arm_points(q: np.ndarray, lengths) -> np.ndarray:
    """Base, elbow and tool of the planar 2R in the x-y plane: ``(N, 3, 2)``."""
    l1, l2 = lengths
    elbow = l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=-1)
    tool = elbow + l2 * np.stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1])], axis=-1)
    return np.stack([np.zeros_like(elbow), elbow, tool], axis=1)


def _draw_run(ax, log, lengths, color: str, label: str, instants) -> None:
    points = _arm_points(log.q, lengths)
    ax.plot(points[:, 2, 0], points[:, 2, 1], color=color, lw=1.8, label=f"{label}: tool path (measured)")
    ticks = np.searchsorted(log.t, instants)
    for n, k in enumerate(ticks):
        alpha = 0.25 + 0.75 * n / max(len(ticks) - 1, 1)
        ax.plot(points[k, :, 0], points[k, :, 1], "-o", color=color, lw=3, ms=4, alpha=alpha, solid_capstyle="round")


def _workspace_panel(ax, runs) -> None:
    instants = np.linspace(0.0, runs.via.duration, 6)
    ax.add_patch(Circle(tuple(runs.obstacle_center), runs.obstacle_radius, color="0.35", alpha=0.8, label="obstacle"))
    _draw_run(ax, runs.straight, runs.link_lengths, "C3", "straight LSPB", instants)
    _draw_run(ax, runs.via, runs.link_lengths, "C0", "via-point LSPB", instants)
    hit = runs.straight.first_contact_time
    if hit is not None:
        k = int(np.searchsorted(runs.straight.t, hit))
        tip = _arm_points(runs.straight.q[k : k + 1], runs.link_lengths)[0, 2]
        ax.annotate(
            f"contact at {hit:.3f} s", tip, textcoords="offset points", xytext=(10, -18), color="C3", fontsize="small"
        )
    via_points = _arm_points(np.atleast_2d(runs.via_point), runs.link_lengths)
    ax.plot(
        via_points[0, :, 0], via_points[0, :, 1], ":", color="C0", lw=1.2, label="via point (the blend passes near it)"
    )
    reach = sum(runs.link_lengths)
    ax.add_patch(Circle((0.0, 0.0), reach, fill=False, ls=":", color="0.6"))
    ax.plot([0], [0], "ks", ms=7)
    ax.set_aspect("equal")
    ax.set_xlim(-reach * 1.05, reach * 1.05)
    ax.set_ylim(-reach * 0.6, reach * 1.05)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left", fontsize="x-small")
    ax.set_title("arm at t = " + ", ".join(f"{t:g}" for t in instants) + " s (fading in)", fontsize="small")


def _joints_panel(ax, runs) -> None:
    deg = np.degrees
    for log, color, label in ((runs.straight, "C3", "straight"), (runs.via, "C0", "via")):
        for j, ls in ((0, "-"), (1, "--")):
            ax.plot(log.t, deg(log.q_des[:, j]), color=color, ls=ls, lw=1, alpha=0.6)
            ax.plot(log.t, deg(log.q[:, j]), color=color, ls=ls, lw=2.2, label=f"{label}: θ{j + 1} measured")
    hit = runs.straight.first_contact_time
    if hit is not None:
        ax.axvline(hit, color="C3", lw=0.8, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint angle (deg); thin: desired")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="x-small")


def plot_fig_7_10(runs) -> Figure:
    """Fig. 7.10 from the two executed moves: ``runs`` has the logs ``straight`` and
    ``via``, ``via_point`` (joints), ``obstacle_center``, ``obstacle_radius`` and
    ``link_lengths`` (see :class:`robotraj_gym.apps.sim_demo.Fig710Runs`)."""
    fig = Figure(figsize=(11.0, 5.4), layout="constrained")
    ax_xy, ax_q = fig.subplots(1, 2, width_ratios=[1.25, 1])
    _workspace_panel(ax_xy, runs)
    _joints_panel(ax_q, runs)
    straight, via = runs.straight, runs.via
    hit = (
        f"hits the obstacle at {straight.first_contact_time:.3f} s"
        if straight.collided
        else "does not touch the obstacle"
    )
    clearance = min(via.clearance.values())
    fig.suptitle(
        f"Fig. 7.10: the straight joint-space LSPB {hit}; the via-point LSPB clears it by {clearance:.3f} m "
        "(both executed in the simulator)",
        fontsize="medium",
    )
    return fig
