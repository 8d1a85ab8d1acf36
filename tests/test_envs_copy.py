"""Copies (deepcopy, pickle, cloudpickle) and saved states of every env (issue K item 2).

A copy must be an env of its own in the same state: its next step equals
the original's, and nothing done to the copy (stepping, resetting, closing,
deleting it) changes what the original does, checked against a reference
env that was never copied. Saved states go back to the same step.
"""

from __future__ import annotations

import copy
import gc
import math
import pickle
import warnings

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import robotraj_gym.envs  # noqa: F401 - registers the ids

COPIES = {
    "deepcopy": copy.deepcopy,
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}

# id, extra kwargs, steps taken before the copy for a mid-episode copy
ENVS = {
    "RoboTraj/ViaPoint2R-v0": ({}, 0),
    "RoboTraj/SequentialVia2R-v0": ({}, 2),
    "RoboTraj/ViaPointArm-v0": ({"robot": "kuka_iiwa"}, 0),
    "RoboTraj/LSPBTuning-v0": ({}, 0),
}
ARM = "RoboTraj/ViaPointArm-v0"


def same_value(a, b) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype.kind in "fc" or b.dtype.kind in "fc":
            return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=True))
        return bool(np.array_equal(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


def same_step(x, y) -> bool:
    """Two ``step`` results are the same: observation, reward, flags and every info value."""
    return all(same_value(u, v) for u, v in zip(x, y, strict=True))


def actions(env, count: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape
    return [(0.4 * rng.uniform(-1.0, 1.0, size=shape)).astype(np.float32) for _ in range(count)]


def fresh(env_id: str, physics: bool, seed: int = 3, **extra):
    kwargs, _ = ENVS[env_id]
    env = gym.make(env_id, physics=physics, **kwargs, **extra)
    env.reset(seed=seed)
    return env


def check_copy(env_id: str, physics: bool, method: str, steps_before: int) -> None:
    original, reference = fresh(env_id, physics), fresh(env_id, physics)
    acts = actions(original, steps_before + 2)
    for a in acts[:steps_before]:
        assert same_step(original.step(a), reference.step(a))
    clone = COPIES[method](original)
    from_clone = clone.step(acts[steps_before])
    # the clone goes its own way, then is closed and dropped: the original must not notice
    clone.reset(seed=11)
    clone.step(acts[-1])
    clone.close()
    del clone
    gc.collect()
    from_original = original.step(acts[steps_before])
    assert same_step(from_original, reference.step(acts[steps_before])), "the copy changed the original"
    assert same_step(from_clone, from_original), "the copy's step differs from the original's"
    original.reset(seed=5)  # the original still resets and steps (its PyBullet client is its own)
    reference.reset(seed=5)
    assert same_step(original.step(acts[0]), reference.step(acts[0]))
    original.close()
    reference.close()


EVERY_ENV = [
    pytest.param(env_id, physics, method, id=f"{env_id.split('/')[1]}-{'physics' if physics else 'kinematic'}-{method}")
    for env_id in ENVS
    for physics in (False, True)
    for method in COPIES
]


@pytest.mark.parametrize(("env_id", "physics", "method"), EVERY_ENV)
def test_copy_at_reset_is_independent_and_equal(env_id, physics, method):
    check_copy(env_id, physics, method, steps_before=0)


@pytest.mark.parametrize("physics", [False, True])
@pytest.mark.parametrize("method", list(COPIES))
def test_copy_mid_episode_is_independent_and_equal(physics, method):
    # the sequential env is the one with a middle: the arm is moving when the copy is made
    check_copy("RoboTraj/SequentialVia2R-v0", physics, method, steps_before=ENVS["RoboTraj/SequentialVia2R-v0"][1])


@pytest.mark.parametrize("env_id", [e for e in ENVS if e != ARM])
def test_copy_after_the_episode_ended_steps_the_same(env_id):
    original = fresh(env_id, physics=True)
    acts = actions(original, 8)
    ended = False
    for a in acts:
        _, _, terminated, truncated, _ = original.step(a)
        if terminated or truncated:
            ended = True
            break
    assert ended
    clone = copy.deepcopy(original)
    assert same_step(clone.reset(seed=2), original.reset(seed=2))
    assert same_step(clone.step(acts[0]), original.step(acts[0]))


def test_copy_before_reset_is_unusable_like_the_original():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    clone = copy.deepcopy(env)
    with pytest.raises(RuntimeError, match="reset"):
        clone.step(clone.action_space.sample())
    assert same_step(clone.reset(seed=1), env.reset(seed=1))


def test_env_with_a_window_refuses_to_copy():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # no display here: the env falls back to DIRECT
        env = gym.make("RoboTraj/ViaPoint2R-v0", physics=True, render_mode="human").unwrapped
        env.reset(seed=0)
        with pytest.raises(TypeError, match="render_mode='human'"):
            copy.deepcopy(env)
        with pytest.raises(TypeError, match="render_mode='human'"):
            pickle.dumps(env)
        env.step(env.action_space.sample())  # the failed copy left the original working
    env.close()


def test_simulator_itself_refuses_to_copy():
    from robotraj_gym.sim import Simulator

    with Simulator("planar2r") as sim:
        with pytest.raises(TypeError, match="PyBullet client"):
            copy.deepcopy(sim)
        sim.reset([0.1, 0.2])  # still connected
        assert np.allclose(sim.joint_state()[0], [0.1, 0.2])


# ------------------------------------------------------------- saved states
@pytest.mark.parametrize("env_id", list(ENVS))
def test_restore_state_repeats_the_step(env_id):
    env = fresh(env_id, physics=env_id != ARM).unwrapped
    a = actions(env, 1)[0]
    state = env.save_state()
    first = env.step(a)
    env.restore_state(state)
    assert same_step(env.step(a), first)
    env.restore_state(state)  # a state stays saved
    assert same_step(env.step(a), first)
    env.remove_state(state)
    with pytest.raises(KeyError, match=f"state_id {state}"):
        env.restore_state(state)
    with pytest.raises(KeyError, match="saved: none"):
        env.remove_state(state)
    env.close()


@pytest.mark.parametrize("physics", [False, True])
def test_restore_state_mid_episode_and_across_resets(physics):
    env = fresh("RoboTraj/SequentialVia2R-v0", physics).unwrapped
    acts = actions(env, 6, seed=4)
    env.step(acts[0])
    env.step(acts[1])
    middle = env.save_state()
    after = [env.step(a) for a in acts[2:4]]
    start = env.scenario.start.copy()
    env.reset(seed=77)  # another episode, other obstacles
    assert not np.array_equal(env.scenario.start, start)
    env.restore_state(middle)
    assert np.array_equal(env.scenario.start, start)
    assert all(same_step(env.step(a), want) for a, want in zip(acts[2:4], after, strict=True))
    env.close()


def test_saved_states_travel_with_a_copy_and_stay_separate():
    env = fresh("RoboTraj/ViaPoint2R-v0", physics=True).unwrapped
    a = actions(env, 1)[0]
    state = env.save_state()
    first = env.step(a)
    clone = copy.deepcopy(env)
    clone.reset(seed=8)
    clone.restore_state(state)
    assert same_step(clone.step(a), first)
    clone.remove_state(state)
    env.restore_state(state)  # removing the copy's state kept the original's
    assert same_step(env.step(a), first)
    assert env.save_state() != state  # ids are never reused
    clone.close()
    env.close()
