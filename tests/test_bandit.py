"""The reward-model bandit (``robotraj train --algo bandit``, issue L item 3)."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("torch")

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.rl import load_model
from robotraj_gym.rl.bandit import (
    DURATION_ENTRIES,
    BanditPolicy,
    BanditSettings,
    Candidates,
    RewardModel,
    label_episodes,
)
from robotraj_gym.rl.baselines import heuristic_action
from robotraj_gym.rl.config import HyperparameterError, TrainConfig
from robotraj_gym.rl.train import TrainSetupError, check_setup, train

ENV = "RoboTraj/ViaPoint2R-v0"


def test_candidates_come_from_the_observation_alone_and_include_the_straight_and_heuristic_plans():
    env = gym.make(ENV, physics=False, duration_action=True)
    candidates = Candidates(env)
    base = env.unwrapped
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        actions, features = candidates(obs)
        assert actions.shape == (33 * len(DURATION_ENTRIES), base.action_space.shape[0])
        assert features.shape[0] == len(actions) and np.all(np.isfinite(features))
        # the geometry read back from the observation is the episode's, to float32 precision
        start, goal, centers, radii = base.task.observed_geometry(obs)
        s = base.scenario
        assert np.allclose(start, s.start, atol=1e-6) and np.allclose(goal, s.goal, atol=1e-6)
        assert np.allclose(centers, s.extra["centers"], atol=1e-6) and np.allclose(radii, s.extra["radii"], atol=1e-6)
        # the same observation gives the same candidates whatever the env's state (nothing else is read)
        other = gym.make(ENV, physics=False, duration_action=True)
        other.reset(seed=seed + 100)
        again_actions, again_features = Candidates(other)(obs)
        assert np.array_equal(again_actions, actions) and np.array_equal(again_features, features)
        heuristic = heuristic_action(base)
        straight = base.straight_action()
        for reference in (heuristic, straight):
            assert np.min(np.abs(actions[:, :-1] - reference[:-1]).max(axis=1)) < 1e-5


def test_the_bandit_refuses_what_it_cannot_train(tmp_path):
    with pytest.raises(HyperparameterError, match=r"bandit\.yml has no entry for 'RoboTraj/ViaPointArm-v0'"):
        TrainConfig(env_id="RoboTraj/ViaPointArm-v0", algo="bandit", out=str(tmp_path / "run"))
    arm = TrainConfig(env_id="RoboTraj/ViaPointArm-v0", algo="bandit", timesteps=4, n_envs=1, policy="RewardModel")
    with pytest.raises(TrainSetupError, match="no geometry the bandit's candidates can read"):
        check_setup(arm)
    for kwargs, match in (
        ({"env_kwargs": {"via_frame": "residual"}}, "via_frame 'line' or 'absolute'"),
        ({"hyperparams": {"epoch": 3}}, "did you mean 'epochs'"),
    ):
        config = TrainConfig(
            **{"env_id": ENV, "algo": "bandit", "timesteps": 4, "out": str(tmp_path / "run"), **kwargs}
        )
        with pytest.raises(TrainSetupError, match=match):
            check_setup(config)
        assert not (tmp_path / "run").exists()


def test_the_reward_model_predicts_held_out_candidates():
    """Fitted on 30 labelled episodes, it ranks the candidates of 10 others far better than chance."""
    kwargs = {"physics": False}
    x, y = label_episodes(ENV, kwargs, seed=5, count=30)
    xt, yt = label_episodes(ENV, kwargs, seed=6, count=10)
    model = RewardModel(x.shape[1], BanditSettings(epochs=80, batch_size=128))
    model.fit(x, y, np.random.default_rng(0))
    predicted = model.predict(xt)
    r2 = 1.0 - np.mean((predicted - yt) ** 2) / np.var(yt)
    assert r2 > 0.5
    # per episode: the chosen candidate's true reward against the average candidate's
    per = len(yt) // 10
    chosen = [yt[i * per + np.argmax(predicted[i * per : (i + 1) * per])] for i in range(10)]
    assert np.mean(chosen) > np.mean(yt) + 0.2


def test_a_smoke_training_saves_reloads_and_evaluates(tmp_path):
    out = tmp_path / "bandit"
    config = TrainConfig(
        env_id=ENV,
        algo="bandit",
        timesteps=8,
        n_envs=2,
        out=str(out),
        env_kwargs={"duration_action": True},
        physics=False,
        eval_episodes=4,
        hyperparams={"epochs": 2},
    )
    check_setup(config)
    result = train(config)
    assert result.model_path == out / "model.pt" and result.model_path.exists()
    assert [row["timesteps"] for row in result.curve] == [2, 4, 6, 8]
    assert result.curve[-1]["judged_actions"] == 8 * 33 * len(DURATION_ENTRIES)
    policy, loaded = load_model(result.model_path)
    assert isinstance(policy, BanditPolicy) and loaded.algo == "bandit"
    env = gym.make(ENV, physics=False, duration_action=True)
    obs, _ = env.reset(seed=2_000_001)
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    batch, _ = policy.predict(np.stack([obs, obs]))
    assert np.array_equal(batch[0], action) and np.array_equal(batch[1], action)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "robotraj_gym.cli",
            "evaluate",
            "--model",
            str(result.model_path),
            "--episodes",
            "3",
            "--json",
            str(tmp_path / "eval.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "eval.json").read_text())
    assert report["episodes"] == 3 and report["env_id"] == ENV and "bandit" in report["name"]
