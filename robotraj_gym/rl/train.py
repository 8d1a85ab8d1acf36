"""Train a stable-baselines3 agent on a RoboTraj env: model, config, learning curve."""

from __future__ import annotations

import csv
import importlib.util
import json
import time
from dataclasses import dataclass
from pathlib import Path

from .config import EVAL_SEED_BASE, TrainConfig
from .evaluate import run_episodes, summarise

__all__ = ["train", "TrainResult", "load_model", "model_policy", "make_env_factory"]


def _algorithm(name: str):
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[name]


def make_env_factory(env_id: str, env_kwargs: dict):
    """A picklable zero-argument env constructor (SubprocVecEnv sends it to workers)."""
    return _EnvFactory(env_id, dict(env_kwargs))


@dataclass(frozen=True)
class _EnvFactory:
    env_id: str
    env_kwargs: dict

    def __call__(self):
        import gymnasium as gym

        import robotraj_gym  # noqa: F401  (registers the ids in a fresh worker)

        return gym.make(self.env_id, **self.env_kwargs)


def model_policy(model):
    def act(obs, env):
        action, _ = model.predict(obs, deterministic=True)
        return action

    return act


@dataclass(frozen=True)
class TrainResult:
    out: Path
    model_path: Path
    config_path: Path
    curve_csv: Path
    curve_png: Path
    final_success: float
    wall_seconds: float


def _vector_env(config: TrainConfig):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if config.n_envs > 1 else DummyVecEnv
    factory = make_env_factory(config.env_id, config.make_kwargs())
    return make_vec_env(factory, n_envs=config.n_envs, seed=config.seed, vec_env_cls=vec_cls)


def _curve_callback(config: TrainConfig, rows: list, csv_path: Path):
    from stable_baselines3.common.callbacks import BaseCallback

    seeds = [EVAL_SEED_BASE + i for i in range(config.eval_episodes)]
    factory = make_env_factory(config.env_id, config.make_kwargs())

    class CurveCallback(BaseCallback):
        """Evaluate the deterministic policy on fixed held-out seeds every ``eval_every`` steps."""

        def __init__(self):
            super().__init__()
            self._next = config.eval_every

        def _evaluate(self) -> None:
            episodes = run_episodes(factory, model_policy(self.model), seeds)
            ev = summarise("curve", config.env_id, episodes)
            rows.append(
                {
                    "timesteps": int(self.num_timesteps),
                    "success_rate": ev.success.mean,
                    "collision_rate": ev.collision.mean,
                    "mean_return": ev.episode_return.mean,
                    "wall_seconds": round(time.perf_counter() - started, 1),
                }
            )
            _write_csv(rows, csv_path)  # as it goes, so a long run can be watched

        def _on_step(self) -> bool:
            if self.num_timesteps >= self._next:
                self._next += config.eval_every
                self._evaluate()
            return True

        def _on_training_end(self) -> None:
            if not rows or rows[-1]["timesteps"] != self.num_timesteps:
                self._evaluate()

    started = time.perf_counter()
    return CurveCallback()


def _write_csv(rows: list, csv_path: Path) -> None:
    with csv_path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _write_curve(rows: list, csv_path: Path, png_path: Path, title: str) -> None:
    _write_csv(rows, csv_path)
    from matplotlib.figure import Figure

    steps = [r["timesteps"] for r in rows]
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(steps, [100 * r["success_rate"] for r in rows], "o-", color="C2", label="success (%)")
    ax.plot(steps, [100 * r["collision_rate"] for r in rows], "s--", color="C3", label="collisions (%)")
    ax.set_ylim(-2, 102)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("% of held-out episodes")
    ax.grid(True, alpha=0.3)
    twin = ax.twinx()
    twin.plot(steps, [r["mean_return"] for r in rows], color="C0", alpha=0.6, label="mean return")
    twin.set_ylabel("mean return")
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [line.get_label() for line in lines], loc="lower right")
    ax.set_title(title)
    fig.savefig(png_path, dpi=110)


def train(config: TrainConfig) -> TrainResult:
    """Train, evaluating on held-out seeds as it goes; write everything under ``config.out``."""
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    config_path = out / "config.json"
    config_path.write_text(json.dumps(config.to_json(), indent=2))
    hyper = config.model_kwargs()
    # SB3's own statistics go to out/sb3 (progress.csv, TensorBoard events when installed); without a
    # logger of our own SB3 would make an empty folder in the system's temp directory on every run.
    formats = ["csv"] + (["tensorboard"] if importlib.util.find_spec("tensorboard") else [])
    venv = _vector_env(config)
    rows: list = []
    curve_csv, curve_png = out / "curve.csv", out / "curve.png"
    started = time.perf_counter()
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    try:
        from stable_baselines3.common.logger import configure

        model = _algorithm(config.algo)("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, **hyper)
        model.set_logger(configure(str(out / "sb3"), formats))
        progress = config.progress_bar and importlib.util.find_spec("tqdm") and importlib.util.find_spec("rich")
        model.learn(total_timesteps=config.timesteps, callback=_curve_callback(config, rows, curve_csv), progress_bar=bool(progress))
    finally:
        venv.close()
        torch.set_num_threads(threads)
    wall = time.perf_counter() - started
    model_path = out / "model.zip"
    model.save(model_path)
    _write_curve(rows, curve_csv, curve_png, f"{config.algo.upper()} on {config.env_id} (seed {config.seed})")
    summary = {"final": rows[-1], "wall_seconds": wall}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return TrainResult(out, model_path, config_path, curve_csv, curve_png, float(rows[-1]["success_rate"]), wall)


def load_model(path: str | Path):
    """Load a saved model; the algorithm is read from the config.json beside it."""
    path = Path(path)
    config_path = path.with_name("config.json")
    algo = TrainConfig.load(config_path).algo if config_path.exists() else "ppo"
    return _algorithm(algo).load(path, device="cpu"), (TrainConfig.load(config_path) if config_path.exists() else None)
