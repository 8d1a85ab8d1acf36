"""``robotraj train``: train an agent (:func:`robotraj_gym.rl.train`, or RLlib's) and draw its learning curve."""

from __future__ import annotations

import dataclasses

from ..plotting.agents import plot_learning_curve
from ..rl import RllibConfigError, RllibSettings, TrainConfig, TrainResult, train_rllib
from ..rl import train as train_agent

__all__ = ["train"]


def train(config: TrainConfig, *, engine: str = "sb3", rllib: RllibSettings | None = None) -> TrainResult:
    """Train on ``engine`` ("sb3": :func:`robotraj_gym.rl.train`; "rllib": :func:`robotraj_gym.rl.train_rllib`
    with the ``rllib`` settings), then write ``curve.png`` beside ``curve.csv``."""
    if engine == "rllib":
        result = train_rllib(config, rllib)
    elif engine == "sb3":
        if rllib is not None:  # e.g. --ray-address without --engine rllib: it would be silently ignored
            raise RllibConfigError("Ray settings (--ray-address, --env-runners) need --engine rllib")
        result = train_agent(config)
    else:
        raise RllibConfigError(f"engine must be 'sb3' or 'rllib', got {engine!r}")
    png = result.out / "curve.png"
    on = " (RLlib)" if engine == "rllib" else ""
    title = f"{config.algo.upper()}{on} on {config.env_id} (seed {config.seed})"
    plot_learning_curve(result.curve, title).savefig(png, dpi=110)
    return dataclasses.replace(result, curve_png=png)
