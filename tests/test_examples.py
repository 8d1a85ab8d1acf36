"""Every script in examples/ runs to the end from a clean folder and prints what it promises."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# script -> (extra arguments, lines its output must contain, slow)
EXPECTED = {
    "plan.py": ([], ["tb = [0.3469 0.1275]", "cruise speeds = [69.38 25.5 ]", "misses a via point by 1.369"], False),
    "simulate.py": ([], ["collided: False", "with a ball: collided True, first contact at 1.09 s"], False),
    "env.py": ([], ["heuristic: 10/10 episodes"], False),
    "train.py": (["{tmp}/run"], ["model written to {tmp}/run/model.zip", "learned (sac)", "straight"], True),
    "grade.py": (["{tmp}"], ["alice: 26 / 26"], True),
}


def test_every_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize(
    "script",
    [pytest.param(name, marks=[pytest.mark.slow] if slow else []) for name, (_, _, slow) in EXPECTED.items()],
)
def test_example_runs(script, tmp_path):
    args, expected, _ = EXPECTED[script]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *(a.format(tmp=tmp_path) for a in args)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for line in expected:
        assert line.format(tmp=tmp_path) in proc.stdout, proc.stdout
