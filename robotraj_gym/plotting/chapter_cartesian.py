"""The chapter's Cartesian-space figures: a path with orientations (7.1) and
the three hazards of straight lines for the 2R arm (7.2, 7.3, 7.4).

Each hazard figure shows, on the left, the arm's reachable workspace, the
straight line and the arm following it, with the tool path of the
joint-space plan for the same endpoints; on the right the joint angles and
joint speeds of both plans over time, where the hazard shows.

The hazard figures draw from data they are given: the arm (a planar 2R
model: ``l1``, ``l2``, ``fk``, radii and limits) and the
:class:`~robotraj_gym.planning.cartesian.PlanComparison` of its two plans;
:mod:`robotraj_gym.apps.figures` builds both from the chapter's numbers.
"""

from __future__ import annotations

import itertools

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..chapter import FIG_7_1
from ..planning import lspb
from ..planning.cartesian import HAZARDS, PlanComparison
from .trajectory_plot import joint_colors

__all__ = ["fig_7_1", "plot_hazard"]

_CARTESIAN_COLOR = "C3"
_JOINT_COLOR = "C0"
_FRAME_COLORS = ("C3", "C2")  # tool x axis, tool y axis


# ------------------------------------------------------------------ Fig 7.1
def _draw_frame(ax, x: float, y: float, phi: float, size: float, alpha: float = 1.0) -> None:
    """A planar tool frame: its x axis (red) and y axis (green)."""
    for angle, color in zip((phi, phi + np.pi / 2), _FRAME_COLORS, strict=False):
        ax.annotate(
            "",
            (x + size * np.cos(angle), y + size * np.sin(angle)),
            (x, y),
            arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5, "alpha": alpha},
        )


def fig_7_1() -> Figure:
    points = FIG_7_1["points"]
    tf, acc = FIG_7_1["segment_tf"], FIG_7_1["acc"]
    fraction = lspb(0.0, 1.0, tf=tf, acc=acc)  # share of each segment covered
    ticks = np.linspace(0.0, tf, 9)[1:-1]
    fig = Figure(figsize=(7.0, 5.2), layout="constrained")
    ax = fig.subplots()
    for (_, *start), (_, *end) in itertools.pairwise(points):
        a, b = np.array(start, dtype=float), np.array(end, dtype=float)
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.6", lw=1, ls="--")
        for s in fraction.position(ticks)[:, 0]:
            x, y, phi = a + s * (b - a)
            ax.plot([x], [y], ".", color="0.3", ms=4)
            _draw_frame(ax, x, y, np.radians(phi), 0.08, alpha=0.45)
    for label, x, y, phi in points:
        ax.plot([x], [y], "o", color="k")
        _draw_frame(ax, x, y, np.radians(phi), 0.18)
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(-14, -16), fontsize=13, weight="bold")
    ax.set_aspect("equal")
    ax.margins(0.15)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"Fig. 7.1: a path A → B → C of tool poses; dots every {tf / 8:g} s when each\n"
        f"segment takes {tf:g} s with an LSPB on the fraction travelled (red: tool x axis, green: y axis)",
        fontsize="medium",
    )
    return fig


# ---------------------------------------------------------- Figs 7.2 - 7.4
def _draw_workspace(ax, robot) -> None:
    ax.add_patch(Circle((0, 0), robot.outer_radius, color="C2", alpha=0.12, lw=0, label="reachable annulus"))
    ax.add_patch(Circle((0, 0), robot.outer_radius, fill=False, color="C2", lw=1))
    if robot.inner_radius > 0:
        ax.add_patch(Circle((0, 0), robot.inner_radius, color="white", lw=0))
        ax.add_patch(Circle((0, 0), robot.inner_radius, fill=False, color="C2", lw=1, ls="--"))


def _draw_arm(ax, robot, q, color, alpha: float = 1.0, lw: float = 3.0, label=None) -> None:
    elbow = robot.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
    tip = robot.fk(q)[:2]
    xs, ys = [0.0, elbow[0], tip[0]], [0.0, elbow[1], tip[1]]
    ax.plot(xs, ys, "-o", color=color, alpha=alpha, lw=lw, ms=4, label=label, solid_capstyle="round")


def _hazard_instants(comparison: PlanComparison) -> list[int]:
    """Ticks worth drawing the arm at: the ends, and around the hazard."""
    report, n = comparison.cartesian.report, comparison.cartesian.joints.t.size
    marks = [0, n // 4, n // 2, 3 * n // 4, n - 1]
    if report.workspace_exit is not None:
        marks.append(max(report.workspace_exit.index - 1, 0))
    if report.branch_change is not None:
        marks += [report.branch_change.index - 1, report.branch_change.index]
    if report.velocity_excess is not None:
        marks.append(int(np.searchsorted(comparison.cartesian.joints.t, report.peak_speed_time)))
    return sorted(set(marks))


def _plot_workspace_panel(ax, robot, comparison: PlanComparison) -> None:
    cart, joint = comparison.cartesian, comparison.joint
    _draw_workspace(ax, robot)
    line = cart.cartesian.position
    ax.plot(line[[0, -1], 0], line[[0, -1], 1], color="k", lw=1, ls=":", label="straight line asked for")
    tool = robot.fk(cart.joints.q)[:, :2]
    ax.plot(tool[:, 0], tool[:, 1], color=_CARTESIAN_COLOR, lw=2, label="tool, Cartesian plan")
    curve = joint.cartesian.position
    ax.plot(curve[:, 0], curve[:, 1], color=_JOINT_COLOR, lw=2, ls="--", label="tool, joint-space plan")
    for k in _hazard_instants(comparison):
        _draw_arm(ax, robot, cart.joints.q[k], _CARTESIAN_COLOR, alpha=0.35, lw=2)
    _draw_arm(ax, robot, cart.joints.q[0], "k", lw=3, label="arm at start")
    _draw_arm(ax, robot, cart.joints.q[-1], "0.45", lw=3, label="arm at end (Cartesian)")
    reach = robot.outer_radius * 1.08
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.25)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="lower center", fontsize="x-small", ncol=2)


def _mark_hazard(ax, comparison: PlanComparison) -> None:
    report = comparison.cartesian.report
    t = comparison.cartesian.joints.t
    if report.workspace_exit is not None:
        reached = comparison.cartesian.reached
        if reached is None:
            raise ValueError("a Cartesian plan that leaves the workspace must say which ticks IK reached (reached)")
        unreachable = ~reached
        ax.fill_between(t, 0, 1, where=unreachable, transform=ax.get_xaxis_transform(), color="0.5", alpha=0.2, lw=0)
    elif report.branch_change is not None:
        ax.axvline(report.branch_change.time, color="k", ls="-.", lw=1)
    elif report.velocity_excess is not None:
        ax.axvline(report.peak_speed_time, color="k", ls="-.", lw=1)


def _plot_joint_panels(ax_q, ax_v, robot, comparison: PlanComparison) -> None:
    cart, joint = comparison.cartesian, comparison.joint
    colors = joint_colors(robot.n_joints)
    for j, color in enumerate(colors):
        ax_q.plot(cart.joints.t, np.degrees(cart.joints.q[:, j]), color=color, lw=2, label=f"θ{j + 1} Cartesian")
        ax_q.plot(
            joint.joints.t,
            np.degrees(joint.joints.q[:, j]),
            color=color,
            lw=1.2,
            ls="--",
            label=f"θ{j + 1} joint space",
        )
        ax_v.plot(cart.joints.t, cart.joints.qd[:, j], color=color, lw=2, label=f"θ̇{j + 1} Cartesian")
        ax_v.plot(joint.joints.t, joint.joints.qd[:, j], color=color, lw=1.2, ls="--", label=f"θ̇{j + 1} joint space")
    _draw_joint_limits(ax_q, robot, colors)
    limit = float(np.max(robot.velocity_limits))
    for sign in (1, -1):
        ax_v.axhline(sign * limit, color="k", lw=0.8, ls=":")
    ax_v.annotate("velocity limit", (0, limit), textcoords="offset points", xytext=(2, 3), fontsize="x-small")
    peak = max(np.abs(cart.joints.qd).max(), np.abs(joint.joints.qd).max(), limit)
    ax_v.set_ylim(-1.1 * peak, 1.1 * peak)
    for ax in (ax_q, ax_v):
        _mark_hazard(ax, comparison)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="x-small", ncol=2)
    ax_q.set_ylabel("joint angle (deg)")
    ax_v.set_ylabel("joint velocity (rad/s)")
    ax_v.set_xlabel("time (s)")


def _draw_joint_limits(ax, robot, colors) -> None:
    for (lo, hi), color in zip(robot.joint_limits, colors, strict=False):
        for bound in (lo, hi):
            if np.isfinite(bound):
                ax.axhline(np.degrees(bound), color=color, lw=0.8, ls=":")
                ax.annotate(
                    "limit",
                    (0, np.degrees(bound)),
                    textcoords="offset points",
                    xytext=(2, 2),
                    fontsize="x-small",
                    color=color,
                )


def plot_hazard(robot, comparison: PlanComparison, case, number: str, what: str) -> Figure:
    """One of Figs. 7.2-7.4: the arm ``robot`` (planar 2R), the ``comparison`` of its
    Cartesian and joint-space plans, the chapter constant ``case`` they came from."""
    fig = Figure(figsize=(12.0, 6.4), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.25])
    ax_ws = fig.add_subplot(grid[:, 0])
    ax_q = fig.add_subplot(grid[0, 1])
    ax_v = fig.add_subplot(grid[1, 1], sharex=ax_q)
    _plot_workspace_panel(ax_ws, robot, comparison)
    _plot_joint_panels(ax_q, ax_v, robot, comparison)
    ax_ws.set_title(_arm_caption(robot, case), fontsize="small")
    ax_q.set_title(_hazard_caption(comparison), fontsize="small")
    found = ", ".join(f"{h} ({HAZARDS[h]})" for h in comparison.cartesian.report.hazards) or "none"
    fig.suptitle(
        f"Fig. {number}: {what}\nhazards reported for the straight line: {found}; "
        f"for the joint-space plan: {', '.join(comparison.joint.report.hazards) or 'none'}"
    )
    return fig


def _arm_caption(robot, case) -> str:
    text = f"2R arm, l1 = {robot.l1:g} m, l2 = {robot.l2:g} m, elbow {case['elbow']} at the start"
    if case["joint_limits_deg"] is not None:
        (lo1, hi1), (lo2, hi2) = case["joint_limits_deg"]
        text += f"\njoint limits θ1 ∈ [{lo1:g}°, {hi1:g}°], θ2 ∈ [{lo2:g}°, {hi2:g}°]"
    return text


def _hazard_caption(comparison: PlanComparison) -> str:
    cart, joint = comparison.cartesian.report, comparison.joint.report
    if cart.workspace_exit is not None:
        w = cart.workspace_exit
        return f"Cartesian: leaves the workspace at t = {w.time:.2f} s (shaded: unreachable, best effort)"
    if cart.branch_change is not None:
        b = cart.branch_change
        return (
            f"Cartesian: elbow {b.before} → {b.after} at t = {b.time:.2f} s: "
            f"θ{b.joint + 1} jumps {np.degrees(b.jump):.0f}° in one tick"
        )
    return (
        f"Cartesian: peak |θ̇{cart.peak_speed_joint + 1}| = {cart.peak_speed:.1f} rad/s "
        f"at t = {cart.peak_speed_time:.2f} s (joint space: {joint.peak_speed:.1f} rad/s)"
    )
