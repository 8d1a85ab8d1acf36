"""``lspb_explorer()``: the LSPB of eqs. 7.1-7.9 under the instructor's hands.

Sliders for θ_i, θ_f (per joint), t_f and ``|θ̈|``; the plot shows position,
velocity and acceleration with the blends shaded, t_b and θ̇_max marked and
the feasibility bound of eq. 7.6 (``|θ̈|`` >= 4 |θ_f - θ_i| / t_f²) drawn on
the acceleration panel and on a bar under the acceleration slider. Below
the bound the planner's own error message appears in place of the numbers.
A toggle overlays the cubic, the quintic and, where the planner exists,
the S-curve of the same move.

Everything is planned in degrees: the planners are unit-free, so the
chapter's numbers go in as they are written (Example 7.1: tb = 0.347 s).

:func:`lspb_model` is the pure part (control values in, data drawn out);
:func:`lspb_explorer` builds the controls and the view around it.
"""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np

from .. import planning
from ..chapter import EXAMPLE_7_1
from ..planning import SERVO_PERIOD, InfeasibleTrajectoryError, LSPBTrajectory, Samples, cubic, lspb, quintic
from ..plotting import joint_colors
from ._view import Explorer, FigureView, error_html, nice_limits, slider_factory

__all__ = ["MAX_JOINTS", "OVERLAYS", "SCURVE_AVAILABLE", "LSPBData", "lspb_explorer", "lspb_model"]

#: The S-curve planner, where this version of the package has it (another change adds it).
_SCURVE: Callable[..., Any] | None = getattr(planning, "scurve", None)
SCURVE_AVAILABLE = _SCURVE is not None

#: The profiles the overlay toggle can draw beside the LSPB.
OVERLAYS = ("cubic", "quintic", "scurve")
_OVERLAY_STYLE = {"cubic": ":", "quintic": "-.", "scurve": "--"}
_OVERLAY_NAME = {"cubic": "cubic", "quintic": "quintic", "scurve": "S-curve"}

MAX_JOINTS = 4
# Example 7.1's two joints, then two more moves for the joint-count slider.
_DEFAULT_MOVES = (*zip(EXAMPLE_7_1["q0"], EXAMPLE_7_1["qf"], strict=True), (0.0, 45.0), (-30.0, 60.0))
# An acceleration no real move can use: the planner's error for it carries each joint's bound.
_PROBE_ACC = 1e-9


@dataclass(frozen=True)
class LSPBData:
    """What the LSPB explorer draws for one setting of its controls (degrees and seconds).

    ``bound`` is the smallest ``|θ̈|`` the planner accepts for this move and
    t_f (eq. 7.6, the largest over the joints, which is ``bound_joint``);
    the LSPB fields are None and ``error`` holds the planner's message when
    ``acc`` is below it. ``triangular`` marks the joints whose two blends
    meet (t_b = t_f / 2: no cruise). ``overlays`` maps an overlay's name to
    its samples, or to the message of the planner that refused it.
    """

    q0: np.ndarray
    qf: np.ndarray
    tf: float
    acc: float
    bound: float
    bound_joint: int
    trajectory: LSPBTrajectory | None
    samples: Samples | None
    error: str | None
    overlays: dict[str, Samples | str] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return self.trajectory is not None

    @property
    def tb(self) -> np.ndarray | None:
        return None if self.trajectory is None else self.trajectory.tb

    @property
    def v_max(self) -> np.ndarray | None:
        """Signed cruise velocity per joint (deg/s)."""
        return None if self.trajectory is None else self.trajectory.v_max

    @property
    def triangular(self) -> np.ndarray | None:
        if self.trajectory is None:
            return None
        moving = self.q0 != self.qf
        return moving & np.isclose(self.trajectory.tb, 0.5 * self.tf, rtol=1e-6, atol=0.0)


def acceleration_bound(q0: np.ndarray, qf: np.ndarray, tf: float) -> tuple[float, int]:
    """The smallest feasible |θ̈| for the move, and the joint that sets it, as the planner reports it.

    Each joint is planned alone with an acceleration too small for any
    move; the planner's :class:`InfeasibleTrajectoryError` then carries that
    joint's bound. So the bound drawn is the bound the planner enforces.
    """
    bounds = np.zeros(q0.size)
    for j in range(q0.size):
        try:
            lspb(q0[j], qf[j], tf=tf, acc=_PROBE_ACC)
        except InfeasibleTrajectoryError as exc:
            bounds[j] = exc.bound
    joint = int(np.argmax(bounds))
    return float(bounds[joint]), joint


def _overlay(name: str, q0: np.ndarray, qf: np.ndarray, tf: float, acc: float, jerk: float) -> Samples | str:
    try:
        if name == "cubic":
            return cubic(q0, qf, tf).sample(SERVO_PERIOD)
        if name == "quintic":
            return quintic(q0, qf, tf).sample(SERVO_PERIOD)
        if _SCURVE is None:
            return "no S-curve planner in this version of robotraj_gym.planning"
        # the S-curve may cruise as fast as the triangle would (2 |D| / tf); still joints get any positive limit
        dist = np.abs(qf - q0)
        speed = np.where(dist > 0, 2.0 * dist / tf, 1.0)
        traj = _SCURVE(q0, qf, v_max=speed, acc=acc, jerk=jerk, tf=tf)
        return traj.sample(SERVO_PERIOD)
    except ValueError as exc:  # InfeasibleTrajectoryError and the input checks
        return str(exc)


def lspb_model(
    q0: Sequence[float],
    qf: Sequence[float],
    tf: float,
    acc: float,
    *,
    overlays: Sequence[str] = (),
    jerk: float | None = None,
) -> LSPBData:
    """Plan the LSPB for these control values (degrees, seconds) and everything the explorer draws.

    ``overlays`` names profiles of :data:`OVERLAYS` to plan for the same
    move and ``tf``; ``jerk`` is the S-curve's jerk limit (deg/s³, default
    ten times ``acc``).
    """
    q0_arr, qf_arr = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
    tf, acc = float(tf), float(acc)
    bound, bound_joint = acceleration_bound(q0_arr, qf_arr, tf)
    trajectory: LSPBTrajectory | None = None
    samples: Samples | None = None
    error: str | None = None
    try:
        trajectory = lspb(q0_arr, qf_arr, tf=tf, acc=acc)
        samples = trajectory.sample(SERVO_PERIOD)
    except ValueError as exc:
        error = str(exc)
    jerk_limit = 10.0 * acc if jerk is None else float(jerk)
    planned = {name: _overlay(name, q0_arr, qf_arr, tf, acc, jerk_limit) for name in overlays}
    return LSPBData(q0_arr, qf_arr, tf, acc, bound, bound_joint, trajectory, samples, error, planned)


# ------------------------------------------------------------------ view
def bound_bar_html(bound: float, acc: float, low: float, high: float, width_px: int = 330) -> str:
    """The acceleration slider's range as a bar: red below the feasibility bound, green above, a tick at |θ̈|."""
    span = high - low

    def at(x: float) -> float:
        return 100.0 * min(max((x - low) / span, 0.0), 1.0)

    b, a = at(bound), at(acc)
    ok = acc >= bound
    return (
        f'<div style="margin-left:118px;width:{width_px}px;font-size:11px">'
        f'<div style="position:relative;height:8px;border-radius:3px;background:linear-gradient(to right,'
        f'#f3b6b0 0%,#f3b6b0 {b:.2f}%,#b9e0bb {b:.2f}%,#b9e0bb 100%)">'
        f'<div style="position:absolute;left:{b:.2f}%;top:-3px;width:2px;height:14px;background:#b00020"></div>'
        f'<div style="position:absolute;left:{a:.2f}%;top:-2px;width:4px;height:12px;margin-left:-2px;'
        f'background:{"#1b5e20" if ok else "#b00020"}"></div></div>'
        f"<div>feasible for |θ̈| ≥ <b>{bound:.1f}</b> °/s² = 4|Δθ|/t_f² (eq. 7.6)</div></div>"
    )


def _numbers_html(data: LSPBData) -> str:
    if data.trajectory is None:
        return error_html(data.error)
    tri = data.triangular if data.triangular is not None else np.zeros(data.q0.size, dtype=bool)
    rows = "".join(
        f"<tr><td>θ{j + 1}</td><td>{data.q0[j]:.1f} → {data.qf[j]:.1f}°</td>"
        f"<td>t_b = {data.trajectory.tb[j]:.3f} s</td><td>θ̇max = {data.trajectory.v_max[j]:.1f} °/s</td>"
        f"<td>{'triangular (t_b = t_f/2)' if tri[j] else ''}</td></tr>"
        for j in range(data.q0.size)
    )
    return f'<table style="font-family:monospace;font-size:12px">{rows}</table>'


def lspb_limits(data: LSPBData) -> dict[str, tuple[float, float]]:
    """The explorer's axis limits, set from the move and the controls (not from the curves), in steps.

    Velocities stay within the triangle's peak 2 |Δθ| / t_f (the LSPB's
    cruise at the bound, above the quintic's 1.875 and the cubic's 1.5);
    accelerations within |θ̈|, the bound and the polynomials' peaks (6 and
    5.77 ``|Δθ|`` / t_f²). Limits that move in steps let the view keep its
    background while the ``|θ̈|`` slider moves.
    """
    delta = data.qf - data.q0
    cruise = 2.0 * delta / data.tf
    peak = max(data.acc, data.bound)
    if any(name in data.overlays for name in ("cubic", "quintic")):
        peak = max(peak, 6.0 * float(np.abs(delta).max()) / data.tf**2)
    return {
        "t": (0.0, float(np.ceil(data.tf / 0.25 - 1e-9) * 0.25)),
        "q": nice_limits(float(min(data.q0.min(), data.qf.min())), float(max(data.q0.max(), data.qf.max()))),
        "v": nice_limits(min(0.0, float(cruise.min())), max(0.0, float(cruise.max()))),
        "a": nice_limits(-peak, peak),
    }


class _LSPBView:
    def __init__(self) -> None:
        self.view = FigureView((7.6, 6.4))
        axes = self.view.figure.subplots(3, 1, sharex=True)
        self.ax_q, self.ax_v, self.ax_a = axes
        for ax, label in zip(axes, ("position (°)", "velocity (°/s)", "acceleration (°/s²)"), strict=True):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        self.ax_a.set_xlabel("time (s)")
        self.numbers = w.HTML()

    def draw(self, data: LSPBData) -> None:
        v = self.view
        v.forget()
        colors = joint_colors(data.q0.size)
        if data.samples is not None and data.trajectory is not None:
            self._draw_lspb(data, colors)
        else:
            message = textwrap.fill(f"infeasible: {data.error}", 80)
            v.text(0.5, 0.5, message, self.ax_q.transAxes, ha="center", va="center", color="#b00020", size=9)
        self._draw_overlays(data, colors)
        self._draw_bound(data)
        limits = lspb_limits(data)
        self.ax_q.set_xlim(*limits["t"])
        for ax, name in ((self.ax_q, "q"), (self.ax_v, "v"), (self.ax_a, "a")):
            ax.set_ylim(*limits[name])
        v.legend(self.ax_q, loc="best", fontsize="x-small", ncol=2)
        v.legend(self.ax_v, loc="upper right", fontsize="x-small")
        v.legend(self.ax_a, loc="upper right", fontsize="x-small")
        title = f"LSPB, |θ̈| = {data.acc:.1f} °/s², t_f = {data.tf:.2f} s"
        v.title(title if data.feasible else title + ": infeasible")
        self.numbers.value = _numbers_html(data)
        v.show()

    def _draw_lspb(self, data: LSPBData, colors: list[Any]) -> None:
        v, s, traj = self.view, data.samples, data.trajectory
        assert s is not None and traj is not None
        joints = range(data.q0.size)
        # the blends shaded as plotting.shade_blends does, with bands made once (axvspan per update is slow)
        intervals = traj.facts.get("blend_intervals")
        if intervals is not None:
            for ax in (self.ax_q, self.ax_v, self.ax_a):
                for j in joints:
                    for k, (start, end) in enumerate(intervals[:, :, j]):
                        if end > start:
                            v.span(ax, (j, k), start, end, color=colors[j], alpha=0.12)
        for j in joints:
            c = colors[j]
            v.line(self.ax_q, ("lspb", j), s.t, s.q[:, j], color=c, lw=2, label=f"θ{j + 1} LSPB")
            v.line(self.ax_v, ("lspb", j), s.t, s.qd[:, j], color=c, lw=2)
            v.line(self.ax_a, ("lspb", j), s.t, s.qdd[:, j], color=c, lw=2)
            if data.q0[j] == data.qf[j]:
                continue
            tb, vmax = traj.tb[j], traj.v_max[j]
            for ax in (self.ax_q, self.ax_v, self.ax_a):
                v.vline(ax, ("tb", j), tb, color=c, lw=0.8, ls=":")
                v.vline(ax, ("tf-tb", j), data.tf - tb, color=c, lw=0.8, ls=":")
            v.hline(self.ax_v, ("vmax", j), vmax, color=c, lw=0.8, ls="--", label=f"θ̇max,{j + 1}")
            # the cruise speeds stacked in the panel's top left corner (beside their lines they overlap)
            v.text(
                0.01,
                0.97,
                f"θ̇max,{j + 1} = {vmax:.1f} °/s",
                self.ax_v.transAxes,
                color=c,
                va="top",
                offset=(0.0, -9.0 * j),
            )
            v.text(tb, 0.0, f"t_b = {tb:.3f} s", self.ax_v.transData, color=c, offset=(3.0, 3.0 + 12.0 * j))

    def _draw_overlays(self, data: LSPBData, colors: list[Any]) -> None:
        v = self.view
        for name, result in data.overlays.items():
            if isinstance(result, str):
                y = 0.02 + 0.08 * OVERLAYS.index(name)
                v.text(0.01, y, f"{_OVERLAY_NAME[name]}: {result[:90]}", self.ax_q.transAxes, color="0.35")
                continue
            for j in range(data.q0.size):
                style = {"color": colors[j], "lw": 1.2, "ls": _OVERLAY_STYLE[name], "alpha": 0.85}
                label = f"θ{j + 1} {_OVERLAY_NAME[name]}"
                v.line(self.ax_q, (name, j), result.t, result.q[:, j], label=label, **style)
                v.line(self.ax_v, (name, j), result.t, result.qd[:, j], **style)
                v.line(self.ax_a, (name, j), result.t, result.qdd[:, j], **style)

    def _draw_bound(self, data: LSPBData) -> None:
        v, ax = self.view, self.ax_a
        label = f"bound 4|Δθ{data.bound_joint + 1}|/t_f²"
        v.hline(ax, "bound", data.bound, color="#b00020", lw=1.0, ls="--", label=label)
        v.hline(ax, "-bound", -data.bound, color="#b00020", lw=1.0, ls="--")
        v.hline(ax, "acc", data.acc, color="k", lw=0.8, ls=":", label="|θ̈| of the slider")
        v.hline(ax, "-acc", -data.acc, color="k", lw=0.8, ls=":")
        # the numbers beside the negative lines: the larger below its line, the smaller above, so they never overlap
        low, high = sorted([(data.bound, "#b00020", "bound"), (data.acc, "k", "|θ̈|")])
        for (value, color, name), above in ((low, True), (high, False)):
            v.text(
                0.01,
                -value,
                f"{name} = {value:.1f} °/s²",
                ax.get_yaxis_transform(),
                color=color,
                va="bottom" if above else "top",
                offset=(0.0, 1.0 if above else -1.0),
            )


class LSPBExplorer(Explorer):
    """The widget :func:`lspb_explorer` returns; ``controls`` are its sliders, ``result`` an :class:`LSPBData`."""

    def __init__(self, moves: Sequence[tuple[float, float]], joints: int, tf: float, acc: float) -> None:
        self._moves = [list(m) for m in moves]
        style = {"description_width": "110px"}
        slider = slider_factory("110px", "520px", lambda step: ".1f")

        self.joint_count = w.IntSlider(value=joints, min=1, max=MAX_JOINTS, description="joints", style=style)
        self.joint = w.ToggleButtons(
            options=self._joint_options(joints), value=0, description="edit joint", style=style
        )
        self.theta_i = slider("θ_i (°)", self._moves[0][0], -180.0, 180.0, 1.0)
        self.theta_f = slider("θ_f (°)", self._moves[0][1], -180.0, 180.0, 1.0)
        tf_slider = slider("t_f (s)", tf, 0.2, 5.0, 0.05)
        self.acc = slider("|θ̈| (°/s²)", acc, 10.0, 1000.0, 1.0)
        self.bound_bar = w.HTML()
        self.to_bound = w.Button(
            description="|θ̈| = bound (triangular)",
            layout=w.Layout(width="220px"),
            tooltip="set the acceleration to the smallest feasible value",
        )
        self.to_bound.on_click(self._set_to_bound)
        self.overlays = w.SelectMultiple(
            options=self._overlay_options(), value=(), description="overlay", rows=3, style=style
        )
        self.jerk = slider("S-curve jerk (°/s³)", 10.0 * acc, 100.0, 20000.0, 50.0)
        self.jerk.disabled = not SCURVE_AVAILABLE
        if not SCURVE_AVAILABLE:
            self.jerk.description_tooltip = "robotraj_gym.planning.scurve is not available"
        self._view = _LSPBView()
        controls = {"tf": tf_slider, "acc": self.acc, "overlays": self.overlays, "jerk": self.jerk}
        rows = [
            w.HBox([self.joint_count, self.joint]),
            self.theta_i,
            self.theta_f,
            tf_slider,
            self.acc,
            self.bound_bar,
            w.HBox([self.to_bound, self.overlays]),
            self.jerk,
            self._view.numbers,
            self._view.view.image,
        ]
        super().__init__(controls, self._run_model, self._draw, rows, self._view.view)
        self._syncing = False
        self.theta_i.observe(self._theta_changed, names="value")
        self.theta_f.observe(self._theta_changed, names="value")
        self.joint.observe(self._joint_selected, names="value")
        self.joint_count.observe(self._count_changed, names="value")
        self.refresh()

    @staticmethod
    def _joint_options(n: int) -> list[tuple[str, int]]:
        return [(f"θ{j + 1}", j) for j in range(n)]

    @staticmethod
    def _overlay_options() -> list[tuple[str, str]]:
        return [
            (_OVERLAY_NAME[name] + ("" if name != "scurve" or SCURVE_AVAILABLE else " (not available)"), name)
            for name in OVERLAYS
        ]

    def values(self) -> dict[str, Any]:
        n = self.joint_count.value
        values = super().values()
        values["overlays"] = tuple(o for o in values["overlays"] if o != "scurve" or SCURVE_AVAILABLE)
        return {"q0": [m[0] for m in self._moves[:n]], "qf": [m[1] for m in self._moves[:n]], **values}

    def _run_model(self, **values: Any) -> LSPBData:
        return lspb_model(**values)

    def _draw(self, data: LSPBData) -> None:
        self.bound_bar.value = bound_bar_html(data.bound, data.acc, self.acc.min, self.acc.max)
        self._view.draw(data)

    def set_move(self, joint: int, theta_i: float, theta_f: float) -> None:
        """Set joint ``joint``'s θ_i and θ_f (degrees) as the sliders would, and redraw once."""
        self._moves[joint] = [float(theta_i), float(theta_f)]
        if self.joint.value == joint:
            self._syncing = True
            self.theta_i.value, self.theta_f.value = theta_i, theta_f
            self._syncing = False
        self.refresh()

    def _theta_changed(self, _change: Any) -> None:
        if self._syncing:
            return
        self._moves[self.joint.value] = [self.theta_i.value, self.theta_f.value]
        self.refresh()

    def _joint_selected(self, _change: Any) -> None:
        self._syncing = True
        self.theta_i.value, self.theta_f.value = self._moves[self.joint.value]
        self._syncing = False

    def _count_changed(self, _change: Any) -> None:
        n = self.joint_count.value
        self._syncing = True
        if self.joint.value >= n:
            self.joint.value = 0
        self.joint.options = self._joint_options(n)
        self._syncing = False
        self._joint_selected(None)
        self.refresh()

    def _set_to_bound(self, _button: Any = None) -> None:
        if self.result is not None:
            self.acc.value = self.result.bound


def lspb_explorer(
    moves: Sequence[tuple[float, float]] | None = None, *, joints: int = 2, tf: float = 1.5, acc: float = 200.0
) -> LSPBExplorer:
    """Sliders for θ_i, θ_f, t_f, ``|θ̈|`` and the joint count over a live LSPB (Example 7.1 to start with).

    ``moves`` are (θ_i, θ_f) per joint in degrees (up to :data:`MAX_JOINTS`;
    Example 7.1's two joints and two more by default), ``joints`` how many
    are shown at first. Set a control's ``value`` from code to move it;
    ``result`` is the :class:`LSPBData` drawn.
    """
    given = [(float(a), float(b)) for a, b in (moves or ())]
    table = given + list(_DEFAULT_MOVES[len(given) :])
    if len(table) > MAX_JOINTS:
        raise ValueError(f"moves has {len(table)} entries; the explorer shows at most {MAX_JOINTS} joints")
    if not 1 <= joints <= MAX_JOINTS:
        raise ValueError(f"joints must be in 1..{MAX_JOINTS}, got {joints}")
    return LSPBExplorer(table, joints, tf, acc)
