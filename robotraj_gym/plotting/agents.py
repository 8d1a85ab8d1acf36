"""Figures of trained agents: the learning curve and held-out episodes side by side.

Both draw from data they are given: the curve rows that
:func:`robotraj_gym.rl.train` measures, and the episodes (rendered frames and
their outcome) that :func:`robotraj_gym.apps.agent_demo.agent_demo` plays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = ["episode_verdict", "plot_agent_episodes", "plot_learning_curve"]


def plot_learning_curve(rows: Sequence[dict], title: str) -> Figure:
    """Held-out success and collision rates (left axis) and mean return (right) against training steps.

    ``rows`` are dicts with ``timesteps``, ``success_rate``, ``collision_rate``
    and ``mean_return`` (the rows of ``curve.csv``).
    """
    steps = [r["timesteps"] for r in rows]
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(steps, [100 * r["success_rate"] for r in rows], "o-", color="C2", label="success (%)")
    ax.plot(steps, [100 * r["collision_rate"] for r in rows], "s--", color="C3", label="collisions (%)")
    ax.set_ylim(-2, 102)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("% of held-out episodes")
    ax.grid(True, alpha=0.3)
    twin = ax.twinx()
    twin.plot(steps, [r["mean_return"] for r in rows], color="C0", alpha=0.6, label="mean return")
    twin.set_ylabel("mean return")
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [str(line.get_label()) for line in lines], loc="lower right")
    ax.set_title(title)
    return fig


def episode_verdict(summary: dict) -> str:
    """One episode's outcome in a few words (``success``, ``collision``, ``infeasible``, ``duration``)."""
    if summary["infeasible"]:
        return "infeasible plan"
    word = "success" if summary["success"] else ("collision" if summary["collision"] else "missed the goal")
    return f"{word}, {summary['duration']:.2f} s"


def plot_agent_episodes(episodes: Sequence, title: str) -> Figure:
    """One row per episode: the straight move's frame beside the learned one, captioned with the outcome.

    Each episode has ``seed``, ``straight_frame``, ``learned_frame`` (RGB
    arrays) and the outcome dicts ``straight`` and ``learned``.
    """
    rows = len(episodes)
    fig = Figure(figsize=(8.0, 3.1 * rows + 0.6), layout="constrained")
    axes = np.atleast_2d(fig.subplots(rows, 2))
    for row, ep in zip(axes, episodes, strict=False):
        for ax, frame, label, s in (
            (row[0], ep.straight_frame, "straight", ep.straight),
            (row[1], ep.learned_frame, "learned", ep.learned),
        ):
            ax.imshow(frame)
            ax.set_xticks([])
            ax.set_yticks([])
            color = "C2" if s["success"] else "C3"
            ax.set_title(f"seed {ep.seed} - {label}: {episode_verdict(s)}", fontsize=9, color=color)
    fig.suptitle(title, fontsize=11)
    return fig
