"""Trustworthy episodes (issue K item 3): the same episodes whatever the action settings, stable info keys,
specs with step limits, a duration action that is feasible everywhere, the autoreset mode declared."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs import ENV_IDS, MAX_EPISODE_STEPS
from robotraj_gym.envs._common import minimum_durations
from robotraj_gym.planning import InfeasibleTrajectoryError, lspb_via
from robotraj_gym.rl import held_out_seeds

# The four action settings of the issue: the defaults, a smaller via range, a smaller one with more via
# points, another planner with the duration entry.
SETTINGS = [
    {},
    {"via_range": 0.5},
    {"via_range": 0.3, "n_vias": 3},
    {"planner": "cubic_via", "duration_action": True},
]


def _episode(env) -> tuple:
    s = env.unwrapped.scenario
    return (
        s.start.tolist(),
        s.goal.tolist(),
        [(o.kind, o.position, o.size) for o in s.obstacles],
        s.blocked,
    )


def _episodes(env, seeds, follow_on: int = 0) -> list:
    """The episode of every seed, then ``follow_on`` more from the stream the last reset left."""
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append(_episode(env))
    for _ in range(follow_on):
        env.reset()
        out.append(_episode(env))
    return out


# ------------------------------------------------------- scenario independence
def test_2r_episodes_do_not_depend_on_the_action_settings():
    # before the fix 12 of 100 held-out seeds changed with via_range=0.5 and 18 with 0.3
    seeds = held_out_seeds(0, 32)
    reference = None
    for kwargs in [*SETTINGS, {"speed_fraction": 0.9, "max_acceleration": 8.0, "via_frame": "absolute"}]:
        env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, **kwargs)
        got = _episodes(env, seeds, follow_on=8)
        env.close()
        if reference is None:
            reference = got
            assert 0 < sum(e[3] for e in got) < len(got)  # blocked and free episodes both occur
        assert got == reference, kwargs
    # SequentialVia2R draws the same episodes, whatever its own action settings
    for kwargs in ({}, {"planner": "quintic_via", "duration_action": True, "via_range": 0.2}):
        env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False, **kwargs)
        assert _episodes(env, seeds, follow_on=8) == reference, kwargs
        env.close()


def test_2r_world_settings_still_change_the_episodes():
    seeds = held_out_seeds(0, 10)
    first = _episodes(gym.make("RoboTraj/ViaPoint2R-v0", physics=False), seeds)
    fewer = _episodes(gym.make("RoboTraj/ViaPoint2R-v0", physics=False, n_obstacles=(1, 1)), seeds)
    assert first != fewer and all(len(e[2]) == 1 for e in fewer)


def test_arm_episodes_do_not_depend_on_the_action_settings():
    seeds = held_out_seeds(0, 4)  # about 0.1 s a reset: few seeds
    reference = None
    for kwargs in SETTINGS:
        env = gym.make("RoboTraj/ViaPointArm-v0", physics=False, **kwargs)
        got = _episodes(env, seeds, follow_on=2)
        env.close()
        reference = got if reference is None else reference
        assert got == reference, kwargs


def test_own_witnesses_succeed_and_the_reference_one_is_kept():
    seeds = held_out_seeds(0, 12)
    default = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    other = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, via_range=0.5, n_vias=3).unwrapped
    found = 0
    for seed in seeds:
        default.reset(seed=seed)
        other.reset(seed=seed)
        np.testing.assert_array_equal(default.scenario.witness, default.scenario.extra["reference_witness"])
        witness = other.scenario.witness
        if witness is not None:  # an action of the env's own space, checked with its own planner
            assert witness.shape == other.action_space.shape
            assert other.step(witness)[4]["success"], seed
            found += 1
    assert found >= len(seeds) - 3
    default.close()
    other.close()


# ------------------------------------------------------------------ info keys
KEY_CASES = [
    ("RoboTraj/ViaPoint2R-v0", {"physics": False}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "duration_action": True, "return_log": True}),
    ("RoboTraj/SequentialVia2R-v0", {"physics": False}),
    ("RoboTraj/SequentialVia2R-v0", {"physics": False, "duration_action": True, "return_log": True}),
    ("RoboTraj/ViaPointArm-v0", {"physics": False, "robot": "xarm6"}),
    ("RoboTraj/LSPBTuning-v0", {"physics": False, "return_log": True}),
]


def _bad_action(rng, space, kind):
    a = rng.uniform(-1.0, 1.0, space.shape)
    if kind == "nan":
        a[rng.integers(a.size)] = np.nan
    elif kind == "inf":
        a[rng.integers(a.size)] = -np.inf
    elif kind == "big":
        a = a * 40.0
    elif kind == "short":
        a = a[:-1]
    return a


@pytest.mark.parametrize("env_id,kwargs", KEY_CASES, ids=[f"{c[0].split('/')[1]}-{i}" for i, c in enumerate(KEY_CASES)])
def test_every_step_returns_the_same_info_keys(env_id, kwargs):
    env = gym.make(env_id, **kwargs).unwrapped
    rng = np.random.default_rng(7)
    kinds = ["ok", "nan", "ok", "inf", "big", "short", "zigzag"]
    steps = 14 if "Arm" in env_id else 60
    env.reset(seed=0)
    keys = terms = None
    nan_step = None
    for i in range(steps):
        kind = kinds[i % len(kinds)]
        action = (
            np.where(np.arange(env.action_space.shape[0]) % 2, -0.95, 0.95)
            if kind == "zigzag"
            else _bad_action(rng, env.action_space, kind)
        )
        _, reward, terminated, truncated, info = env.step(action)
        keys = set(info) if keys is None else keys
        terms = set(info["reward_terms"]) if terms is None else terms
        assert set(info) == keys, (kind, set(info) ^ keys)
        assert set(info["reward_terms"]) == terms, (kind, set(info["reward_terms"]) ^ terms)
        assert reward == pytest.approx(sum(info["reward_terms"].values()))
        if kind == "nan":
            nan_step = info
        if terminated or truncated:
            env.reset(seed=int(rng.integers(1 << 20)))
    if hasattr(env, "info_keys"):
        assert keys == set(env.info_keys())
    assert ("log" in keys) == kwargs.get("return_log", False)
    assert nan_step["invalid_action"] and nan_step.get("log", None) is None
    if "penetration" in keys:  # what only an executed motion defines is NaN when nothing ran
        for key in ("penetration", "acceleration_cost", "jerk_cost", "via_error"):
            assert math.isnan(nan_step[key]), key
        assert nan_step["duration"] == 0.0 and nan_step["collision"] is False
    env.close()


# ------------------------------------------------------------ specs, autoreset
def test_every_spec_has_max_episode_steps_and_the_sequential_limit_is_its_segments():
    for env_id in ENV_IDS:
        assert gym.spec(env_id).max_episode_steps == MAX_EPISODE_STEPS[env_id] >= 1
    assert gym.spec("RoboTraj/SequentialVia2R-v0").max_episode_steps == 8
    env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False, max_step=0.05, snap_radius=0.01)
    assert env.unwrapped.max_segments == 8
    env.reset(seed=4, options={"blocked": False})
    ends = [env.step(np.zeros(2, dtype=np.float32))[2:4] for _ in range(8)]
    assert ends[:7] == [(False, False)] * 7 and ends[7] == (False, True)  # cut at 8 steps, by the env and the spec
    env.close()
    one = gym.make("RoboTraj/ViaPoint2R-v0", physics=False)
    one.reset(seed=0)
    _, _, terminated, truncated, _ = one.step(one.action_space.sample())
    assert terminated and truncated  # the TimeLimit of 1 marks the single step truncated too
    one.close()


def test_the_autoreset_mode_is_declared_and_same_step_runs_an_episode_every_step():
    for env_id in ENV_IDS:
        kwargs = {"physics": False, **({"robot": "xarm6"} if "Arm" in env_id else {})}
        env = gym.make(env_id, **kwargs)
        assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
        env.close()

    def finished(mode: AutoresetMode) -> int:
        make = [lambda: gym.make("RoboTraj/ViaPoint2R-v0", physics=False)] * 2
        envs = SyncVectorEnv(make, autoreset_mode=mode)
        envs.reset(seed=[1, 2])
        envs.action_space.seed(0)
        done = 0
        for _ in range(6):
            _, _, terminated, _, info = envs.step(envs.action_space.sample())
            done += int(terminated.sum())
        if mode is AutoresetMode.SAME_STEP:
            assert "final_info" in info and "final_obs" in info
        envs.close()
        return done

    assert finished(AutoresetMode.NEXT_STEP) == 6  # every other step of each env is a reset
    assert finished(AutoresetMode.SAME_STEP) == 12  # every step an episode


def test_the_documented_make_vec_call_runs():
    envs = gym.make_vec(
        "RoboTraj/ViaPoint2R-v0",
        num_envs=2,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        physics=False,
    )
    envs.reset(seed=0)
    _, _, terminated, _, info = envs.step(envs.action_space.sample())
    assert terminated.all() and "final_info" in info
    envs.close()


# ------------------------------------------------------------- duration action
ENTRIES = np.linspace(-1.0, 1.0, 21)


@pytest.mark.parametrize("planner", ["lspb_via", "cubic_via", "quintic_via"])
def test_the_duration_action_is_feasible_over_its_whole_range(planner):
    # before: with lspb_via the entry -1 (half the nominal timing) was infeasible in 100 of 100 episodes
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, duration_action=True, planner=planner).unwrapped
    nominal = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, planner=planner).unwrapped
    rng = np.random.default_rng(3)
    faster = 0
    seeds = held_out_seeds(0, 4)
    for seed in seeds:
        env.reset(seed=seed)
        nominal.reset(seed=seed)
        straight = env.straight_action()
        for vias in (straight[:-1], rng.uniform(-1.0, 1.0, straight.size - 1)):
            durations = []
            for entry in ENTRIES:
                info = env.step(np.append(vias, entry).astype(np.float32))[4]
                assert not info["infeasible"], (seed, entry, info["message"])
                t_min, stretch = info["minimum_duration"], info["duration_stretch"]
                assert stretch == pytest.approx(2.0 + entry)
                assert info["duration"] == pytest.approx(stretch * t_min, abs=0.006)  # one servo tick
                durations.append(info["duration"])
            assert np.all(np.diff(durations) > 0.0)
            assert durations[-1] == pytest.approx(3.0 * durations[0], rel=0.01)
        # the straight move at the fastest entry beats the nominal timing: the action can speed a move up
        fastest = env.step(np.append(straight[:-1], -1.0).astype(np.float32))[4]["duration"]
        faster += fastest < nominal.step(nominal.straight_action())[4]["duration"] - 1e-9
        # and straight_action() asks for the nominal duration itself (where 1 to 3 times T_min reaches it)
        asked, usual = env.step(straight)[4]["duration"], nominal.step(nominal.straight_action())[4]["duration"]
        if -1.0 < straight[-1] < 1.0:
            assert asked == pytest.approx(usual, abs=0.011)
        else:
            assert straight[-1] == -1.0 and asked >= usual  # the nominal plan is faster than this path's T_min
    if planner == "lspb_via":
        assert faster == len(seeds)
    env.close()
    nominal.close()


def test_the_fastest_lspb_keeps_to_the_speed_limit_and_is_minimal():
    rng = np.random.default_rng(11)
    v_limit, acc = np.array([3.0, 3.0]), np.array([4.0, 4.0])
    for _ in range(40):
        points = rng.uniform(-2.5, 2.5, (int(rng.integers(3, 7)), 2))
        fastest = minimum_durations(points, "lspb_via", v_limit=v_limit, acc=acc)
        for stretch in (1.0, 1.5, 3.0):
            plan = lspb_via(points, durations=fastest * stretch, acc=acc)
            assert np.abs(plan.facts["v"]).max() <= 3.0 * (1 + 1e-9)
        # never slower than the planner's own timing at the same limits
        assert fastest.sum() <= lspb_via(points, v_max=v_limit, acc=acc).duration * (1 + 1e-9)
        # 1 % shorter breaks a blend or the speed limit
        try:
            squeezed = lspb_via(points, durations=0.99 * fastest, acc=acc)
        except InfeasibleTrajectoryError:
            continue
        assert np.abs(squeezed.facts["v"]).max() > 3.0


def test_the_sequential_duration_action_is_feasible_over_its_whole_range():
    env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False, duration_action=True, planner="quintic_via").unwrapped
    for seed in held_out_seeds(0, 3):
        for entry in ENTRIES[::2]:
            env.reset(seed=seed)
            done = False
            while not done:
                action = np.append(env.straight_action()[:2], entry).astype(np.float32)
                _, _, terminated, truncated, info = env.step(action)
                assert not info["infeasible"], info["message"]
                assert info["duration_stretch"] == pytest.approx(2.0 + entry)
                assert info["duration"] >= info["minimum_duration"] * info["duration_stretch"] - 1e-9
                done = terminated or truncated
    env.close()
