"""The chapter's figures by name, for ``robotraj figure NAME`` and the notebooks.

Each entry computes what its figure shows (a plan, a robot's comparison of
two plans, two executed moves on the simulator) and hands it to a drawing
function of :mod:`robotraj_gym.plotting`. Figures are plain
:class:`matplotlib.figure.Figure` objects; nothing is shown.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..chapter import FIG_7_2, FIG_7_3, FIG_7_4
from ..planning import compare_joint_cartesian, lspb, scurve
from ..plotting import chapter_cartesian, chapter_lspb, chapter_sim, chapter_via, plot_lspb_vs_scurve
from ..robots import Planar2R
from .sim_demo import figure_7_10_runs

__all__ = ["UnknownFigureError", "figure", "hazard_case", "list_figures", "save_figure"]


class UnknownFigureError(KeyError):
    """A figure name that is not in the catalogue; the message lists the known ones."""

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.args[0]


def hazard_case(case) -> tuple[Planar2R, dict]:
    """The 2R arm and the ``compare_joint_cartesian`` arguments of one of
    the chapter constants ``FIG_7_2``, ``FIG_7_3``, ``FIG_7_4``."""
    limits = case["joint_limits_deg"]
    robot = Planar2R(case["l1"], case["l2"], joint_limits=None if limits is None else np.radians(limits))
    kwargs = {"tf": case["tf"], "acc": case["acc"], "elbow": case["elbow"]}
    return robot, {"pose0": case["start"], "pose1": case["goal"], **kwargs}


def _hazard(case, number: str, what: str) -> Callable[[], Figure]:
    def draw() -> Figure:
        robot, args = hazard_case(case)
        comparison = compare_joint_cartesian(robot, args.pop("pose0"), args.pop("pose1"), **args)
        return chapter_cartesian.plot_hazard(robot, comparison, case, number, what)

    return draw


def _fig_7_10() -> Figure:
    return chapter_sim.plot_fig_7_10(figure_7_10_runs())


# The S-curve figure's move: long enough that the S-curve reaches every limit, so all
# seven phases show (T_j = T_c = T_v = 0.25 s); LSPB takes the same v_max and acc.
SCURVE_MOVE = {"q0": 0.0, "qf": 1.0, "v_max": 1.0, "acc": 2.0, "jerk": 8.0}


def _scurve_figure() -> Figure:
    m = SCURVE_MOVE
    trapezoid = lspb(m["q0"], m["qf"], acc=m["acc"], v_max=m["v_max"])
    s_curve = scurve(m["q0"], m["qf"], v_max=m["v_max"], acc=m["acc"], jerk=m["jerk"])
    return plot_lspb_vs_scurve(
        trapezoid,
        s_curve,
        jerk_limit=m["jerk"],
        title=(
            f"LSPB vs jerk-limited S-curve, {m['q0']:g} → {m['qf']:g} rad: v_max = {m['v_max']:g} rad/s, "
            f"acc = {m['acc']:g} rad/s², jerk = {m['jerk']:g} rad/s³"
        ),
    )


@dataclass(frozen=True)
class _Entry:
    name: str
    description: str
    draw: Callable[[], Figure]
    aliases: tuple = ()


# In chapter order (Example 7.1 is Fig. 7.9).
_CATALOGUE = (
    _Entry(
        "7.1", "a path A -> B -> C: tool poses (points with orientation), timed with LSPB", chapter_cartesian.fig_7_1
    ),
    _Entry(
        "7.2",
        "a straight line near a singularity of the 2R arm: joint speed spike",
        _hazard(FIG_7_2, "7.2", "a Cartesian path close to a singularity"),
    ),
    _Entry(
        "7.3",
        "a straight line that leaves the 2R arm's workspace",
        _hazard(FIG_7_3, "7.3", "a Cartesian path whose intermediate points are outside the workspace"),
    ),
    _Entry(
        "7.4",
        "a straight line that needs the 2R arm to change configuration",
        _hazard(FIG_7_4, "7.4", "a Cartesian path that requires a configuration change"),
    ),
    _Entry(
        "7.5",
        "two cubic segments for one joint, the first ending at t = 5 s, with the acceleration jump marked",
        chapter_via.fig_7_5,
    ),
    _Entry(
        "7.6", "two LSPB profiles for the same distance and duration, different accelerations", chapter_lspb.fig_7_6
    ),
    _Entry("7.7", "blend time tb and halfway time th marked on one LSPB", chapter_lspb.fig_7_7),
    _Entry("7.8", "position, velocity and acceleration of one LSPB", chapter_lspb.fig_7_8),
    _Entry(
        "example-7.1",
        "Example 7.1: both joints of the 2R arm with tb and vmax (Fig. 7.9)",
        chapter_lspb.example_7_1,
        ("7.9",),
    ),
    _Entry("7.10", "via points steer the simulated 2R arm around an obstacle the straight move hits", _fig_7_10),
    _Entry("7.11", "a four-segment LSPB through via points B, C, D, with its blends marked", chapter_via.fig_7_11),
    # beyond the chapter
    _Entry(
        "scurve",
        "LSPB vs a jerk-limited S-curve on the same move: position, velocity, acceleration, jerk",
        _scurve_figure,
    ),
)
_BY_NAME = {key: entry for entry in _CATALOGUE for key in (entry.name, *entry.aliases)}


def list_figures() -> list[tuple[str, str]]:
    """(name, description) of every figure, without aliases, in chapter order."""
    return [(entry.name, entry.description) for entry in _CATALOGUE]


def figure(name: str) -> Figure:
    """Compute and draw the named figure and return it (nothing is shown or saved)."""
    try:
        entry = _BY_NAME[name]
    except KeyError:
        known = ", ".join(n for n, _ in list_figures())
        raise UnknownFigureError(f"no figure named {name!r}; known figures: {known}") from None
    return entry.draw()


def save_figure(name: str, path: str | Path, dpi: int = 120) -> Path:
    """Draw the named figure and write it to ``path`` (format from the suffix)."""
    path = Path(path)
    fig = figure(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path
