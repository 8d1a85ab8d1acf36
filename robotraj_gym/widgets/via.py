"""``via_point_editor()``: via points of Craig's LSPB (section 7.4) pushed around an obstacle (Fig. 7.10).

The simulated 2R arm of Example 7.1 moves from Fig. 7.10's start to its
goal past a sphere in its plane. Sliders move up to two via points (and the
obstacle, the duration and the blend acceleration); the plot shows the
path in joint space over the region where the arm touches the obstacle,
and the arm in the plane with its tool path, ticks in contact in red. The
clearance is the exact one the 2R envs use (box links against the circle,
every 5 ms tick of the plan). A button executes the plan in the simulator
and plays the run back (:func:`~robotraj_gym.widgets.playback`).

:func:`via_model` is the pure part; :func:`via_point_editor` the widget.
"""

from __future__ import annotations

import functools
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np
from matplotlib.patches import Circle

from ..chapter import EXAMPLE_7_1_ARM, FIG_7_10
from ..envs._planar import clearance_along  # the envs' exact 2R-circle distance (not a second copy of it)
from ..planning import SERVO_PERIOD, LSPBViaTrajectory, Samples, lspb_via
from ..robots import Planar2R
from ..sim import PLANAR_BASE_HEIGHT, ExecutionLog, Simulator
from ._view import Explorer, FigureView, error_html, slider_factory
from .playback import Playback

__all__ = ["MAX_VIAS", "ViaData", "via_model", "via_point_editor"]

MAX_VIAS = 2
_ROBOT = Planar2R(**EXAMPLE_7_1_ARM)
# joint-space grid on which the region of contact is drawn (degrees)
_GRID = np.linspace(-180.0, 180.0, 121)


@dataclass(frozen=True)
class ViaData:
    """What the via-point editor draws (angles in degrees, lengths in metres).

    ``points`` are start, via points and goal; ``clearance`` the signed
    distance between the arm and the obstacle at every 5 ms tick of the
    plan (negative: penetration), ``collided`` whether it ever drops below
    zero. ``straight_clearance`` is the same for the straight joint-space
    move (no via points), for comparison (None when even that is infeasible).
    When the planner refuses the via points, the plan fields are None and
    ``error`` is its message.
    """

    points: np.ndarray
    duration: float
    acc: float
    obstacle: tuple[float, float, float]
    trajectory: LSPBViaTrajectory | None
    samples: Samples | None
    clearance: np.ndarray | None
    straight: Samples | None
    straight_clearance: np.ndarray | None
    error: str | None

    @property
    def collided(self) -> bool | None:
        return None if self.clearance is None else bool(self.clearance.min() < 0.0)

    @property
    def min_clearance(self) -> float | None:
        return None if self.clearance is None else float(self.clearance.min())

    @property
    def min_clearance_time(self) -> float | None:
        if self.clearance is None or self.samples is None:
            return None
        return float(self.samples.t[int(np.argmin(self.clearance))])


def _clearance(q_deg: np.ndarray, obstacle: tuple[float, float, float]) -> np.ndarray:
    x, y, r = obstacle
    return clearance_along(np.radians(q_deg), np.array([[x, y]]), np.array([r]), _ROBOT.l1, _ROBOT.l2)[:, 0]


def _plan(points: np.ndarray, duration: float, acc: float) -> LSPBViaTrajectory:
    segments = len(points) - 1
    return lspb_via(points, durations=np.full(segments, duration / segments), acc=acc)


def via_model(
    vias: Sequence[tuple[float, float]],
    *,
    q0: Sequence[float] = FIG_7_10["q0"],
    qf: Sequence[float] = FIG_7_10["qf"],
    duration: float = float(sum(FIG_7_10["durations"])),
    acc: float = FIG_7_10["via_acc"],
    obstacle: tuple[float, float, float] = (*FIG_7_10["obstacle_center"], FIG_7_10["obstacle_radius"]),
) -> ViaData:
    """Plan the LSPB through ``vias`` (degrees) and measure its clearance from the obstacle ``(x, y, r)``.

    The segments share ``duration`` equally; ``acc`` is the blend
    acceleration (deg/s², planned in degrees: the planner is unit-free).
    """
    obstacle = (float(obstacle[0]), float(obstacle[1]), float(obstacle[2]))
    duration, acc = float(duration), float(acc)
    points = np.array([q0, *vias, qf], dtype=float)
    straight: Samples | None = None
    straight_clearance: np.ndarray | None = None
    try:
        straight = _plan(points[[0, -1]], duration, acc).sample(SERVO_PERIOD)
        straight_clearance = _clearance(straight.q, obstacle)
    except ValueError:  # too short for the acceleration even without via points: the error below says why
        pass
    try:
        trajectory = _plan(points, duration, acc)
    except ValueError as exc:  # InfeasibleTrajectoryError: blends that do not fit
        return ViaData(points, duration, acc, obstacle, None, None, None, straight, straight_clearance, str(exc))
    samples = trajectory.sample(SERVO_PERIOD)
    clearance = _clearance(samples.q, obstacle)
    return ViaData(points, duration, acc, obstacle, trajectory, samples, clearance, straight, straight_clearance, None)


@functools.lru_cache(maxsize=8)
def contact_region(obstacle: tuple[float, float, float]) -> np.ndarray:
    """Clearance on the joint-space grid ``_GRID x _GRID`` (rows θ2, columns θ1): below zero the arm touches."""
    t1, t2 = np.meshgrid(_GRID, _GRID)
    q = np.column_stack([t1.ravel(), t2.ravel()])
    return _clearance(q, obstacle).reshape(t1.shape)


# ------------------------------------------------------------------ view
def _arm(q_deg: np.ndarray) -> np.ndarray:
    """Base, elbow, tool ``(3, 2)`` of the 2R at ``q_deg``."""
    q = np.radians(q_deg)
    elbow = _ROBOT.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
    return np.array([[0.0, 0.0], elbow, _ROBOT.fk(q)[:2]])


def _verdict(data: ViaData) -> str:
    if data.error is not None:
        return "the planner refuses these via points"
    if data.collided:
        return f"COLLISION: penetration {-data.min_clearance:.3f} m at t = {data.min_clearance_time:.2f} s"  # type: ignore[operator]
    return f"clear of the obstacle by {data.min_clearance:.3f} m (closest at t = {data.min_clearance_time:.2f} s)"


class _ViaView:
    def __init__(self) -> None:
        self.view = FigureView((10.0, 4.8))
        self.ax_j, self.ax_c = self.view.figure.subplots(1, 2)
        self.ax_j.set_xlabel("θ1 (°)")
        self.ax_j.set_ylabel("θ2 (°)")
        self.ax_c.set_xlabel("x (m)")
        self.ax_c.set_ylabel("y (m)")
        reach = _ROBOT.l1 + _ROBOT.l2
        self.ax_c.add_patch(Circle((0.0, 0.0), reach, fill=False, ls=":", color="0.6"))
        self.ax_c.plot([0], [0], "ks", ms=6)
        self.ax_c.set_xlim(-1.05 * reach, 1.05 * reach)
        self.ax_c.set_ylim(-1.05 * reach, 1.05 * reach)
        self.ax_c.set_aspect("equal")
        for ax in (self.ax_j, self.ax_c):
            ax.grid(True, alpha=0.3)
        self._region_of: tuple[float, float, float] | None = None
        self._region: list[Any] = []
        self.verdict = w.HTML()

    def draw(self, data: ViaData) -> None:
        v = self.view
        v.forget()
        self._draw_region(data.obstacle)
        self._draw_joint_space(data)
        self._draw_plane(data)
        self.verdict.value = error_html(data.error) or (
            f'<b style="color:{"#b00020" if data.collided else "#1b5e20"}">{_verdict(data)}</b>'
        )
        v.legend(self.ax_j, loc="lower left", fontsize="x-small")
        v.legend(self.ax_c, loc="lower left", fontsize="x-small")
        v.title(textwrap.shorten(_verdict(data), 110))
        v.show()

    def _draw_region(self, obstacle: tuple[float, float, float]) -> None:
        if obstacle == self._region_of:
            return
        for artist in self._region:
            self.view.unfix(artist)
        contour = self.ax_j.contourf(_GRID, _GRID, contact_region(obstacle), levels=[-10.0, 0.0], colors=["0.55"])
        self.view.fix(contour)  # drawn over the background: moving the obstacle need not redraw the axes
        self._region = [contour]
        self._region_of = obstacle
        self.ax_j.set_xlim(-180, 180)
        self.ax_j.set_ylim(-180, 180)

    def _draw_joint_space(self, data: ViaData) -> None:
        v, ax = self.view, self.ax_j
        if data.straight is not None:
            s = data.straight.q
            v.line(ax, "straight", s[:, 0], s[:, 1], ls="--", color="0.3", lw=1, label="straight move")
        v.line(ax, "region", [], [], ls="", marker="s", color="0.55", label="arm touches the obstacle")
        if data.samples is not None and data.clearance is not None:
            q = data.samples.q
            v.line(ax, "plan", q[:, 0], q[:, 1], color="C0", lw=2, label="via-point LSPB")
            hit = data.clearance < 0
            if hit.any():
                dots = {"ls": "", "marker": ".", "color": "#b00020", "ms": 3}
                v.line(ax, "hit", q[hit, 0], q[hit, 1], label="ticks in contact", **dots)
        p = data.points
        v.line(ax, "vias", p[1:-1, 0], p[1:-1, 1], ls="", marker="o", color="C3", ms=8, label="via points")
        v.line(ax, "ends", p[[0, -1], 0], p[[0, -1], 1], ls="", marker="^", color="k", ms=7, label="start, goal")

    def _draw_plane(self, data: ViaData) -> None:
        v, ax = self.view, self.ax_c
        x, y, r = data.obstacle
        v.circle(ax, "obstacle", (x, y), r, color="0.35", alpha=0.8, label="obstacle")
        if data.samples is None or data.clearance is None:
            return
        q = data.samples.q
        tool = _ROBOT.fk(np.radians(q))[:, :2]
        v.line(ax, "tool", tool[:, 0], tool[:, 1], color="C0", lw=1.5, label="tool path")
        for n, k in enumerate(np.linspace(0, len(q) - 1, 6).astype(int)):
            arm = _arm(q[k])
            color = "#b00020" if data.clearance[k] < 0 else "C0"
            v.line(ax, ("arm", n), arm[:, 0], arm[:, 1], marker="o", color=color, lw=3, ms=3, alpha=0.25 + 0.15 * n)
        worst = int(np.argmin(data.clearance))
        arm = _arm(q[worst])
        color = "#b00020" if data.clearance[worst] < 0 else "C2"
        v.line(ax, "closest", arm[:, 0], arm[:, 1], marker="o", color=color, lw=3.5, ms=4, label="arm when closest")


class ViaPointEditor(Explorer):
    """The widget :func:`via_point_editor` returns; ``result`` is a :class:`ViaData`, ``executed`` the last run."""

    def __init__(self, vias: Sequence[tuple[float, float]], n_vias: int) -> None:
        style = {"description_width": "110px"}
        slider = slider_factory("110px", "470px", lambda step: ".2f" if step < 0.1 else ".0f")

        table = list(vias) + [(60.0, 60.0)] * (MAX_VIAS - len(vias))
        self.n_vias = w.IntSlider(value=n_vias, min=0, max=MAX_VIAS, description="via points", style=style)
        self.via_sliders = [
            (
                slider(f"via {i + 1} θ1 (°)", table[i][0], -180, 180, 1),
                slider(f"via {i + 1} θ2 (°)", table[i][1], -180, 180, 1),
            )
            for i in range(MAX_VIAS)
        ]
        cx, cy = FIG_7_10["obstacle_center"]
        controls = {
            "obstacle_x": slider("obstacle x (m)", cx, -2.0, 2.0, 0.01),
            "obstacle_y": slider("obstacle y (m)", cy, -2.0, 2.0, 0.01),
            "obstacle_r": slider("obstacle r (m)", FIG_7_10["obstacle_radius"], 0.05, 0.5, 0.01),
            "duration": slider("duration (s)", float(sum(FIG_7_10["durations"])), 1.0, 6.0, 0.05),
            "acc": slider("blend |θ̈| (°/s²)", FIG_7_10["via_acc"], 50, 2000, 10),
        }
        self._view = _ViaView()
        self.execute_button = w.Button(
            description="execute in the simulator", icon="play", layout=w.Layout(width="240px")
        )
        self.execute_button.on_click(self.execute)
        self.player_box = w.VBox()
        self.executed: ExecutionLog | None = None
        via_rows = [w.HBox(list(pair)) for pair in self.via_sliders]
        rows = [
            self.n_vias,
            *via_rows,
            w.HBox([controls["obstacle_x"], controls["obstacle_y"]]),
            w.HBox([controls["obstacle_r"], controls["duration"]]),
            controls["acc"],
            self._view.verdict,
            self._view.view.image,
            self.execute_button,
            self.player_box,
        ]
        super().__init__(controls, self._run_model, self._view.draw, rows, self._view.view)
        for pair in self.via_sliders:
            for s in pair:
                s.observe(self._changed, names="value")
        self.n_vias.observe(self._changed, names="value")
        self.refresh()

    def values(self) -> dict[str, Any]:
        values = super().values()
        values["vias"] = [(a.value, b.value) for a, b in self.via_sliders[: self.n_vias.value]]
        return values

    def refresh(self) -> None:
        for i, pair in enumerate(self.via_sliders):
            for s in pair:
                s.disabled = i >= self.n_vias.value
        super().refresh()

    def _run_model(self, *, vias: Any, obstacle_x: float, obstacle_y: float, obstacle_r: float, **rest: Any) -> ViaData:
        return via_model(vias, obstacle=(obstacle_x, obstacle_y, obstacle_r), **rest)

    def set_via(self, index: int, theta1: float, theta2: float) -> None:
        """Move via point ``index`` to (θ1, θ2) degrees with one redraw, as dragging both sliders would."""
        a, b = self.via_sliders[index]
        with self.changing():
            a.value, b.value = theta1, theta2

    def execute(self, _button: Any = None) -> ExecutionLog | None:
        """Run the current plan in the simulator (5 ms servo loop, the obstacle in place) and show a player."""
        data = self.result
        if data is None or data.trajectory is None:
            self.player_box.children = [w.HTML(error_html("nothing to execute: the plan is infeasible"))]
            return None
        for child in self.player_box.children:
            child.close()
        x, y, r = data.obstacle
        sim = Simulator("planar2r")
        sim.add_sphere([x, y, PLANAR_BASE_HEIGHT], r)
        log = sim.execute(_plan(np.radians(data.points), data.duration, np.radians(data.acc)))
        self.executed = log
        verdict = (
            f"executed: contact at t = {log.first_contact_time:.3f} s"
            if log.collided
            else f"executed: no contact, clearance {min(log.clearance.values()):.3f} m"
        )
        self.player_box.children = [w.HTML(f"<b>{verdict}</b>"), Playback(log, sim, True, 20.0, (400, 300))]
        return log


def via_point_editor(vias: Sequence[tuple[float, float]] | None = None, *, n_vias: int = 1) -> ViaPointEditor:
    """The 2R arm of Fig. 7.10 with movable via points (degrees), live clearance, and a run in the simulator.

    ``vias`` start the via-point sliders (Fig. 7.10's via point by
    default); ``n_vias`` (0 to :data:`MAX_VIAS`) how many are used.
    """
    if not 0 <= n_vias <= MAX_VIAS:
        raise ValueError(f"n_vias must be in 0..{MAX_VIAS}, got {n_vias}")
    return ViaPointEditor(list(vias) if vias is not None else [FIG_7_10["via"]], n_vias)
