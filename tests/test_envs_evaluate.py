"""``evaluate_actions`` (K actions judged for the current state, none taken) and the ``cem`` baseline (issue K item 4)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.rl.baselines import cem_action, heuristic_action, oracle_action
from tests.test_envs_copy import same_step, same_value

ONE_STEP = {
    "2R-analytic": ("RoboTraj/ViaPoint2R-v0", {}),
    "2R-pybullet": ("RoboTraj/ViaPoint2R-v0", {"collision_check": "pybullet"}),
    "2R-duration": ("RoboTraj/ViaPoint2R-v0", {"duration_action": True, "planner": "quintic_via"}),
    "lspb": ("RoboTraj/LSPBTuning-v0", {}),
    "arm": ("RoboTraj/ViaPointArm-v0", {}),
}


def batch_for(env, k: int, seed: int = 0) -> np.ndarray:
    """K actions: the straight one, random ones, one out of the Box and one with a NaN."""
    rng = np.random.default_rng(seed)
    size = env.action_space.shape[0]
    rows = rng.uniform(-1.0, 1.0, size=(k, size))
    rows[0] = env.straight_action()
    rows[1] = 1.7  # out of the Box: clipped, penalised, executed
    rows[2, 0] = np.nan  # unusable: nothing runs
    return rows.astype(np.float32)


def steps_one_by_one(env, actions) -> tuple[np.ndarray, list[dict]]:
    state = env.save_state()
    rewards, infos = [], []
    for a in actions:
        env.restore_state(state)
        _, reward, _, _, info = env.step(a)
        rewards.append(reward)
        infos.append(info)
    env.restore_state(state)
    env.remove_state(state)
    return np.array(rewards), infos


def without_wall_time(info: dict) -> dict:
    return {k: v for k, v in info.items() if k != "log"}


@pytest.mark.parametrize("case", list(ONE_STEP))
def test_evaluate_actions_equals_separate_steps(case):
    env_id, kwargs = ONE_STEP[case]
    env = gym.make(env_id, physics=False, **kwargs).unwrapped
    env.reset(seed=4)
    actions = batch_for(env, 12 if case != "arm" else 6)
    rewards, infos = env.evaluate_actions(actions)
    want_rewards, want_infos = steps_one_by_one(env, actions)
    np.testing.assert_array_equal(rewards, want_rewards)
    assert len(infos) == len(actions)
    for got, want in zip(infos, want_infos, strict=True):
        assert same_value(without_wall_time(got), without_wall_time(want))
    assert infos[2]["invalid_action"] and infos[1]["invalid_action"]
    env.close()


def test_evaluate_actions_mid_episode_of_the_sequential_env():
    env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False).unwrapped
    env.reset(seed=6)
    env.step(env.straight_action())
    actions = batch_for(env, 10)
    rewards, infos = env.evaluate_actions(actions)
    want_rewards, want_infos = steps_one_by_one(env, actions)
    np.testing.assert_array_equal(rewards, want_rewards)
    assert all(same_value(g, w) for g, w in zip(infos, want_infos, strict=True))
    assert {info["segment"] for info in infos} == {2}
    env.close()


@pytest.mark.parametrize("env_id", ["RoboTraj/ViaPoint2R-v0", "RoboTraj/SequentialVia2R-v0"])
def test_evaluate_actions_leaves_the_env_as_it_was(env_id):
    env, reference = (gym.make(env_id, physics=True).unwrapped for _ in range(2))
    env.reset(seed=8)
    reference.reset(seed=8)
    action = batch_for(env, 3)[0]
    env.evaluate_actions(batch_for(env, 16, seed=1))
    assert same_step(env.step(action), reference.step(action))
    assert same_step(env.reset(), reference.reset())  # the random generator did not move
    env.close()
    reference.close()


def test_with_physics_it_judges_as_the_env_without_physics_steps():
    with_physics = gym.make("RoboTraj/ViaPoint2R-v0", physics=True).unwrapped
    ideal = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    with_physics.reset(seed=2)
    ideal.reset(seed=2)
    actions = batch_for(ideal, 8)
    rewards, _ = with_physics.evaluate_actions(actions)
    np.testing.assert_array_equal(rewards, steps_one_by_one(ideal, actions)[0])
    with_physics.close()


def test_evaluate_actions_rejects_a_batch_of_the_wrong_shape():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.evaluate_actions(np.zeros((2, 4)))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(K, 4\) with K >= 1, got shape \(2, 3\)"):
        env.evaluate_actions(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"got shape \(0, 4\)"):
        env.evaluate_actions(np.zeros((0, 4)))
    rewards, infos = env.evaluate_actions(np.zeros(4))  # one action is a batch of one
    assert rewards.shape == (1,) and len(infos) == 1


# ---------------------------------------------------------------------- cem
def test_cem_finds_detours_the_straight_move_lacks():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    rng = np.random.default_rng(0)
    solved = straight_solved = 0
    seeds = range(100, 116)
    for seed in seeds:
        env.reset(seed=seed, options={"blocked": True})
        straight = env.straight_action()
        action = cem_action(env, rng)
        judged = env.evaluate_actions(np.vstack([straight, action]))[0]
        assert judged[1] >= judged[0]  # never worse than the straight action it starts from
        solved += env.step(action)[4]["success"]
        straight_solved += env.evaluate_actions(straight)[1][0]["success"]
    assert straight_solved == 0  # blocked episodes: the straight move collides
    assert solved >= 0.75 * len(seeds), solved


def test_the_oracle_is_at_least_the_heuristic_and_the_straight_action_on_every_episode():
    """The oracle's search starts from both, so on the judged rewards it never loses to either; over the same
    episodes it also does at least as well as the smaller cem search on average."""
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    rng = np.random.default_rng(1)
    gains = []
    for seed in range(200, 210):
        env.reset(seed=seed, options={"blocked": seed % 2 == 0})
        candidates = np.vstack([env.straight_action(), heuristic_action(env), cem_action(env, rng)])
        oracle = oracle_action(env, rng, population=32, elites=4, iterations=3)
        judged = env.evaluate_actions(np.vstack([candidates, oracle]))[0]
        assert judged[3] >= max(judged[0], judged[1]) - 1e-12, judged
        gains.append(judged[3] - judged[2])
    assert np.mean(gains) >= -0.02, gains  # a smaller search than cem's, yet not worse on average


def test_cem_rejects_bad_settings():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="elites must be at most population"):
        cem_action(env, rng, population=4, elites=5)
    with pytest.raises(ValueError, match="iterations must be an integer >= 1, got 0"):
        cem_action(env, rng, iterations=0)


def test_cli_evaluates_the_cem_baseline(tmp_path, capsys):
    import json

    from robotraj_gym.cli import main

    out = tmp_path / "cem.json"
    args = ["evaluate", "--baseline", "cem", "--episodes", "3", "--json", str(out)]
    assert main([*args, "--env-kwargs", '{"physics": false}']) == 0
    assert "| cem | RoboTraj/ViaPoint2R-v0 | 3 |" in capsys.readouterr().out
    assert json.loads(out.read_text())["episodes"] == 3
