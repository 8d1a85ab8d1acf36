"""Fuzz: 10,000 steps of random, NaN, inf, out-of-range and misshapen actions across the envs.

Whatever the action, every step of an env returns the same info keys and the same reward terms.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import robotraj_gym.envs  # noqa: F401 - registers the ids

# (id, kwargs, steps): mostly the fast kinematic mode, some physics and arm steps.
PLAN = [
    ("RoboTraj/ViaPoint2R-v0", {"physics": False}, 2900),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "planner": "cubic_via", "duration_action": True}, 1400),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "planner": "quintic_via", "via_frame": "absolute"}, 800),
    ("RoboTraj/ViaPoint2R-v0", {"physics": True}, 150),
    ("RoboTraj/SequentialVia2R-v0", {"physics": False}, 2500),
    ("RoboTraj/SequentialVia2R-v0", {"physics": False, "planner": "quintic_via", "duration_action": True}, 700),
    ("RoboTraj/SequentialVia2R-v0", {"physics": True}, 150),
    ("RoboTraj/LSPBTuning-v0", {"physics": False}, 1200),
    ("RoboTraj/LSPBTuning-v0", {"physics": True}, 150),
    ("RoboTraj/ViaPointArm-v0", {"physics": False, "robot": "xarm6"}, 60),
    ("RoboTraj/ViaPointArm-v0", {"physics": True}, 20),
    ("RoboTraj/ViaPointArm-v0", {"physics": False, "robot": "panda", "goal": "position"}, 30),
]
TOTAL = sum(steps for _, _, steps in PLAN)


def _action(rng, space):
    """A random action: in the Box half the time, else NaN, inf, out of range or the wrong size."""
    kind = rng.integers(8)
    a = rng.uniform(-1.0, 1.0, space.shape)
    if kind == 4:
        a[rng.integers(a.size)] = np.nan
    elif kind == 5:
        a[rng.integers(a.size)] = rng.choice([np.inf, -np.inf])
    elif kind == 6:
        a = a * rng.uniform(1.5, 1e6)
    elif kind == 7:
        a = rng.uniform(-1.0, 1.0, a.size + rng.choice([-1, 1]))
    return a, kind >= 4 and not (kind == 6 and np.abs(a).max() <= 1.0)


def test_the_plan_covers_ten_thousand_steps():
    assert TOTAL >= 10_000


@pytest.mark.parametrize("env_id,kwargs,steps", PLAN, ids=[f"{p[0].split('/')[1]}-{i}" for i, p in enumerate(PLAN)])
def test_fuzz(env_id, kwargs, steps):
    rng = np.random.default_rng(steps)
    env = gym.make(env_id, **kwargs).unwrapped  # unwrapped: the passive checker would warn on every bad action
    space = env.observation_space
    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    flagged = 0
    keys = env.info_keys() if hasattr(env, "info_keys") else None
    terms = None
    for _ in range(steps):
        action, invalid = _action(rng, env.action_space)
        obs, reward, terminated, truncated, info = env.step(action)
        keys = info.keys() if keys is None else keys
        terms = info["reward_terms"].keys() if terms is None else terms
        assert info.keys() == keys and info["reward_terms"].keys() == terms, (action, set(info) ^ set(keys))
        assert np.isfinite(obs).all() and obs.dtype == np.float32 and space.contains(obs)
        assert isinstance(reward, float) and np.isfinite(reward)
        assert isinstance(terminated, bool) and isinstance(truncated, bool)
        assert info["invalid_action"] == invalid
        if invalid:
            flagged += 1
            assert info["reward_terms"]["invalid"] < 0.0
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
    assert flagged > 0
    env.close()
