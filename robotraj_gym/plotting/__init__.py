"""Plots of trajectories, simulator runs and agents (matplotlib lives here and in the application layer).

Every function draws from data it is given (trajectories, execution logs,
plan comparisons, curve rows) and returns a plain
:class:`matplotlib.figure.Figure` built without pyplot, so it draws headless
(Agg) in scripts and CI and renders inline in notebooks. Nothing here runs
the simulator or builds a robot: the named chapter figures of
``robotraj figure NAME`` are put together in :mod:`robotraj_gym.apps.figures`.
"""

from .scurve_plot import acceleration_jumps, plot_lspb_vs_scurve
from .trajectory_plot import joint_colors, plot_trajectory, shade_blends

__all__ = ["acceleration_jumps", "joint_colors", "plot_lspb_vs_scurve", "plot_trajectory", "shade_blends"]
