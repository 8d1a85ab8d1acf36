"""The layers hold: cheap imports stay cheap, the env ids register as documented, the import contracts pass.

The contracts themselves are in pyproject.toml (``[tool.importlinter]``);
docs/architecture.md says what each one protects.
"""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("gymnasium", "pybullet", "matplotlib")


def _loaded_after(code: str, watch) -> dict:
    """Which of ``watch`` a fresh interpreter has loaded after running ``code``."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps({{m: m in sys.modules for m in {list(watch)!r}}}))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "module", ["robotraj_gym", "robotraj_gym.planning", "robotraj_gym.grading.batch", "robotraj_gym.cli"]
)
def test_cheap_imports_load_no_gymnasium_pybullet_or_matplotlib(module):
    loaded = _loaded_after(f"import {module}", HEAVY)
    assert not any(loaded.values()), f"import {module} loads {[m for m, hit in loaded.items() if hit]}"


def test_planning_loads_no_other_part_of_the_package():
    parts = [
        "robotraj_gym.robots",
        "robotraj_gym.sim",
        "robotraj_gym.envs",
        "robotraj_gym.plotting",
        "robotraj_gym.chapter",
    ]
    loaded = _loaded_after("import robotraj_gym.planning", parts)
    assert not any(loaded.values()), loaded


def test_plotting_loads_neither_the_simulator_nor_the_robots():
    parts = ["pybullet", "gymnasium", "robotraj_gym.sim", "robotraj_gym.robots", "robotraj_gym.envs"]
    loaded = _loaded_after(
        "import robotraj_gym.plotting.chapter_sim, robotraj_gym.plotting.chapter_cartesian, robotraj_gym.plotting.agents",
        parts,
    )
    assert not any(loaded.values()), loaded


@pytest.mark.parametrize(
    "code",
    [
        "import gymnasium as gym\nimport robotraj_gym.envs",  # the README's way
        "import gymnasium as gym\nimport robotraj_gym",  # Gymnasium first: the package registers too
        "import gymnasium as gym\nimport robotraj_gym.envs\ngym.register_envs(robotraj_gym.envs)",  # as Gymnasium's docs write it
    ],
)
def test_the_env_ids_register_as_the_readme_says(code):
    make = "\nenv = gym.make('RoboTraj/ViaPoint2R-v0', physics=False)\nenv.reset(seed=0)\nenv.close()"
    loaded = _loaded_after(code + make, ["gymnasium"])
    assert loaded["gymnasium"]


def test_the_module_prefix_makes_an_env_without_any_import():
    _loaded_after(
        "import gymnasium as gym\ngym.make('robotraj_gym:RoboTraj/ViaPoint2R-v0', physics=False).close()", ["gymnasium"]
    )


def _lint_imports() -> str | None:
    script = Path(sys.executable).with_name("lint-imports")
    return str(script) if script.exists() else shutil.which("lint-imports")


def test_the_import_contracts_are_kept():
    if importlib.util.find_spec("importlinter") is None or _lint_imports() is None:
        if os.environ.get("CI"):
            pytest.fail("import-linter is not installed (it is in the test extra)")
        pytest.skip("import-linter is not installed (pip install -e '.[test]')")
    run = subprocess.run([_lint_imports()], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "0 broken" in run.stdout
