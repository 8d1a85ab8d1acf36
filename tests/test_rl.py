"""RL training and evaluation at smoke size: files written, reload, reproducible evaluation."""

import json

import numpy as np
import pytest
from scipy import stats

from robotraj_gym.apps import training as apps_training
from robotraj_gym.cli import main
from robotraj_gym.rl import (
    TrainConfig,
    default_hyperparams,
    evaluate_baseline,
    evaluate_model,
    held_out_seeds,
    train,
    wilson_interval,
)
from robotraj_gym.rl.config import EVAL_SEED_BASE

ENV = "RoboTraj/ViaPoint2R-v0"


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (47, 100), (99, 100)])
def test_wilson_interval_matches_scipy(k, n):
    expected = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((expected.low, expected.high), abs=1e-6)


def test_held_out_seeds_are_disjoint_from_training_and_curve_seeds():
    seeds = held_out_seeds(0, 100)
    assert len(set(seeds)) == 100 and min(seeds) > EVAL_SEED_BASE + 10_000
    assert set(held_out_seeds(1, 100)).isdisjoint(seeds)


def test_hyperparameters_come_from_the_file_and_can_be_overridden():
    ppo = default_hyperparams("ppo", ENV)
    assert ppo["gamma"] == 0.0 and "n_steps" in ppo
    assert TrainConfig().algo == "sac" and "learning_starts" in default_hyperparams("sac", ENV)
    config = TrainConfig(algo="ppo", hyperparams={"n_steps": 64})
    assert config.resolved_hyperparams()["n_steps"] == 64
    with pytest.raises(ValueError, match="algo"):
        TrainConfig(algo="dqn")
    with pytest.raises(ValueError, match="timesteps"):
        TrainConfig(timesteps=-1)


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    config = TrainConfig(
        env_id=ENV,
        algo="ppo",
        timesteps=2_000,
        n_envs=2,
        seed=3,
        out=str(out),
        physics=False,
        eval_every=1_000,
        eval_episodes=8,
        hyperparams={"n_steps": 256, "batch_size": 128},
        progress_bar=False,
    )
    return apps_training.train(config)  # what `robotraj train` runs: rl.train, then the curve's PNG


def test_training_writes_model_config_and_curve(smoke_run):
    assert smoke_run.model_path.exists() and smoke_run.curve_png.exists()
    assert len(smoke_run.curve) == len(smoke_run.curve_csv.read_text().strip().splitlines()) - 1
    assert (smoke_run.out / "sb3" / "progress.csv").exists()  # SB3's statistics beside the run, not in /tmp
    config = json.loads(smoke_run.config_path.read_text())
    assert config["env_id"] == ENV and config["hyperparams"]["n_steps"] == 256 and config["physics"] is False
    rows = smoke_run.curve_csv.read_text().strip().splitlines()
    assert rows[0].startswith("timesteps,success_rate")
    steps = [int(r.split(",")[0]) for r in rows[1:]]
    assert steps[-1] >= 2_000 and steps == sorted(steps)
    rates = [float(r.split(",")[1]) for r in rows[1:]]
    assert all(0.0 <= x <= 1.0 for x in rates)


def test_the_model_reloads_and_evaluates_reproducibly(smoke_run):
    first = evaluate_model(smoke_run.model_path, episodes=6, seed=1)
    second = evaluate_model(smoke_run.model_path, episodes=6, seed=1)
    assert first.to_json() == second.to_json()
    assert first.episodes == 6 and 0.0 <= first.success.low <= first.success.mean <= first.success.high <= 1.0


@pytest.mark.parametrize("name", ["straight", "random", "heuristic"])
def test_baselines_evaluate(name):
    result = evaluate_baseline(name, env_id=ENV, episodes=5, seed=2, env_kwargs={"physics": False})
    assert result.episodes == 5
    assert np.isfinite(result.episode_return.mean)


def test_cli_evaluate_writes_markdown_and_json(tmp_path, capsys):
    out = tmp_path / "straight.json"
    code = main(
        [
            "evaluate",
            "--baseline",
            "straight",
            "--episodes",
            "4",
            "--env-kwargs",
            '{"physics": false}',
            "--json",
            str(out),
        ]
    )
    assert code == 0
    assert "| straight |" in capsys.readouterr().out
    assert json.loads(out.read_text())["episodes"] == 4
    assert main(["evaluate", "--episodes", "4"]) == 2


SEQUENTIAL = "RoboTraj/SequentialVia2R-v0"


@pytest.mark.parametrize("name", ["straight", "random", "heuristic"])
def test_cli_evaluates_the_sequential_baselines(name, tmp_path, capsys):
    # before: straight and heuristic crashed (no straight_action), and the duration was the last segment's
    out = tmp_path / f"{name}.json"
    assert main(["evaluate", "--baseline", name, "--env", SEQUENTIAL, "--episodes", "5", "--json", str(out)]) == 0
    assert f"| {name} | {SEQUENTIAL} | 5 |" in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result["episodes"] == 5 and np.isfinite(result["episode_return"]["mean"])


def test_evaluate_reports_the_whole_episodes_duration():
    from robotraj_gym.rl import baseline_policy, make_env_factory, run_episodes

    factory = make_env_factory(SEQUENTIAL, {"physics": False})
    seeds = held_out_seeds(0, 6)
    episodes = run_episodes(factory, baseline_policy("straight"), seeds)
    env = factory()
    policy = baseline_policy("straight")
    longer = 0
    for episode, seed in zip(episodes, seeds, strict=True):
        obs, _ = env.reset(seed=seed)
        durations, done = [], False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs, env.unwrapped))
            durations.append(info["duration"])
            done = terminated or truncated
        assert episode.steps == len(durations)
        assert episode.duration == pytest.approx(sum(durations))
        longer += episode.duration > durations[-1] + 0.1  # more than the last segment
    assert longer >= 3
    env.close()


def test_the_sequential_heuristic_beats_walking_straight():
    seeds = held_out_seeds(3, 40)
    results = {
        name: evaluate_baseline(name, env_id=SEQUENTIAL, episodes=40, seed=3, env_kwargs={"physics": False})
        for name in ("straight", "heuristic")
    }
    assert results["heuristic"].success.mean > results["straight"].success.mean + 0.15
    assert results["heuristic"].seeds == (seeds[0], seeds[-1])


def test_linear_schedules_in_the_hyperparameters_reach_sb3_as_callables():
    config = TrainConfig(hyperparams={"learning_rate": "lin_0.001"})
    rate = config.model_kwargs()["learning_rate"]
    assert rate(1.0) == pytest.approx(0.001) and rate(0.25) == pytest.approx(0.00025)
    assert config.to_json()["hyperparams"]["learning_rate"] == "lin_0.001"  # the file keeps what was asked
    older = TrainConfig(hyperparams={"learning_rate": "linear:0.001"}).model_kwargs()["learning_rate"]
    assert older(0.5) == pytest.approx(0.0005)  # this project's older spelling still reads
    with pytest.raises(ValueError, match="lin_<start value>"):
        TrainConfig(hyperparams={"learning_rate": "lin_fast"}).model_kwargs()


def test_agent_demo_writes_the_figure_and_gif_and_matches_evaluate(smoke_run, tmp_path, capsys):
    from robotraj_gym.apps.agent_demo import agent_demo

    png, gif = tmp_path / "agent.png", tmp_path / "agent.gif"
    demo = agent_demo(smoke_run.model_path, out=png, gif=gif, episodes=2, seed=1, physics=False, echo=lambda line: None)
    import imageio.v3 as iio

    assert png.stat().st_size > 10_000 and iio.imread(gif).shape[1:] == (240, 320, 3)
    # the demo's learned episodes are the evaluation's (same held-out seeds, same env, same policy)
    evaluation = evaluate_model(smoke_run.model_path, episodes=2, seed=1)
    assert [ep.seed for ep in demo.episodes] == held_out_seeds(1, 2)
    assert np.mean([ep.learned["success"] for ep in demo.episodes]) == pytest.approx(evaluation.success.mean)
    assert all(ep.learned_frame.shape == (240, 320, 3) for ep in demo.episodes)


def test_cli_demo_agent_needs_a_model(tmp_path, capsys):
    assert main(["demo", "agent", "--out", str(tmp_path / "a.png")]) == 2
    assert "--model" in capsys.readouterr().err
    assert main(["demo", "agent", "--model", str(tmp_path / "missing.zip")]) == 2
    assert main(["demo", "example-7.1", "--model", "x.zip"]) == 2
    assert main(["demo", "example-7.1", "--no-physics"]) == 2


def test_lspb_tuning_baselines_are_the_limits_and_a_gentler_rule():
    import gymnasium as gym

    from robotraj_gym.rl.baselines import heuristic_action

    env = gym.make("RoboTraj/LSPBTuning-v0", physics=False).unwrapped
    saturation = {"straight": [], "heuristic": []}
    for seed in range(6):
        env.reset(seed=seed)
        acc, stretch = env.decode(env.straight_action())
        np.testing.assert_allclose(acc, env.acc_limit, rtol=1e-6)
        assert stretch == pytest.approx(1.0, abs=1e-6)
        for name, action in (("straight", env.straight_action()), ("heuristic", heuristic_action(env))):
            info = env.step(action)[4]
            assert not info["infeasible"], info["message"]
            saturation[name].append(info["saturation"])
        gentle, _ = env.decode(heuristic_action(env))
        np.testing.assert_allclose(gentle, 0.5 * env.acc_limit, rtol=1e-5)
    assert np.mean(saturation["heuristic"]) < np.mean(saturation["straight"])
    env.close()


def test_sac_the_default_algorithm_trains_and_reloads(tmp_path):
    config = TrainConfig(
        env_id=ENV,
        timesteps=1_200,
        out=str(tmp_path / "sac"),
        physics=False,
        eval_every=1_200,
        eval_episodes=4,
        hyperparams={"learning_starts": 400, "batch_size": 64},
        progress_bar=False,
    )
    assert config.algo == "sac" and config.n_envs == 1
    result = train(config)
    assert result.model_path.exists() and json.loads(result.config_path.read_text())["algo"] == "sac"
    first = evaluate_model(result.model_path, episodes=3, seed=4)
    assert first.to_json() == evaluate_model(result.model_path, episodes=3, seed=4).to_json()


@pytest.mark.parametrize(
    "extra, says",
    [
        (
            ["--env", "RoboTraj/ViaPoint2r-v0"],
            "unknown env id 'RoboTraj/ViaPoint2r-v0' (did you mean 'RoboTraj/ViaPoint2R-v0'?)",
        ),
        (
            ["--env-kwargs", '{"physic": false}'],
            "env kwarg 'physic' is not a setting of RoboTraj/ViaPoint2R-v0 (did you mean 'physics'?)",
        ),
        (
            ["--hyperparams", '{"learnin_rate": 0.001}'],
            "hyperparameter 'learnin_rate' is not one of SAC's (did you mean 'learning_rate'?)",
        ),
        (
            ["--algo", "ppo", "--hyperparams", '{"n_step": 64}'],
            "hyperparameter 'n_step' is not one of PPO's (did you mean 'n_steps'?)",
        ),
    ],
)
def test_cli_train_refuses_a_run_that_cannot_start_and_writes_nothing(extra, says, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--timesteps", "10", "--out", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robotraj train: ") and says in err and "\n" not in err
    assert not out.exists()


def test_cli_train_refuses_timesteps_0_and_an_existing_out_unless_overwrite(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--timesteps", "0", "--out", str(tmp_path / "run")])
    assert exit_info.value.code == 2 and "--timesteps: must be at least 1, got 0" in capsys.readouterr().err
    out = tmp_path / "old"
    out.mkdir()
    (out / "model.zip").write_text("an earlier run")
    assert main(["train", "--timesteps", "10", "--out", str(out)]) == 2
    assert "already exists and is not empty: pass --overwrite" in capsys.readouterr().err
    assert (out / "model.zip").read_text() == "an earlier run"
    from robotraj_gym.rl import check_setup

    check_setup(TrainConfig(timesteps=10, out=str(out)), overwrite=True)  # accepted
    check_setup(TrainConfig(timesteps=10, out=str(tmp_path / "empty")))  # a new folder is fine


def test_cli_evaluate_names_a_missing_model(tmp_path, capsys):
    missing = tmp_path / "nothing" / "model.zip"
    assert main(["evaluate", "--model", str(missing), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert f"no model at {missing}" in err and err.count("\n") == 1
