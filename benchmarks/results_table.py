"""Print the README's results table from the JSON files benchmarks/train_results.sh writes.

    python benchmarks/results_table.py [RUNS_DIR] [--plot PNG]

``--plot`` also draws the ViaPoint2R learning curves (success on the held-out
curve seeds against environment steps) beside the baselines' success.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROWS = (
    ("eval-kinematic.json", "learned"),
    ("eval-physics.json", "learned, executed with physics"),
    ("baseline-straight.json", "straight"),
    ("baseline-random.json", "random"),
    ("baseline-heuristic.json", "heuristic"),
    ("baseline-cem.json", "cem (search on the episode's rewards)"),
    ("baseline-oracle.json", "oracle (wider search: what is achievable)"),
)


def _rate(metric: dict) -> str:
    return f"{100 * metric['mean']:.0f}% [{100 * metric['low']:.0f}, {100 * metric['high']:.0f}]"


def _mean(metric: dict, digits: int = 2) -> str:
    return "-" if metric["mean"] != metric["mean"] else f"{metric['mean']:.{digits}f}"


def table(runs: Path) -> str:
    lines = [
        "| env | policy | success | collisions | duration (s) | return |",
        "|---|---|---|---|---:|---:|",
    ]
    for run in sorted(p for p in runs.iterdir() if (p / "config.json").exists()):
        config = json.loads((run / "config.json").read_text())
        for filename, label in ROWS:
            path = run / filename
            if not path.exists():
                continue
            r = json.loads(path.read_text())
            name = (
                f"{label} ({config['algo'].upper()}, {config['timesteps'] // 1000}k steps)"
                if label.startswith("learned")
                else label
            )
            lines.append(
                f"| {r['env_id'].split('/')[-1]} | {name} | {_rate(r['success'])} | {_rate(r['collision'])} | "
                f"{_mean(r['duration'])} | {_mean(r['episode_return'])} |"
            )
    return "\n".join(lines)


def plot(runs: Path, png: Path, env_id: str = "RoboTraj/ViaPoint2R-v0") -> None:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    baselines = {}
    for run in sorted(p for p in runs.iterdir() if (p / "config.json").exists()):
        config = json.loads((run / "config.json").read_text())
        if config["env_id"] != env_id or config["algo"] == "bandit" or not (run / "curve.csv").exists():
            continue  # the bandit's curve is over episodes, drawn by plot_seeds
        rows = list(csv.DictReader((run / "curve.csv").open()))
        steps = [0] + [int(r["timesteps"]) for r in rows]
        success = [float("nan")] + [100 * float(r["success_rate"]) for r in rows]
        ax.plot(
            steps[1:],
            success[1:],
            "o-",
            label=f"{config['algo'].upper()} ({config['n_envs']} env, seed {config['seed']})",
        )
        for name in ("straight", "heuristic"):
            path = run / f"baseline-{name}.json"
            if path.exists():
                baselines[name] = 100 * json.loads(path.read_text())["success"]["mean"]
    for (name, value), style in zip(sorted(baselines.items()), ("--", ":"), strict=False):
        ax.axhline(value, color="0.4", linestyle=style, label=f"{name} baseline ({value:.0f}%, test seeds)")
    ax.axhline(90, color="C3", linewidth=0.8, alpha=0.6)
    ax.set_ylim(0, 100)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success on 100 held-out episodes (%)")
    ax.set_title(f"{env_id.split('/')[-1]}: learning curves (physics=False)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


def paired_table(report: dict) -> str:
    """The across-seeds rows of benchmarks/paired_results.py's JSON: mean [95% interval] per set of test seeds."""

    def pct(m: dict) -> str:
        return f"{100 * m['mean']:.1f}% [{100 * m['low']:.1f}, {100 * m['high']:.1f}]"

    def sec(m: dict) -> str:
        return f"{m['mean']:.2f} [{m['low']:.2f}, {m['high']:.2f}]"

    lines = [
        "| test seeds | success | minus heuristic | duration (s) | minus heuristic (s) | free / blocked success | heuristic |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, t in report["sets"].items():
        lines.append(
            f"| set {name} | {pct(t['success'])} | {pct(t['success_minus_heuristic'])} | {sec(t['duration'])} | "
            f"{sec(t['duration_minus_heuristic'])} | {100 * t['free_success']['mean']:.1f}% / "
            f"{100 * t['blocked_success']['mean']:.1f}% | {100 * t['heuristic_success']['mean']:.0f}%, "
            f"{t['heuristic_duration']['mean']:.2f} s |"
        )
    return "\n".join(lines)


def plot_seeds(runs: list[Path], png: Path, title: str) -> None:
    """Success on the curve seeds against training episodes: the mean over training seeds and their range."""
    import csv

    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    curves = [list(csv.DictReader((run / "curve.csv").open())) for run in runs]
    steps = np.array([int(r["timesteps"]) for r in curves[0]])
    success = np.array([[100 * float(r["success_rate"]) for r in rows] for rows in curves])
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.fill_between(steps, success.min(axis=0), success.max(axis=0), alpha=0.25, label=f"range over {len(runs)} seeds")
    ax.plot(steps, success.mean(axis=0), "o-", label="mean over training seeds")
    ax.set_ylim(80, 100)
    ax.set_xlabel("training episodes (each judges every candidate, no physics)")
    ax.set_ylabel("success on 50 held-out curve episodes (%)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    args = sys.argv[1:]
    png = None
    if "--plot" in args:
        i = args.index("--plot")
        png = Path(args[i + 1])
        del args[i : i + 2]
    runs = Path(args[0] if args else "runs")
    print(table(runs))
    paired = runs / "viapoint2r-bandit-paired.json"
    if paired.exists():
        print("\nViaPoint2R-v0, the reward-model bandit across training seeds:\n")
        print(paired_table(json.loads(paired.read_text())))
    if png is not None:
        plot(runs, png)
        print(f"wrote {png}")
        seeds = sorted(runs.glob("viapoint2r-bandit-[0-9]*"))
        if seeds:
            bandit_png = png.with_name("viapoint2r-bandit-learning.png")
            plot_seeds(seeds, bandit_png, "ViaPoint2R: the reward-model bandit's learning curve (physics=False)")
            print(f"wrote {bandit_png}")
