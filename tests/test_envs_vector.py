"""The envs in subprocess vector envs, and the same seed giving the same episodes in two processes."""

from __future__ import annotations

import functools
import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import SubprocVecEnv

import robotraj_gym.envs  # noqa: F401 - registers the ids

# "module:id" ids: a worker started by forkserver imports the package itself.
FAST = {
    "RoboTraj/ViaPoint2R-v0": {"physics": False},
    "RoboTraj/SequentialVia2R-v0": {"physics": False},
    "RoboTraj/ViaPointArm-v0": {"physics": False, "robot": "xarm6"},
    "RoboTraj/LSPBTuning-v0": {},
}
# forkserver: a clean worker process (PyBullet clients of this process are not inherited)
START_METHOD = "forkserver"


def _make(env_id, kwargs):
    return functools.partial(gym.make, f"robotraj_gym:{env_id}", **kwargs)


@pytest.mark.parametrize("env_id", list(FAST))
def test_gymnasium_async_vector_env(env_id):
    envs = gym.vector.AsyncVectorEnv([_make(env_id, FAST[env_id])] * 2, context=START_METHOD)
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, *envs.single_observation_space.shape) and obs.dtype == np.float32
        for k in range(3):
            obs, reward, _terminated, _truncated, info = envs.step(envs.action_space.sample())
            assert np.isfinite(obs).all() and np.isfinite(reward).all()
            # Gymnasium's next-step autoreset: after a one-step episode the next step is a reset
            assert "success" in info if k == 0 else True
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", list(FAST))
def test_sb3_subproc_vec_env(env_id):
    envs = SubprocVecEnv([_make(env_id, FAST[env_id])] * 2, start_method=START_METHOD)
    try:
        envs.seed(7)
        obs = envs.reset()
        assert obs.shape == (2, *envs.observation_space.shape)
        for _ in range(3):
            actions = np.stack([envs.action_space.sample() for _ in range(2)])
            obs, reward, _done, infos = envs.step(actions)
            assert np.isfinite(obs).all() and np.isfinite(reward).all() and len(infos) == 2
    finally:
        envs.close()


_EPISODES = """
import json, sys
import gymnasium as gym
import numpy as np
import robotraj_gym.envs

def trace(env_id, kwargs, seeds):
    env = gym.make(env_id, **kwargs)
    out = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        rows = [obs.tolist()]
        done = False
        while not done:
            obs, reward, terminated, truncated, step = env.step(env.action_space.sample())
            numbers = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in step.items()
                       if isinstance(v, (bool, int, float, str, np.ndarray))}
            rows.append([obs.tolist(), reward, terminated, truncated, numbers])
            done = terminated or truncated
        out.append(rows)
    env.close()
    return out

cases = json.loads(sys.argv[1])
with open(sys.argv[2], "w") as out:  # not stdout: PyBullet prints there
    json.dump([trace(env_id, kwargs, seeds) for env_id, kwargs, seeds in cases], out)
"""

_CASES = [
    ["RoboTraj/ViaPoint2R-v0", {"physics": False}, [0, 1, 2, 3]],
    ["RoboTraj/ViaPoint2R-v0", {}, [4, 5]],
    ["RoboTraj/SequentialVia2R-v0", {}, [6, 7]],
    ["RoboTraj/ViaPointArm-v0", {"physics": False}, [8]],
    ["RoboTraj/LSPBTuning-v0", {}, [9, 10]],
]


def _run_episodes(path) -> str:
    subprocess.run(
        [sys.executable, "-c", _EPISODES, json.dumps(_CASES), str(path)], capture_output=True, timeout=300, check=True
    )
    return path.read_text()


def test_same_seed_gives_identical_episodes_in_two_processes(tmp_path):
    first, second = _run_episodes(tmp_path / "first.json"), _run_episodes(tmp_path / "second.json")
    assert first == second
    traces = json.loads(first)
    assert len(traces) == len(_CASES) and all(traces)


def test_execution_logs_cross_process_boundaries():
    envs = gym.vector.AsyncVectorEnv(
        [_make("RoboTraj/ViaPoint2R-v0", {"physics": False, "return_log": True})] * 2, context=START_METHOD
    )
    try:
        envs.reset(seed=[3, 4])
        _, _, _, _, info = envs.step(envs.action_space.sample())
        assert all(log.ticks > 0 for log in info["log"])
    finally:
        envs.close()
