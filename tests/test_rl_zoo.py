"""The hyperparameter files in the RL Baselines3 Zoo format: robotraj and rl_zoo3 read the same values.

``robotraj_gym/rl/hyperparams/<algo>.yml`` hold one entry per env id, as the
Zoo's own files do. The Zoo reads them with ``--conf-file`` (its
``ExperimentManager``, and a short training run end to end); ``robotraj
train`` reads them through :class:`TrainConfig`.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys

import pytest

from robotraj_gym.rl.config import (
    SB3_ALGORITHMS,
    HyperparameterError,
    TrainConfig,
    hyperparams_file,
    read_hyperparams,
)
from robotraj_gym.rl.config import parse_policy_kwargs as parse

if importlib.util.find_spec("rl_zoo3") is None:
    pytest.skip("rl_zoo3 is not installed (the test extra)", allow_module_level=True)
ENV_IDS = ("RoboTraj/ViaPoint2R-v0", "RoboTraj/SequentialVia2R-v0", "RoboTraj/ViaPointArm-v0", "RoboTraj/LSPBTuning-v0")
PROGRESS = (1.0, 0.5, 0.1)

# rl_zoo3 replaces gymnasium's TimeLimit when it is imported (rl_zoo3/gym_patches.py), which would change
# every env made afterwards in this process: it is only ever imported in a subprocess here.
ZOO_READER = """
import json, sys
import robotraj_gym.envs  # registers the ids the Zoo looks up
from rl_zoo3.exp_manager import ExperimentManager

out = {}
for algo, env_id, conf in json.loads(sys.argv[1]):
    manager = ExperimentManager(args=None, algo=algo, env_id=env_id, log_folder="unused", config=conf, verbose=0)
    hyperparams, _ = manager.read_hyperparameters()
    hyperparams, *_ = manager._preprocess_hyperparams(hyperparams)  # what the Zoo passes to the model
    row = {}
    for name, value in hyperparams.items():
        if callable(value) and not isinstance(value, type):
            value = {"schedule": [value(p) for p in json.loads(sys.argv[2])]}
        elif isinstance(value, dict):
            value = {k: (v.__name__ if isinstance(v, type) else v) for k, v in value.items()}
        elif isinstance(value, tuple):
            value = list(value)
        row[name] = value
    out[algo + " " + env_id] = row
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def zoo_values():
    """Every (algo, env id) entry of the shipped files as rl_zoo3's ExperimentManager makes of it."""
    cases = [(algo, env_id, str(hyperparams_file(algo))) for algo in SB3_ALGORITHMS for env_id in ENV_IDS]
    done = subprocess.run(
        [sys.executable, "-c", ZOO_READER, json.dumps(cases), json.dumps(PROGRESS)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("algo", SB3_ALGORITHMS)
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_id_has_an_entry_that_the_zoo_and_robotraj_read_alike(algo, env_id, zoo_values):
    entry = read_hyperparams(algo, env_id)
    assert entry["policy"] == "MlpPolicy" and entry["n_timesteps"] > 0 and entry["gamma"] == 0.0
    ours = TrainConfig(algo=algo, env_id=env_id).model_kwargs()
    zoo = dict(zoo_values[f"{algo} {env_id}"])
    for run_key in ("policy", "n_timesteps", "n_envs"):
        zoo.pop(run_key, None)
    assert set(ours) == set(zoo)
    for name, value in ours.items():
        theirs = zoo[name]
        if isinstance(theirs, dict) and "schedule" in theirs:  # compared along the run (progress remaining)
            mine = [value(p) if callable(value) else value for p in PROGRESS]
            assert mine == pytest.approx(theirs["schedule"]), name
        elif name == "policy_kwargs":
            assert {k: (v.__name__ if isinstance(v, type) else v) for k, v in value.items()} == theirs
        else:
            assert (list(value) if isinstance(value, tuple) else value) == theirs, name


def test_the_run_takes_its_length_and_policy_from_the_entry_unless_given():
    config = TrainConfig(algo="ppo")
    assert config.timesteps == read_hyperparams("ppo", config.env_id)["n_timesteps"]
    assert config.policy == "MlpPolicy" and config.n_envs == 1
    assert TrainConfig(algo="ppo", timesteps=500, n_envs=2).timesteps == 500
    assert TrainConfig(algo="ppo", hyperparams={"n_steps": 64}).model_kwargs()["n_steps"] == 64


def test_a_file_of_ones_own_is_read_the_same_way(tmp_path):
    conf = tmp_path / "mine.yml"
    conf.write_text(
        "default:\n  n_timesteps: 1234\n  policy: MlpPolicy\n  n_envs: 3\n  learning_rate: lin_1e-3\n"
        '  policy_kwargs: "dict(net_arch=[32], activation_fn=nn.Tanh)"\n'
    )
    config = TrainConfig(algo="sac", env_id="RoboTraj/ViaPointArm-v0", conf_file=str(conf))
    assert (config.timesteps, config.n_envs) == (1234, 3)
    kwargs = config.model_kwargs()
    assert kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    import torch.nn

    assert kwargs["policy_kwargs"] == {"net_arch": [32], "activation_fn": torch.nn.Tanh}
    assert config.to_json()["conf_file"] == str(conf)


def test_unusable_files_and_entries_say_what_and_where(tmp_path):
    with pytest.raises(HyperparameterError, match=r"no entry for 'RoboTraj/ViaPoint2R-v0'.*it has: Other-v0"):
        conf = tmp_path / "other.yml"
        conf.write_text("Other-v0:\n  policy: MlpPolicy\n")
        read_hyperparams("sac", "RoboTraj/ViaPoint2R-v0", conf)
    with pytest.raises(HyperparameterError, match="does not support normalize"):
        conf = tmp_path / "normalize.yml"
        conf.write_text("default:\n  normalize: true\n")
        read_hyperparams("sac", "RoboTraj/ViaPoint2R-v0", conf)
    with pytest.raises(HyperparameterError, match="not valid YAML"):
        conf = tmp_path / "broken.yml"
        conf.write_text("default: [\n")
        read_hyperparams("sac", "RoboTraj/ViaPoint2R-v0", conf)
    with pytest.raises(HyperparameterError, match="cannot read"):
        read_hyperparams("sac", "RoboTraj/ViaPoint2R-v0", tmp_path / "missing.yml")


@pytest.mark.parametrize(
    "text, why",
    [
        ("__import__('os').system('true')", "dict\\(name=value"),
        ("dict(net_arch=__import__('os'))", "net_arch= must be a literal"),
        ("dict(activation_fn=nn.NoSuchThing)", "no class 'NoSuchThing'"),
        ("dict(**other)", "\\*\\* is not allowed"),
        ("dict(net_arch=[64", "dict\\(name=value"),
    ],
)
def test_policy_kwargs_are_read_without_eval(text, why):
    with pytest.raises(HyperparameterError, match=why):
        parse(text)


@pytest.mark.slow  # a short Zoo training run in a subprocess
def test_rl_zoo3_trains_the_env_from_the_shipped_file(tmp_path):
    """``python -m rl_zoo3.train --conf-file`` with the shipped SAC file: a few hundred steps, a saved model."""
    cmd = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        "sac",
        "--env",
        "RoboTraj/ViaPoint2R-v0",
        "--gym-packages",
        "robotraj_gym.envs",
        "--conf-file",
        str(hyperparams_file("sac")),
        "--env-kwargs",
        "physics:False",
        "-n",
        "300",
        "-params",
        "learning_starts:100",
        "--eval-freq",
        "-1",
        "--seed",
        "0",
        "--log-folder",
        str(tmp_path / "logs"),
        "--device",
        "cpu",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    saved = list((tmp_path / "logs").rglob("RoboTraj*ViaPoint2R-v0.zip"))
    assert saved, list((tmp_path / "logs").rglob("*"))
