"""Demos on the simulated arms: what ``robotraj demo example-7.1`` and ``robotraj figure 7.10`` run.

* :func:`example_7_1`: the chapter's Example 7.1 planned with :func:`lspb`
  (degrees turned into radians) and executed on the simulated 2R arm; it
  prints the blend times, peak velocities and the tracking error, and
  writes a figure of desired against measured joints (a GIF and the
  PyBullet window on request).
* :func:`figure_7_10_runs`: the two moves of Fig. 7.10, a straight
  joint-space LSPB that hits an obstacle and a via-point LSPB around it,
  both executed; :func:`robotraj_gym.plotting.chapter_sim.plot_fig_7_10` draws them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..chapter import EXAMPLE_7_1, FIG_7_10
from ..planning import LSPBTrajectory, Trajectory, lspb, lspb_via
from ..plotting.chapter_sim import plot_tracking
from ..sim import ExecutionLog, Simulator, check_gui
from ..sim.render import default_camera

__all__ = ["DEMOS", "DemoResult", "Fig710Runs", "example_7_1", "figure_7_10_runs", "plan_example_7_1", "run_demo"]

# How long the GUI window stays open after the motion (s), so it can be seen.
_GUI_LINGER = 2.0


def plan_example_7_1() -> LSPBTrajectory:
    """Example 7.1 as an LSPB in radians (the chapter's numbers are degrees)."""
    rad = np.radians
    return lspb(rad(EXAMPLE_7_1["q0"]), rad(EXAMPLE_7_1["qf"]), tf=EXAMPLE_7_1["tf"], acc=rad(EXAMPLE_7_1["acc"]))


@dataclass(frozen=True)
class DemoResult:
    """What a demo did: its plan, the run's log, and the files it wrote."""

    trajectory: Trajectory
    log: ExecutionLog
    figure: Path | None
    gif: Path | None


def _report_example_7_1(traj: LSPBTrajectory, log: ExecutionLog) -> list[str]:
    deg = np.degrees
    acc, tf = EXAMPLE_7_1["acc"], EXAMPLE_7_1["tf"]
    lines = [f"Example 7.1 (LSPB, |acc| = {acc:g} deg/s^2, tf = {tf:g} s) on the simulated 2R arm"]
    for j, name in enumerate(log.joint_names):
        lines.append(
            f"  {name}: tb = {traj.tb[j]:.3f} s, vmax = {deg(traj.v_max[j]):.1f} deg/s, "
            f"tracking error RMS {deg(log.rms_error[j]):.4f} deg, max {deg(log.max_error[j]):.4f} deg"
        )
    lines.append(
        f"  {log.ticks} servo ticks of {log.servo_dt * 1e3:g} ms, simulated in {log.wall_time * 1e3:.1f} ms "
        f"({log.realtime_factor:.0f}x real time)"
    )
    return lines


def _show_in_gui(traj: Trajectory) -> None:
    with Simulator("planar2r", mode="gui") as gui:
        cam = default_camera(gui)
        gui.client.resetDebugVisualizerCamera(cam.distance, cam.yaw, cam.pitch, list(cam.target))
        gui.execute(traj)
        time.sleep(_GUI_LINGER)


def example_7_1(out=None, gif=None, gui: bool = False, *, echo: Callable[[str], None] = print) -> DemoResult:
    """Plan Example 7.1, execute it on the simulated 2R arm, report, and write the figure.

    ``out`` is the figure's path (PNG, or any suffix matplotlib knows; None:
    no figure), ``gif`` an optional GIF of the run, ``gui`` also shows the
    run in PyBullet's window (needs a display). The log and the figure come
    from a headless run, so they are the same with and without the GUI.
    """
    if gui:
        check_gui()  # fail before the work, not after it
    traj = plan_example_7_1()
    with Simulator("planar2r") as sim:
        log = sim.execute(traj)
        gif_path = None
        if gif is not None:
            gif_path = Path(gif)
            sim.record(traj, gif_path)
    for line in _report_example_7_1(traj, log):
        echo(line)
    figure_path = None
    if out is not None:
        figure_path = Path(out)
        figure_path.parent.mkdir(parents=True, exist_ok=True)
        plot_tracking(log, title="Example 7.1 on the simulated 2R arm: desired vs measured").savefig(
            figure_path, dpi=120
        )
        echo(f"wrote {figure_path}")
    if gif_path is not None:
        echo(f"wrote {gif_path}")
    if gui:
        _show_in_gui(traj)
    return DemoResult(traj, log, figure_path, gif_path)


#: Demos by name, for ``robotraj demo NAME`` (later issues add more).
DEMOS: dict[str, Callable[..., DemoResult]] = {"example-7.1": example_7_1}


def run_demo(name: str, **options) -> DemoResult:
    """Run the demo ``name`` (see :data:`DEMOS`)."""
    if name not in DEMOS:
        raise ValueError(f"no demo named {name!r}; demos: {', '.join(DEMOS)}")
    return DEMOS[name](**options)


# ----------------------------------------------------------------- Fig. 7.10
@dataclass(frozen=True)
class Fig710Runs:
    """The two executed moves of Fig. 7.10 and what is needed to draw them."""

    straight: ExecutionLog
    via: ExecutionLog
    via_trajectory: Trajectory
    via_point: np.ndarray
    obstacle_center: np.ndarray
    obstacle_radius: float
    link_lengths: tuple


def _fig_7_10_plans() -> tuple[Trajectory, Trajectory]:
    rad = np.radians
    q0, qf, via = rad(FIG_7_10["q0"]), rad(FIG_7_10["qf"]), rad(FIG_7_10["via"])
    total = float(sum(FIG_7_10["durations"]))
    straight = lspb(q0, qf, tf=total, acc=rad(FIG_7_10["straight_acc"]))
    around = lspb_via(np.array([q0, via, qf]), durations=FIG_7_10["durations"], acc=rad(FIG_7_10["via_acc"]))
    return straight, around


def figure_7_10_runs() -> Fig710Runs:
    """Execute the straight and the via-point move of Fig. 7.10 next to the obstacle."""
    straight, around = _fig_7_10_plans()
    center = np.array(FIG_7_10["obstacle_center"], dtype=float)
    radius = float(FIG_7_10["obstacle_radius"])
    with Simulator("planar2r") as sim:
        sim.add_sphere([center[0], center[1], sim.arm.base_position[2]], radius)
        straight_log = sim.execute(straight)
        via_log = sim.execute(around)
        lengths = (sim.robot.l1, sim.robot.l2)
    return Fig710Runs(straight_log, via_log, around, np.radians(FIG_7_10["via"]), center, radius, lengths)
