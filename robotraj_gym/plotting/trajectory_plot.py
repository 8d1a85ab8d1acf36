"""Position, velocity and acceleration of a trajectory, stacked (the chapter's Fig. 7.8 layout)."""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from ..planning import SERVO_PERIOD, Trajectory

__all__ = ["UNIT_LABELS", "joint_colors", "plot_trajectory", "shade_blends"]

#: Axis labels per unit name, for position, velocity and acceleration.
UNIT_LABELS = {
    "deg": ("deg", "deg/s", "deg/s²"),
    "rad": ("rad", "rad/s", "rad/s²"),
    "m": ("m", "m/s", "m/s²"),
    None: ("", "1/s", "1/s²"),
}

_QUANTITIES = ("position", "velocity", "acceleration")


def joint_colors(n: int) -> list:
    """One colour per joint from matplotlib's default cycle."""
    cycle = ["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9"]
    return [cycle[j % len(cycle)] for j in range(n)]


def shade_blends(ax, traj: Trajectory, joints: Sequence[int], colors: Sequence) -> bool:
    """Shade the parabolic blends of an LSPB trajectory on ``ax``.

    Uses the planner's ``blend_intervals`` fact (``(b, 2, n)``: start and end
    of every blend of every joint); returns False when it has none.
    """
    intervals = traj.facts.get("blend_intervals")
    if intervals is None:
        return False
    for j, color in zip(joints, colors, strict=False):
        for start, end in intervals[:, :, j]:
            if end > start:
                ax.axvspan(start, end, color=color, alpha=0.12, lw=0)
    return True


def plot_trajectory(
    traj: Trajectory,
    dt: float = SERVO_PERIOD,
    *,
    joints: Sequence[int] | None = None,
    labels: Sequence[str] | None = None,
    unit: str | None = "rad",
    title: str | None = None,
    shade: bool = True,
    quantities: Sequence[str] = _QUANTITIES,
    fig: Figure | None = None,
) -> Figure:
    """Stack position, velocity and acceleration of ``traj`` over time.

    Parameters
    ----------
    traj : Trajectory
        Any planner's output.
    dt : float
        Sampling period of the plotted curves (the servo period by default,
        so the plot shows exactly the setpoints a controller would send).
    joints : sequence of int, optional
        Which joints to draw (all by default).
    labels : sequence of str, optional
        Legend names per drawn joint (``θ1``, ``θ2``, ... by default).
    unit : {"rad", "deg", "m", None}
        Unit of the position, used in the axis labels.
    shade : bool
        Shade the parabolic blends when the trajectory is an LSPB.
    quantities : sequence of str
        Subset and order of ``"position"``, ``"velocity"``, ``"acceleration"``.

    Returns
    -------
    matplotlib.figure.Figure
        A new figure; no pyplot state is touched, so this works headless and
        inside notebooks alike.
    """
    joints = list(range(traj.n_joints)) if joints is None else list(joints)
    labels = [f"θ{j + 1}" for j in joints] if labels is None else list(labels)
    if len(labels) != len(joints):
        raise ValueError(f"labels has {len(labels)} entries for {len(joints)} joints")
    unknown = set(quantities) - set(_QUANTITIES)
    if unknown:
        raise ValueError(f"unknown quantities {sorted(unknown)}; choose from {_QUANTITIES}")
    units = dict(zip(_QUANTITIES, UNIT_LABELS.get(unit, (unit, f"{unit}/s", f"{unit}/s²")), strict=False))
    samples = traj.sample(dt)
    data = {"position": samples.q, "velocity": samples.qd, "acceleration": samples.qdd}
    fig = fig or Figure(figsize=(7.0, 2.3 * len(quantities) + 0.6), layout="constrained")
    axes = fig.subplots(len(quantities), 1, sharex=True, squeeze=False)[:, 0]
    colors = joint_colors(len(joints))
    for ax, quantity in zip(axes, quantities, strict=False):
        values = data[quantity]
        # Acceleration is piecewise constant for LSPB; steps show its jumps honestly.
        for j, label, color in zip(joints, labels, colors, strict=False):
            ax.plot(samples.t, values[:, j], color=color, label=label)
        if shade:
            shade_blends(ax, traj, joints, colors)
        suffix = f" ({units[quantity]})" if units[quantity] else ""
        ax.set_ylabel(f"{quantity}{suffix}")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig
