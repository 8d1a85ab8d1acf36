"""The chapter's single-segment LSPB figures: 7.6, 7.7, 7.8 and Example 7.1 (Fig. 7.9)."""

from __future__ import annotations

from matplotlib.figure import Figure

from ..chapter import EXAMPLE_7_1, FIG_7_6
from ..planning import lspb
from .trajectory_plot import joint_colors, plot_trajectory, shade_blends

__all__ = ["example_7_1", "fig_7_6", "fig_7_7", "fig_7_8"]


def fig_7_6() -> Figure:
    q0, qf, tf = FIG_7_6["q0"], FIG_7_6["qf"], FIG_7_6["tf"]
    fig = Figure(figsize=(7.0, 5.2), layout="constrained")
    ax_q, ax_v = fig.subplots(2, 1, sharex=True)
    for acc, color in zip(FIG_7_6["accelerations"], ("C0", "C3"), strict=False):
        traj = lspb(q0, qf, tf=tf, acc=acc)
        s = traj.sample()
        label = f"|acc| = {acc:g} deg/s², tb = {traj.tb[0]:.3f} s"
        ax_q.plot(s.t, s.q[:, 0], color=color, label=label)
        ax_v.plot(s.t, s.qd[:, 0], color=color, label=f"v_max = {traj.v_max[0]:.1f} deg/s")
        shade_blends(ax_q, traj, [0], [color])
    ax_q.set_ylabel("θ (deg)")
    ax_v.set_ylabel("θ̇ (deg/s)")
    ax_v.set_xlabel("time (s)")
    for ax in (ax_q, ax_v):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    fig.suptitle(f"Fig. 7.6: two LSPB trajectories from {q0:g}° to {qf:g}° in {tf:g} s")
    return fig


def fig_7_7() -> Figure:
    q0, qf, tf, acc = EXAMPLE_7_1["q0"][0], EXAMPLE_7_1["qf"][0], EXAMPLE_7_1["tf"], EXAMPLE_7_1["acc"]
    traj = lspb(q0, qf, tf=tf, acc=acc)
    s = traj.sample()
    tb, th = float(traj.tb[0]), tf / 2
    qb = float(traj.position(tb)[0])
    qh = float(traj.position(th)[0])
    fig = Figure(figsize=(7.0, 4.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(s.t, s.q[:, 0], color="C0", lw=2, label="θ(t)")
    shade_blends(ax, traj, [0], ["C0"])
    # The linear segment extended over the whole move: its slope is v_max (eq. 7.3).
    ax.plot([0, tf], [qh - traj.v_max[0] * th, qh + traj.v_max[0] * th], "k:", lw=1, label="linear segment, extended")
    marks = [(tb, qb, "t_b, θ_b"), (th, qh, "t_h, θ_h"), (tf - tb, q0 + qf - qb, "t_f − t_b")]
    for t, q, text in marks:
        ax.plot([t, t], [q0, q], color="0.4", ls="--", lw=0.8)
        ax.plot([0, t], [q, q], color="0.4", ls="--", lw=0.8)
        ax.plot([t], [q], "o", color="C3")
        ax.annotate(text, (t, q), textcoords="offset points", xytext=(6, -14))
    ax.set_xticks([0, tb, th, tf - tb, tf], ["0", "t_b", "t_h", "t_f − t_b", "t_f"])
    ax.set_yticks([q0, qb, qh, qf], ["θ_i", "θ_b", "θ_h", "θ_f"])
    ax.set_xlim(0, tf * 1.02)
    ax.set_ylim(q0 - 2, qf + 4)
    ax.set_xlabel("time")
    ax.set_ylabel("joint angle")
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title(f"Fig. 7.7: blend and halfway times (t_b = {tb:.3f} s, t_h = {th:g} s)")
    return fig


def fig_7_8() -> Figure:
    q0, qf, tf, acc = EXAMPLE_7_1["q0"][0], EXAMPLE_7_1["qf"][0], EXAMPLE_7_1["tf"], EXAMPLE_7_1["acc"]
    traj = lspb(q0, qf, tf=tf, acc=acc)
    return plot_trajectory(
        traj,
        unit="deg",
        labels=["θ"],
        title=f"Fig. 7.8: LSPB from {q0:g}° to {qf:g}° in {tf:g} s, |acc| = {acc:g} deg/s²",
    )


def example_7_1() -> Figure:
    traj = lspb(EXAMPLE_7_1["q0"], EXAMPLE_7_1["qf"], tf=EXAMPLE_7_1["tf"], acc=EXAMPLE_7_1["acc"])
    s = traj.sample()
    fig = Figure(figsize=(7.0, 5.6), layout="constrained")
    ax_q, ax_v = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    colors = joint_colors(2)
    for j, color in enumerate(colors):
        tb, vmax = float(traj.tb[j]), float(traj.v_max[j])
        ax_q.plot(s.t, s.q[:, j], color=color, lw=2, label=f"θ{j + 1}: t_b = {tb:.3f} s, θ̇max = {vmax:.1f} deg/s")
        ax_v.plot(s.t, s.qd[:, j], color=color, label=f"θ̇{j + 1}")
        for t in (tb, EXAMPLE_7_1["tf"] - tb):
            ax_q.axvline(t, color=color, ls=":", lw=1)
        ax_v.annotate(
            f"{vmax:.1f}",
            (EXAMPLE_7_1["tf"] / 2, vmax),
            textcoords="offset points",
            xytext=(0, 4),
            ha="center",
            color=color,
        )
        ax_q.annotate(
            f"t_b{j + 1}", (tb, float(traj.position(tb)[j])), textcoords="offset points", xytext=(6, -12), color=color
        )
    shade_blends(ax_q, traj, [0, 1], colors)
    ax_q.set_ylabel("joint angle (deg)")
    ax_v.set_ylabel("velocity (deg/s)")
    ax_v.set_xlabel("time (s)")
    for ax in (ax_q, ax_v):
        ax.grid(True, alpha=0.3)
    ax_q.legend(loc="upper left", fontsize="small")
    ax_q.set_title(
        f"Example 7.1 (Fig. 7.9): LSPB, t_f = {EXAMPLE_7_1['tf']:g} s, |acc| = {EXAMPLE_7_1['acc']:g} deg/s²"
    )
    return fig
