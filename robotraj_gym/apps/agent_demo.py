"""``robotraj demo agent``: what a trained policy does, next to the straight move, on held-out episodes.

For each of a few held-out seeds (the ones ``robotraj evaluate`` uses) the
episode is played twice from the same reset: once with the straight-line
baseline and once with the model's deterministic action. Both executed
trajectories are rendered top-down with the tool path (orange), the via
points (blue) and the goal (green), side by side in one PNG, captioned with
what happened. ``gif`` also writes the learned runs, one after the other,
as an animation; ``gui`` replays them in PyBullet's window.

By default the episodes run with physics (the 5 ms servo loop, even when
the model was trained with ``physics=False``): the demo shows what the
learned via points do on the simulated motors.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from .. import envs as _envs  # noqa: F401 - registers the RoboTraj/... ids
from ..planning import Samples
from ..plotting.agents import episode_verdict, plot_agent_episodes
from ..rl import baseline_policy, held_out_seeds, load_model, model_policy
from ..sim import check_gui
from ..sim.render import record_frames, write_frames

__all__ = ["AgentDemo", "AgentEpisode", "agent_demo"]

_FRAME = (320, 240)


@dataclass(frozen=True)
class AgentEpisode:
    seed: int
    blocked: bool | None
    learned: dict  # success, collision, duration, min_clearance, reward
    straight: dict
    learned_frame: np.ndarray
    straight_frame: np.ndarray
    learned_log: object  # ExecutionLog of the learned run


@dataclass(frozen=True)
class AgentDemo:
    env_id: str
    episodes: tuple
    figure: Path | None
    gif: Path | None


def _summary(info: dict, reward: float) -> dict:
    return {
        "success": bool(info.get("success", False)),
        "collision": bool(info.get("collision", False)),
        "infeasible": bool(info.get("infeasible", False)),
        "duration": float(info.get("duration", 0.0)),
        "min_clearance": float(info.get("min_clearance", float("inf"))),
        "reward": float(reward),
    }


def _play(env, seed: int, policy) -> tuple[dict, np.ndarray, object, bool | None]:
    obs, reset_info = env.reset(seed=seed)
    _, reward, _, _, info = env.step(policy(obs, env.unwrapped))
    return _summary(info, reward), env.render(), info.get("log"), reset_info.get("blocked")


def agent_demo(
    model,
    out=None,
    gif=None,
    gui: bool = False,
    *,
    episodes: int = 3,
    seed: int = 0,
    physics: bool = True,
    echo: Callable[[str], None] = print,
) -> AgentDemo:
    """Play ``episodes`` held-out episodes with the model at ``model`` (a model.zip of ``robotraj train``).

    Writes the side-by-side PNG to ``out`` (None: none) and the learned runs
    as one GIF to ``gif``; ``gui`` replays them in PyBullet's window. Returns
    what happened per episode.
    """
    if int(episodes) < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes!r}")
    if gui:
        check_gui()  # fail before the work, not after it
    loaded, config = load_model(model)
    env_id = config.env_id if config else "RoboTraj/ViaPoint2R-v0"
    kwargs = {**(config.env_kwargs if config else {}), "physics": bool(physics), "return_log": True}
    learned, straight = model_policy(loaded), baseline_policy("straight")
    env = gym.make(env_id, render_mode="rgb_array", render_size=_FRAME, **kwargs)
    played, frames, frame_rate = [], [], 20.0
    try:
        for s in held_out_seeds(seed, episodes):
            base, base_frame, _, blocked = _play(env, s, straight)
            mine, frame, log, _ = _play(env, s, learned)
            played.append(AgentEpisode(s, blocked, mine, base, frame, base_frame, log))
            echo(
                f"seed {s}{' (straight move blocked)' if blocked else ''}: straight {episode_verdict(base)}; learned {episode_verdict(mine)}"
            )
            if gif is not None and log is not None:
                frames += _replay_frames(env, log)
    finally:
        env.close()
    figure_path = gif_path = None
    if out is not None:
        figure_path = Path(out)
        figure_path.parent.mkdir(parents=True, exist_ok=True)
        algo = config.algo.upper() if config else "model"
        title = f"{algo} on {env_id}: held-out episodes, straight move vs learned via points" + (
            "" if physics else " (ideal tracking)"
        )
        plot_agent_episodes(played, title).savefig(figure_path, dpi=100)
        echo(f"wrote {figure_path}")
    if gif is not None:
        if frames:
            gif_path = Path(gif)
            write_frames(gif_path, frames, frame_rate)
            echo(f"wrote {gif_path}")
        else:
            echo("no GIF: this env does not return execution logs")
    if gui:
        _replay_in_gui(env_id, kwargs, [ep.seed for ep in played], learned)
    return AgentDemo(env_id, tuple(played), figure_path, gif_path)


def _replay_frames(env, log) -> list:
    """The learned run again, frame by frame, on the env's own simulator (obstacles of the episode in place)."""
    sim = env.unwrapped.world.sim
    program = Samples(log.t, log.q_des, log.qd_des, log.qdd_des)
    _, frames, _ = record_frames(sim, program, fps=20.0, width=_FRAME[0], height=_FRAME[1])
    return frames + [frames[-1]] * 10  # a pause before the next episode


def _replay_in_gui(env_id: str, kwargs: dict, seeds: list, policy) -> None:
    env = gym.make(env_id, render_mode="human", **kwargs)
    try:
        for s in seeds:
            obs, _ = env.reset(seed=s)
            env.step(policy(obs, env.unwrapped))
            time.sleep(1.0)
    finally:
        env.close()
