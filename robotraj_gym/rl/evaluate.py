"""Evaluate a policy (a trained model or a baseline) on held-out seeds, with 95% intervals.

Every number describes a whole episode, however many steps it took
(``SequentialVia2R-v0`` runs one segment per step): success is the last
step's, a collision, an infeasible plan or an invalid action on any step
counts, the duration is the sum of the steps' durations and the tracking
error the RMS over the whole motion (each step's RMS weighted by its
duration).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import stats

from .config import TEST_SEED_BASE

if TYPE_CHECKING:
    import gymnasium as gym

__all__ = ["Episode", "Evaluation", "Metric", "held_out_seeds", "run_episodes", "summarise", "wilson_interval"]

#: A policy maps (observation, unwrapped env) to an action.
Policy = Callable[[np.ndarray, object], np.ndarray]


@dataclass(frozen=True)
class Episode:
    """One episode's outcome, over all its steps (see the module docstring)."""

    seed: int
    success: bool
    collision: bool
    infeasible: bool
    invalid: bool
    duration: float
    tracking_rms: float
    episode_return: float
    steps: int


@dataclass(frozen=True)
class Metric:
    mean: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.mean:.3g} [{self.low:.3g}, {self.high:.3g}]"


@dataclass(frozen=True)
class Evaluation:
    name: str
    env_id: str
    episodes: int
    seeds: tuple[int, int]  # first and last seed
    success: Metric
    collision: Metric
    duration: Metric
    tracking_rms: Metric
    episode_return: Metric

    def to_json(self) -> dict:
        return asdict(self)

    def markdown(self) -> str:
        rows = [
            "| policy | env | episodes | success | collisions | duration (s) | tracking RMS (rad) | return |",
            "|---|---|---:|---|---|---|---|---|",
            f"| {self.name} | {self.env_id} | {self.episodes} | {_pct(self.success)} | {_pct(self.collision)} | "
            f"{self.duration} | {self.tracking_rms} | {self.episode_return} |",
        ]
        return "\n".join(rows)

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=2)


def _pct(m: Metric) -> str:
    return f"{100 * m.mean:.0f}% [{100 * m.low:.0f}, {100 * m.high:.0f}]"


def held_out_seeds(seed: int, episodes: int) -> list[int]:
    """Seeds `robotraj evaluate --seed S` uses: never used in training (see config)."""
    start = TEST_SEED_BASE + 10_000 * int(seed)
    return list(range(start, start + int(episodes)))


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a proportion (sound at 0% and 100%, unlike the normal one)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean_interval(values: Sequence[float]) -> Metric:
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if x.size == 0:
        return Metric(float("nan"), float("nan"), float("nan"))
    mean = float(x.mean())
    if x.size < 2 or x.std() == 0:
        return Metric(mean, mean, mean)
    half = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return Metric(mean, mean - half, mean + half)


def _rate(flags: Sequence[bool]) -> Metric:
    k, n = int(sum(flags)), len(flags)
    low, high = wilson_interval(k, n)
    return Metric(k / n if n else float("nan"), low, high)


def run_episodes(
    make_env: Callable[[], gym.Env[Any, Any]], policy: Policy, seeds: Sequence[int], max_steps: int = 1000
) -> list[Episode]:
    """Play one episode per seed; ``make_env`` builds one env that is reused."""
    env = make_env()
    episodes = []
    try:
        for seed in seeds:
            obs, _ = env.reset(seed=int(seed))
            infos: list[dict[str, Any]] = []
            total, done = 0.0, False
            while not done and len(infos) < max_steps:
                obs, reward, terminated, truncated, info = env.step(policy(obs, env.unwrapped))
                total += float(reward)
                infos.append(info)
                done = terminated or truncated
            episodes.append(_episode(int(seed), infos, total))
    finally:
        env.close()
    return episodes


def _episode(seed: int, infos: Sequence[dict[str, Any]], episode_return: float) -> Episode:
    """An :class:`Episode` from the infos of its steps, in order."""

    def flag(key: str) -> bool:
        return any(bool(info.get(key, False)) for info in infos)

    durations = np.array([float(info.get("duration", math.nan)) for info in infos])
    rms = np.array([float(info.get("tracking_rms", math.nan)) for info in infos])
    moved = durations > 0.0  # steps that executed a motion (NaN compares False)
    duration = float(durations[moved].sum()) if infos else math.nan
    if moved.any() and np.isfinite(rms[moved]).all():
        tracking = float(np.sqrt(np.sum(rms[moved] ** 2 * durations[moved]) / durations[moved].sum()))
    else:  # nothing moved (or no step said how well it tracked): a plain mean of what there is
        tracking = float(np.nanmean(rms)) if np.isfinite(rms).any() else math.nan
    return Episode(
        seed=seed,
        success=bool(infos[-1].get("success", False)) if infos else False,
        collision=flag("collision"),
        infeasible=flag("infeasible"),
        invalid=flag("invalid_action"),
        duration=duration,
        tracking_rms=tracking,
        episode_return=episode_return,
        steps=len(infos),
    )


def summarise(name: str, env_id: str, episodes: Sequence[Episode]) -> Evaluation:
    if not episodes:
        raise ValueError("no episodes to summarise")
    successful = [e for e in episodes if not e.infeasible and not e.invalid]
    return Evaluation(
        name=name,
        env_id=env_id,
        episodes=len(episodes),
        seeds=(episodes[0].seed, episodes[-1].seed),
        success=_rate([e.success for e in episodes]),
        collision=_rate([e.collision for e in episodes]),
        duration=_mean_interval([e.duration for e in successful]),
        tracking_rms=_mean_interval([e.tracking_rms for e in successful]),
        episode_return=_mean_interval([e.episode_return for e in episodes]),
    )
