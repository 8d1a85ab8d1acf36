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

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .baselines import baseline_policy
from .evaluate import held_out_seeds

__all__ = ["AgentEpisode", "AgentDemo", "agent_demo"]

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


def _verdict(s: dict) -> str:
    if s["infeasible"]:
        return "infeasible plan"
    word = "success" if s["success"] else ("collision" if s["collision"] else "missed the goal")
    return f"{word}, {s['duration']:.2f} s"


def _play(env, seed: int, policy) -> tuple[dict, np.ndarray, object, bool | None]:
    obs, reset_info = env.reset(seed=seed)
    _, reward, _, _, info = env.step(policy(obs, env.unwrapped))
    return _summary(info, reward), env.render(), info.get("log"), reset_info.get("blocked")


def _figure(episodes: list[AgentEpisode], title: str):
    from matplotlib.figure import Figure

    rows = len(episodes)
    fig = Figure(figsize=(8.0, 3.1 * rows + 0.6), layout="constrained")
    axes = np.atleast_2d(fig.subplots(rows, 2))
    for row, ep in zip(axes, episodes):
        for ax, frame, label, s in ((row[0], ep.straight_frame, "straight", ep.straight), (row[1], ep.learned_frame, "learned", ep.learned)):
            ax.imshow(frame)
            ax.set_xticks([])
            ax.set_yticks([])
            color = "C2" if s["success"] else "C3"
            ax.set_title(f"seed {ep.seed} - {label}: {_verdict(s)}", fontsize=9, color=color)
    fig.suptitle(title, fontsize=11)
    return fig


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
    import gymnasium as gym

    from ..sim import check_gui
    from .train import load_model, model_policy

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
            echo(f"seed {s}{' (straight move blocked)' if blocked else ''}: straight {_verdict(base)}; learned {_verdict(mine)}")
            if gif is not None and log is not None:
                frames += _replay_frames(env, log)
    finally:
        env.close()
    figure_path = gif_path = None
    if out is not None:
        figure_path = Path(out)
        figure_path.parent.mkdir(parents=True, exist_ok=True)
        algo = config.algo.upper() if config else "model"
        title = f"{algo} on {env_id}: held-out episodes, straight move vs learned via points" + ("" if physics else " (ideal tracking)")
        _figure(played, title).savefig(figure_path, dpi=100)
        echo(f"wrote {figure_path}")
    if gif is not None:
        from ..sim.render import write_frames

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
    from ..planning import Samples
    from ..sim.render import record_frames

    sim = env.unwrapped._world.sim
    program = Samples(log.t, log.q_des, log.qd_des, log.qdd_des)
    _, frames, _ = record_frames(sim, program, fps=20.0, width=_FRAME[0], height=_FRAME[1])
    return frames + [frames[-1]] * 10  # a pause before the next episode


def _replay_in_gui(env_id: str, kwargs: dict, seeds: list, policy) -> None:
    import time

    import gymnasium as gym

    env = gym.make(env_id, render_mode="human", **kwargs)
    try:
        for s in seeds:
            obs, _ = env.reset(seed=s)
            env.step(policy(obs, env.unwrapped))
            time.sleep(1.0)
    finally:
        env.close()
