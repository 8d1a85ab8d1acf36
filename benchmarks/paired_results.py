"""Learned policies across training seeds, paired with the heuristic on the same held-out episodes (issue L item 4).

    python benchmarks/paired_results.py RUN_DIR [RUN_DIR ...] [--sets 0 1] [--episodes 100] [--json OUT]

Each RUN_DIR is one training seed's `robotraj train` folder (model and
config.json). Every model plays the held-out test seeds of `robotraj
evaluate --seed S` for each S in ``--sets`` (disjoint sets of seeds, never
used in training or for the learning curve), without physics; the
heuristic plays the same episodes. Printed (and written as JSON):

* per training seed and set: success, mean duration, and the paired
  differences learned - heuristic on those episodes;
* across training seeds: the mean and a 95% Student t interval of each,
  per set, and split into free and blocked episodes.

A policy beats the heuristic when the interval of the success difference
does not fall below 0 and that of the duration difference does not rise
above 0.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy import stats

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.rl import held_out_seeds, load_model, model_policy
from robotraj_gym.rl.baselines import baseline_policy


def play(env_id: str, kwargs: dict, policy, seeds) -> np.ndarray:
    """Rows (success, duration, blocked) of one episode per seed."""
    env = gym.make(env_id, **kwargs)
    rows = []
    try:
        for seed in seeds:
            obs, info = env.reset(seed=int(seed))
            _, _, _, _, step = env.step(policy(obs, env.unwrapped))
            rows.append((float(step["success"]), float(step["duration"]), float(info["blocked"])))
    finally:
        env.close()
    return np.array(rows)


def interval(values) -> dict:
    """Mean and 95% Student t interval across training seeds."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    if len(values) < 2:
        return {"mean": mean, "low": math.nan, "high": math.nan, "n": len(values)}
    half = float(stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / math.sqrt(len(values)))
    return {"mean": mean, "low": mean - half, "high": mean + half, "n": len(values)}


def summary_of(learned: np.ndarray, heuristic: np.ndarray) -> dict:
    """One seed on one set: success, duration, paired differences, free/blocked success."""
    blocked = learned[:, 2] > 0.5
    return {
        "success": learned[:, 0].mean(),
        "duration": learned[:, 1].mean(),
        "heuristic_success": heuristic[:, 0].mean(),
        "heuristic_duration": heuristic[:, 1].mean(),
        "success_minus_heuristic": (learned[:, 0] - heuristic[:, 0]).mean(),
        "duration_minus_heuristic": (learned[:, 1] - heuristic[:, 1]).mean(),
        "free_success": learned[~blocked, 0].mean(),
        "blocked_success": learned[blocked, 0].mean(),
        "heuristic_free_success": heuristic[~blocked, 0].mean(),
        "heuristic_blocked_success": heuristic[blocked, 0].mean(),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--sets", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    per_seed: dict[int, list[dict]] = {s: [] for s in args.sets}
    heuristic_rows: dict[int, np.ndarray] = {}
    env_id = None
    for run in args.runs:
        model_file = next(p for p in (run / "model.pt", run / "model.zip") if p.exists())
        model, config = load_model(model_file)
        env_id = config.env_id
        kwargs = {**config.make_kwargs(), "physics": False}
        for s in args.sets:
            seeds = held_out_seeds(s, args.episodes)
            if s not in heuristic_rows:
                heuristic_rows[s] = play(env_id, {"physics": False}, baseline_policy("heuristic"), seeds)
            learned = play(env_id, kwargs, model_policy(model), seeds)
            per_seed[s].append({"run": str(run), "train_seed": config.seed, **summary_of(learned, heuristic_rows[s])})
    keys = [k for k in per_seed[args.sets[0]][0] if k not in ("run", "train_seed")]
    report = {
        "env_id": env_id,
        "episodes_per_set": args.episodes,
        "sets": {str(s): {k: interval([row[k] for row in per_seed[s]]) for k in keys} for s in args.sets},
        "per_seed": {str(s): per_seed[s] for s in args.sets},
    }
    for s in args.sets:
        table = report["sets"][str(s)]
        print(f"set {s} ({args.episodes} episodes, {len(args.runs)} training seeds): mean [95% interval across seeds]")
        for k in keys:
            m = table[k]
            print(f"  {k:28s} {m['mean']:8.3f}  [{m['low']:.3f}, {m['high']:.3f}]")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
