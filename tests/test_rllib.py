"""The rllib engine: `robotraj train --engine rllib` on a local Ray, reload, evaluate; its CLI errors.

The tests that need Ray RLlib (the "rllib" extra, which CI installs) skip without it on a
developer's machine and fail in CI; the others run everywhere.
"""

import csv
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from robotraj_gym.cli import main
from robotraj_gym.rl import make_env_factory, run_episodes, summarise
from robotraj_gym.rl.config import EVAL_SEED_BASE
from robotraj_gym.rl.rllib_engine import engine_of

ENV = "RoboTraj/ViaPoint2R-v0"
#: The columns the stable-baselines3 engine writes (rl/train.py); the rllib engine must write the same.
CURVE_COLUMNS = ["timesteps", "success_rate", "collision_rate", "mean_return", "wall_seconds"]
#: Small PPO rollouts so a few iterations run in seconds.
SMALL = json.dumps({"train_batch_size_per_learner": 128, "minibatch_size": 64, "num_epochs": 2})


def _need_rllib():
    if importlib.util.find_spec("ray") is None or importlib.util.find_spec("ray.rllib") is None:
        if os.environ.get("CI"):
            pytest.fail("Ray RLlib is not installed (CI installs the rllib extra)")
        pytest.skip('Ray RLlib is not installed (pip install "robotraj-gym[rllib]")')


def test_the_package_and_the_sb3_path_load_no_ray():
    probe = (
        "import robotraj_gym.rl, robotraj_gym.apps.training, robotraj_gym.cli, json, sys\n"
        "robotraj_gym.cli.build_parser().parse_args(['train', '--engine', 'rllib'])\n"
        "print(json.dumps('ray' in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert json.loads(out.strip().splitlines()[-1]) is False


def test_ray_settings_without_the_rllib_engine_are_refused(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["train", "--ray-address", "10.0.0.1:6379", "--out", str(out), "--timesteps", "64"])
    assert code == 2
    assert "--engine rllib" in capsys.readouterr().err
    assert not out.exists()


def test_a_missing_ray_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails as if it were not installed
    out = tmp_path / "run"
    assert main(["train", "--engine", "rllib", "--out", str(out), "--timesteps", "64"]) == 2
    err = capsys.readouterr().err
    assert "robotraj-gym[rllib]" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_an_older_run_without_an_engine_field_is_sb3(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps({"env_id": ENV, "algo": "sac"}))
    assert engine_of(tmp_path / "config.json") == "sb3"
    assert engine_of(tmp_path / "absent.json") == "sb3"


@pytest.mark.slow  # the first case imports RLlib (7-11 s here)
@pytest.mark.parametrize(
    "extra, named",
    [
        (["--hyperparams", '{"lr_typo": 0.001}'], "lr_typo"),  # RLlib's own check of PPOConfig.training()
        (["--algo", "td3"], "td3"),
        (["--env-runners", "-1"], "num_env_runners"),
        (["--ray-address", "127.0.0.1:1"], "cannot reach the Ray head at 127.0.0.1:1"),  # refused, not retried
    ],
)
def test_bad_rllib_input_is_refused_before_any_file_is_written(tmp_path, capsys, extra, named):
    _need_rllib()
    out = tmp_path / "run"
    assert main(["train", "--engine", "rllib", "--out", str(out), "--timesteps", "64", *extra]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


@pytest.fixture(scope="module")
def rllib_run(tmp_path_factory):
    """`robotraj train --engine rllib` for two evaluation points on a local Ray (what CI runs)."""
    _need_rllib()
    out = tmp_path_factory.mktemp("rllib") / "run"
    argv = ["train", "--engine", "rllib", "--env", ENV, "--out", str(out), "--seed", "3", "--no-physics"]
    argv += ["--timesteps", "256", "--eval-every", "128", "--eval-episodes", "8", "--hyperparams", SMALL]
    assert main(argv) == 0
    return out


@pytest.mark.slow
def test_rllib_run_writes_the_same_files_as_sb3(rllib_run):
    config = json.loads((rllib_run / "config.json").read_text())
    assert config["engine"] == "rllib" and config["algo"] == "ppo" and config["env_id"] == ENV
    assert config["physics"] is False and config["seed"] == 3
    assert config["rllib"]["hyperparams"]["train_batch_size_per_learner"] == 128
    assert config["rllib"]["ray_address"] is None
    assert (rllib_run / "checkpoint" / "rllib_checkpoint.json").exists()
    assert (rllib_run / "curve.png").exists() and (rllib_run / "summary.json").exists()
    with (rllib_run / "curve.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == CURVE_COLUMNS
    steps = [int(r["timesteps"]) for r in rows]
    assert steps == sorted(steps) and steps[-1] >= 256 and len(steps) >= 2
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in rows)


@pytest.mark.slow
def test_the_checkpoint_replays_its_last_curve_point(rllib_run):
    """The saved checkpoint is the policy the curve's last row measured: same seeds, same numbers."""
    from robotraj_gym.rl.rllib_engine import RllibPolicy

    with (rllib_run / "curve.csv").open() as fh:
        last = list(csv.DictReader(fh))[-1]
    policy = RllibPolicy.from_checkpoint(rllib_run / "checkpoint")
    factory = make_env_factory(ENV, {"physics": False})
    seeds = [EVAL_SEED_BASE + i for i in range(8)]
    ev = summarise("replay", ENV, run_episodes(factory, policy, seeds))
    assert ev.success.mean == pytest.approx(float(last["success_rate"]))
    assert ev.episode_return.mean == pytest.approx(float(last["mean_return"]))


@pytest.mark.slow
def test_the_policy_acts_greedily_with_the_module_mean(rllib_run):
    """Oracle: the Gaussian's mean read straight from the RLModule's output, unsquashed to the action space."""
    import torch
    from ray.rllib.core.columns import Columns
    from ray.rllib.utils.spaces.space_utils import unsquash_action

    from robotraj_gym.rl.rllib_engine import RllibPolicy

    policy = RllibPolicy.from_checkpoint(rllib_run / "checkpoint")
    env = make_env_factory(ENV, {"physics": False})()
    try:
        for seed in range(5):
            obs, _ = env.reset(seed=seed)
            action = policy(obs, env.unwrapped)
            with torch.no_grad():
                out = policy.module.forward_inference({Columns.OBS: torch.as_tensor(obs[None], dtype=torch.float32)})
            mean = out[Columns.ACTION_DIST_INPUTS][0].numpy()[: env.action_space.shape[0]]
            np.testing.assert_allclose(action, unsquash_action(mean, env.action_space), atol=1e-6)
            assert env.action_space.contains(action.astype(env.action_space.dtype))
            np.testing.assert_array_equal(action, policy(obs, env.unwrapped))  # greedy: no sampling
    finally:
        env.close()


@pytest.mark.slow
def test_robotraj_evaluate_reads_the_engine_from_the_run(rllib_run, tmp_path, capsys):
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    model = str(rllib_run / "checkpoint")
    assert main(["evaluate", "--model", model, "--episodes", "5", "--seed", "1", "--json", str(first)]) == 0
    assert "| learned (ppo) | RoboTraj/ViaPoint2R-v0 | 5 |" in capsys.readouterr().out
    assert main(["evaluate", "--model", model, "--episodes", "5", "--seed", "1", "--json", str(second)]) == 0
    assert json.loads(first.read_text()) == json.loads(second.read_text())
    assert main(["evaluate", "--model", str(rllib_run / "no-such-checkpoint")]) == 2
