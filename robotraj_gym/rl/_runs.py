"""What both training engines write and share: the run's result, the env factory, curve.csv.

Its own module so that the sb3 trainer (:mod:`.train`) and the RLlib one
(:mod:`.rllib_engine`) use it without importing each other.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym

from .. import envs as _envs  # noqa: F401 - registers the RoboTraj/... ids (also in a fresh worker process)

__all__ = ["TrainResult", "make_env_factory", "write_curve_csv"]


def make_env_factory(env_id: str, env_kwargs: dict):
    """A picklable zero-argument env constructor (SubprocVecEnv sends it to workers)."""
    return _EnvFactory(env_id, dict(env_kwargs))


@dataclass(frozen=True)
class _EnvFactory:
    env_id: str
    env_kwargs: dict

    def __call__(self):
        return gym.make(self.env_id, **self.env_kwargs)


@dataclass(frozen=True)
class TrainResult:
    out: Path
    model_path: Path
    config_path: Path
    curve_csv: Path
    final_success: float
    wall_seconds: float
    curve: tuple = ()  # the curve.csv rows (dicts), for plotting.agents.plot_learning_curve
    curve_png: Path | None = None  # written by apps.training.train (robotraj train)


def write_curve_csv(rows: list, csv_path: Path) -> None:
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
