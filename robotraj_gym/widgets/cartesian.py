"""``cartesian_explorer()``: the three hazards of Cartesian straight lines (section 7.2) on the 2R, endpoints movable.

Presets are the chapter's Figs. 7.2 (a line that passes near the base,
where the folded arm is singular: a joint-speed spike), 7.3 (a line across
the hole of the annulus: the arm leaves its workspace) and 7.4 (joint limits
that force a change of elbow part way). Sliders move the line's start and
goal and its duration; the planner (:func:`~robotraj_gym.planning.compare_joint_cartesian`)
plans the line in Cartesian space and the same endpoints in joint space,
and its :class:`~robotraj_gym.planning.PathReport` says which hazards the
line meets. The plot shows the arm following the line, the joint angles and
the joint speeds against their limit.

The line's inverse kinematics is solved every ``dt`` (20 ms by default, a
quarter of the servo rate: the IK runs in Python at every tick, and a
coarser grid keeps the widget responsive; 5 ms is offered).
:func:`cartesian_model` is the pure part; :func:`cartesian_explorer` the widget.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np

from ..chapter import FIG_7_2, FIG_7_3, FIG_7_4, CartesianCase
from ..planning import PlanComparison, compare_joint_cartesian
from ..planning.cartesian import HAZARDS
from ..plotting import joint_colors
from ..robots import Planar2R
from ._view import Explorer, FigureView, error_html, nice_limits, slider_factory

__all__ = ["CASES", "IK_PERIODS", "CartesianData", "cartesian_explorer", "cartesian_model", "case_robot"]

#: The chapter's cases by hazard name (the keys of the planner's ``HAZARDS``).
CASES: Mapping[str, CartesianCase] = {"singularity": FIG_7_2, "workspace": FIG_7_3, "branch": FIG_7_4}
#: IK grids the explorer offers (s).
IK_PERIODS = (0.005, 0.01, 0.02, 0.04)


def case_robot(hazard: str) -> Planar2R:
    """The 2R arm of a chapter case (its links and joint limits)."""
    case = CASES[hazard]
    limits = case["joint_limits_deg"]
    return Planar2R(case["l1"], case["l2"], joint_limits=None if limits is None else np.radians(limits))


@dataclass(frozen=True)
class CartesianData:
    """What the Cartesian explorer draws: the two plans of the line, or the planner's refusal in ``error``."""

    hazard: str
    robot: Planar2R
    start: tuple[float, float]
    goal: tuple[float, float]
    tf: float
    comparison: PlanComparison | None
    error: str | None

    @property
    def hazards(self) -> tuple[str, ...]:
        """The hazards the Cartesian line meets (``"singularity"``, ``"workspace"``, ``"branch"``)."""
        return () if self.comparison is None else tuple(self.comparison.cartesian.report.hazards)

    @property
    def peak_speed(self) -> float | None:
        """The largest joint speed the Cartesian line asks for (rad/s)."""
        return None if self.comparison is None else self.comparison.cartesian.report.peak_speed

    @property
    def speed_limit(self) -> float:
        return float(np.max(self.robot.velocity_limits))


def cartesian_model(
    hazard: str,
    start: Sequence[float],
    goal: Sequence[float],
    tf: float,
    *,
    acc: float | None = None,
    dt: float = 0.02,
) -> CartesianData:
    """Plan the straight line ``start`` -> ``goal`` (m) for the arm of case ``hazard`` in ``tf`` s.

    ``acc`` is the LSPB acceleration along the line (m/s², the case's by
    default), ``dt`` the IK grid (s).
    """
    case = CASES[hazard]
    robot = case_robot(hazard)
    a = (float(start[0]), float(start[1]))
    b = (float(goal[0]), float(goal[1]))
    acc = case["acc"] if acc is None else acc
    try:
        comparison = compare_joint_cartesian(robot, a, b, tf=tf, acc=acc, elbow=case["elbow"], dt=dt)
    except ValueError as exc:  # WorkspaceError for an unreachable end, InfeasibleTrajectoryError for the timing
        return CartesianData(hazard, robot, a, b, float(tf), None, str(exc))
    return CartesianData(hazard, robot, a, b, float(tf), comparison, None)


# ------------------------------------------------------------------ view
def _arm_xy(robot: Planar2R, q: np.ndarray) -> np.ndarray:
    elbow = robot.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.array([[0.0, 0.0], elbow, robot.fk(q)[:2]])


def _caption(data: CartesianData) -> str:
    if data.comparison is None:
        return "the planner refuses this line"
    report, joint = data.comparison.cartesian.report, data.comparison.joint.report
    found = ", ".join(f"{h} ({HAZARDS[h]})" for h in report.hazards) or "none"
    return (
        f"hazards of the straight line: {found} · peak |θ̇{report.peak_speed_joint + 1}| = {report.peak_speed:.2f} rad/s "
        f"at t = {report.peak_speed_time:.2f} s (limit {data.speed_limit:g}; joint space: {joint.peak_speed:.2f})"
    )


class _CartesianView:
    def __init__(self) -> None:
        self.view = FigureView((11.0, 5.0))
        grid = self.view.figure.add_gridspec(2, 2, width_ratios=[1.0, 1.3])
        fig = self.view.figure
        self.ax_ws = fig.add_subplot(grid[:, 0])
        self.ax_q = fig.add_subplot(grid[0, 1])
        self.ax_v = fig.add_subplot(grid[1, 1], sharex=self.ax_q)
        self.ax_ws.set_aspect("equal")
        self.ax_ws.set_xlabel("x (m)")
        self.ax_ws.set_ylabel("y (m)")
        self.ax_q.set_ylabel("joint angle (°)")
        self.ax_v.set_ylabel("joint speed (rad/s)")
        self.ax_v.set_xlabel("time (s)")
        for ax in (self.ax_ws, self.ax_q, self.ax_v):
            ax.grid(True, alpha=0.3)
        self.caption = w.HTML()

    def draw(self, data: CartesianData) -> None:
        v = self.view
        v.forget()
        self._draw_workspace(data)
        if data.comparison is not None:
            self._draw_plans(data, data.comparison)
            self._draw_joints(data, data.comparison)
        else:
            message = textwrap.fill(data.error or "", 70)
            v.text(0.5, 0.5, message, self.ax_q.transAxes, ha="center", va="center", color="#b00020", size=9)
        self._set_limits(data)
        v.legend(self.ax_ws, loc="lower center", fontsize="x-small", ncol=2)
        v.legend(self.ax_v, loc="upper right", fontsize="x-small", ncol=2)
        v.title(textwrap.shorten(_caption(data), 150), size="small")
        self.caption.value = error_html(data.error) or f"<b>{_caption(data)}</b>"
        v.show()

    def _draw_workspace(self, data: CartesianData) -> None:
        v, ax, robot = self.view, self.ax_ws, data.robot
        v.circle(ax, "outer", (0, 0), robot.outer_radius, color="C2", alpha=0.12, lw=0, label="workspace")
        if robot.inner_radius > 0:
            v.circle(ax, "hole", (0, 0), robot.inner_radius, color="white", lw=0)
            v.circle(ax, "inner", (0, 0), robot.inner_radius, fill=False, color="C2", ls="--")
        (x0, y0), (x1, y1) = data.start, data.goal
        v.line(ax, "asked", [x0, x1], [y0, y1], color="k", ls=":", lw=1, label="line asked for")
        v.line(ax, "start", [x0], [y0], ls="", marker="o", color="k", ms=5)
        v.line(ax, "goal", [x1], [y1], ls="", marker="^", color="k", ms=6)
        reach = robot.outer_radius * 1.08
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)

    def _draw_plans(self, data: CartesianData, comparison: PlanComparison) -> None:
        v, ax, robot = self.view, self.ax_ws, data.robot
        cart, joint = comparison.cartesian, comparison.joint
        tool = robot.fk(cart.joints.q)[:, :2]
        v.line(ax, "tool", tool[:, 0], tool[:, 1], color="C3", lw=2, label="tool, Cartesian plan")
        curve = joint.cartesian.position
        v.line(ax, "curve", curve[:, 0], curve[:, 1], color="C0", lw=1.5, ls="--", label="tool, joint-space plan")
        n = cart.joints.t.size
        k_peak = int(np.searchsorted(cart.joints.t, cart.report.peak_speed_time))
        for i, k in enumerate(sorted({0, n // 4, n // 2, 3 * n // 4, n - 1, min(k_peak, n - 1)})):
            arm = _arm_xy(robot, cart.joints.q[k])
            v.line(ax, ("arm", i), arm[:, 0], arm[:, 1], marker="o", color="C3", lw=2, ms=3, alpha=0.35)
        arm = _arm_xy(robot, cart.joints.q[min(k_peak, n - 1)])
        v.line(ax, "peak arm", arm[:, 0], arm[:, 1], marker="o", color="k", lw=2.5, ms=4, label="arm at the peak speed")

    def _draw_joints(self, data: CartesianData, comparison: PlanComparison) -> None:
        v = self.view
        cart, joint = comparison.cartesian, comparison.joint
        for j, color in enumerate(joint_colors(data.robot.n_joints)):
            v.line(self.ax_q, ("cart", j), cart.joints.t, np.degrees(cart.joints.q[:, j]), color=color, lw=2)
            v.line(
                self.ax_q, ("joint", j), joint.joints.t, np.degrees(joint.joints.q[:, j]), color=color, lw=1, ls="--"
            )
            v.line(
                self.ax_v,
                ("cart", j),
                cart.joints.t,
                cart.joints.qd[:, j],
                color=color,
                lw=2,
                label=f"θ̇{j + 1} Cartesian",
            )
            dashed = {"color": color, "lw": 1, "ls": "--", "label": f"θ̇{j + 1} joint space"}
            v.line(self.ax_v, ("joint", j), joint.joints.t, joint.joints.qd[:, j], **dashed)
        limit = data.speed_limit
        v.hline(self.ax_v, "limit", limit, color="k", lw=0.8, ls=":")
        v.hline(self.ax_v, "-limit", -limit, color="k", lw=0.8, ls=":")
        report = cart.report
        if report.workspace_exit is not None and cart.reached is not None:
            for ax in (self.ax_q, self.ax_v):
                v.keep(
                    ax.fill_between(
                        cart.joints.t,
                        0,
                        1,
                        where=~cart.reached,
                        transform=ax.get_xaxis_transform(),
                        color="0.5",
                        alpha=0.25,
                        lw=0,
                    )
                )
        if report.branch_change is not None:
            v.vline(self.ax_q, "branch", report.branch_change.time, color="k", ls="-.", lw=1)
        v.vline(self.ax_v, "peak", report.peak_speed_time, color="C3", ls="-.", lw=0.8)

    def _set_limits(self, data: CartesianData) -> None:
        """Limits from the plans, in steps (:func:`nice_limits`): the background is kept while they hold."""
        self.ax_q.set_xlim(0.0, float(np.ceil(data.tf / 0.25 - 1e-9) * 0.25))
        limit = data.speed_limit
        if data.comparison is None:
            self.ax_v.set_ylim(*nice_limits(-limit, limit))
            return
        plans = (data.comparison.cartesian.joints, data.comparison.joint.joints)
        angles = np.degrees(np.concatenate([p.q.ravel() for p in plans]))
        speeds = np.concatenate([p.qd.ravel() for p in plans])
        self.ax_q.set_ylim(*nice_limits(float(angles.min()), float(angles.max())))
        self.ax_v.set_ylim(*nice_limits(min(-limit, float(speeds.min())), max(limit, float(speeds.max()))))


class CartesianExplorer(Explorer):
    """The widget :func:`cartesian_explorer` returns; ``result`` is a :class:`CartesianData`."""

    def __init__(self, hazard: str) -> None:
        style = {"description_width": "90px"}
        slider = slider_factory("90px", "360px", lambda step: ".2f")

        case = CASES[hazard]
        self.hazard = w.ToggleButtons(
            options=[(f"{h} ({HAZARDS[h]})", h) for h in CASES], value=hazard, description="case", style=style
        )
        self.sliders = {
            "start_x": slider("start x (m)", case["start"][0], -2.0, 2.0, 0.01),
            "start_y": slider("start y (m)", case["start"][1], -2.0, 2.0, 0.01),
            "goal_x": slider("goal x (m)", case["goal"][0], -2.0, 2.0, 0.01),
            "goal_y": slider("goal y (m)", case["goal"][1], -2.0, 2.0, 0.01),
        }
        controls = {
            **self.sliders,
            "tf": slider("t_f (s)", case["tf"], 0.5, 6.0, 0.05),
            "dt": w.Dropdown(
                options=[(f"{p * 1e3:g} ms", p) for p in IK_PERIODS], value=0.02, description="IK every", style=style
            ),
            "hazard": self.hazard,
        }
        self._view = _CartesianView()
        s = self.sliders
        rows = [
            self.hazard,
            w.HBox([s["start_x"], s["start_y"]]),
            w.HBox([s["goal_x"], s["goal_y"]]),
            w.HBox([controls["tf"], controls["dt"]]),
            self._view.caption,
            self._view.view.image,
        ]
        super().__init__(controls, self._run_model, self._view.draw, rows, self._view.view)
        self.hazard.unobserve(self._changed, names="value")
        self.hazard.observe(self._case_chosen, names="value")
        self.refresh()

    def _run_model(
        self, *, hazard: str, start_x: float, start_y: float, goal_x: float, goal_y: float, **rest: Any
    ) -> CartesianData:
        return cartesian_model(hazard, (start_x, start_y), (goal_x, goal_y), **rest)

    def set_line(self, start: Sequence[float], goal: Sequence[float]) -> None:
        """Move both ends of the line (m) with one redraw."""
        with self.changing():
            self.sliders["start_x"].value, self.sliders["start_y"].value = start
            self.sliders["goal_x"].value, self.sliders["goal_y"].value = goal

    def _case_chosen(self, _change: Any) -> None:
        case = CASES[self.hazard.value]
        with self.changing():
            self.set_line(case["start"], case["goal"])
            self.controls["tf"].value = case["tf"]


def cartesian_explorer(hazard: str = "singularity") -> CartesianExplorer:
    """The chapter's three hazards of Cartesian lines on the 2R, starting with ``hazard``'s case."""
    if hazard not in CASES:
        raise ValueError(f"hazard must be one of {tuple(CASES)}, got {hazard!r}")
    return CartesianExplorer(hazard)
