"""Run episodes of the via-point environment with the straight move and the heuristic baseline.

Run: python examples/env.py
"""

import gymnasium as gym

import robotraj_gym.envs  # noqa: F401 - importing it registers the RoboTraj/... env ids
from robotraj_gym.rl import baseline_policy

env = gym.make("RoboTraj/ViaPoint2R-v0")
print("observation", env.observation_space.shape, "action", env.action_space)

for name in ("straight", "heuristic"):
    act = baseline_policy(name, seed=0)
    successes = 0
    for seed in range(10):
        obs, info = env.reset(seed=seed)
        obs, reward, terminated, truncated, info = env.step(act(obs, env.unwrapped))  # baselines read the task
        successes += bool(info["success"])
    print(f"{name:9s}: {successes}/10 episodes reach the goal without touching an obstacle")
env.close()
