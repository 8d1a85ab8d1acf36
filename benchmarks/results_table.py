"""Print the README's results table from the JSON files benchmarks/train_results.sh writes.

    python benchmarks/results_table.py [RUNS_DIR]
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
            name = f"{label} ({config['algo'].upper()}, {config['timesteps'] // 1000}k steps)" if label.startswith("learned") else label
            lines.append(
                f"| {r['env_id'].split('/')[-1]} | {name} | {_rate(r['success'])} | {_rate(r['collision'])} | "
                f"{_mean(r['duration'])} | {_mean(r['episode_return'])} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(Path(sys.argv[1] if len(sys.argv) > 1 else "runs")))
