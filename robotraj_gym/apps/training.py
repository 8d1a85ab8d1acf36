"""``robotraj train``: train an agent (:func:`robotraj_gym.rl.train`) and draw its learning curve."""

from __future__ import annotations

import dataclasses

from ..plotting.agents import plot_learning_curve
from ..rl import TrainConfig, TrainResult
from ..rl import train as train_agent

__all__ = ["train"]


def train(config: TrainConfig) -> TrainResult:
    """Train as :func:`robotraj_gym.rl.train` does, then write ``curve.png`` beside ``curve.csv``."""
    result = train_agent(config)
    png = result.out / "curve.png"
    title = f"{config.algo.upper()} on {config.env_id} (seed {config.seed})"
    plot_learning_curve(result.curve, title).savefig(png, dpi=110)
    return dataclasses.replace(result, curve_png=png)
