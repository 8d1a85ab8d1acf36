"""Train a stable-baselines3 agent on a RoboTraj env: model, config, learning curve (CSV).

The curve's picture is drawn by :func:`robotraj_gym.plotting.agents.plot_learning_curve`;
``robotraj train`` (:func:`robotraj_gym.apps.training.train`) writes it beside the CSV.
"""

from __future__ import annotations

import importlib.util
import json
import time
from pathlib import Path

import gymnasium as gym

from .. import envs as _envs  # noqa: F401 - registers the RoboTraj/... ids (also in a fresh SubprocVecEnv worker)
from ._runs import TrainResult, make_env_factory
from ._runs import write_curve_csv as _write_csv
from .config import EVAL_SEED_BASE, TrainConfig
from .evaluate import run_episodes, summarise

__all__ = [
    "TrainResult",
    "TrainSetupError",
    "check_env_id",
    "check_setup",
    "load_model",
    "make_env_factory",
    "model_policy",
    "train",
]


def _algorithm(name: str):
    import stable_baselines3 as sb3  # lazy: stable-baselines3 (and torch) is the optional "rl" extra

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[name]


def model_policy(model):
    def act(obs, env):
        action, _ = model.predict(obs, deterministic=True)
        return action

    return act


def _vector_env(config: TrainConfig):
    # lazy: stable-baselines3 is the optional "rl" extra
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = SubprocVecEnv if config.n_envs > 1 else DummyVecEnv
    factory = make_env_factory(config.env_id, config.make_kwargs())
    return make_vec_env(factory, n_envs=config.n_envs, seed=config.seed, vec_env_cls=vec_cls)


def _curve_callback(config: TrainConfig, rows: list, csv_path: Path):
    from stable_baselines3.common.callbacks import BaseCallback  # lazy: the optional "rl" extra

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


def train(config: TrainConfig) -> TrainResult:
    """Train, evaluating on held-out seeds as it goes; write everything under ``config.out``."""
    if config.algo == "bandit":
        from .bandit import train_bandit  # its own learner: no sb3 model or vector env

        return train_bandit(config)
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
    curve_csv = out / "curve.csv"
    started = time.perf_counter()
    import torch  # lazy: torch comes with the optional "rl" extra

    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    try:
        from stable_baselines3.common.logger import configure  # lazy: the optional "rl" extra

        model = _algorithm(config.algo)(config.policy, venv, seed=config.seed, device="cpu", verbose=0, **hyper)
        model.set_logger(configure(str(out / "sb3"), formats))
        progress = config.progress_bar and importlib.util.find_spec("tqdm") and importlib.util.find_spec("rich")
        model.learn(
            total_timesteps=config.timesteps,
            callback=_curve_callback(config, rows, curve_csv),
            progress_bar=bool(progress),
        )
    finally:
        venv.close()
        torch.set_num_threads(threads)
    wall = time.perf_counter() - started
    model_path = out / "model.zip"
    model.save(model_path)
    _write_csv(rows, curve_csv)
    summary = {"final": rows[-1], "wall_seconds": wall}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return TrainResult(out, model_path, config_path, curve_csv, float(rows[-1]["success_rate"]), wall, tuple(rows))


class TrainSetupError(ValueError):
    """A training run that cannot start: what is wrong, with the nearest valid name where there is one."""


def _nearest(name: str, known) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _init_parameters(cls) -> set[str]:
    """Keyword names ``cls.__init__`` takes (its own and, through ``**kwargs``, its bases')."""
    import inspect

    names: set[str] = set()
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        params = inspect.signature(init).parameters.values()
        names |= {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)} - {"self"}
        if not any(p.kind is p.VAR_KEYWORD for p in params):
            break
    return names


def check_env_id(env_id: str) -> None:
    """Refuse an env id that is not registered (:class:`TrainSetupError`, with the nearest RoboTraj id)."""
    if env_id not in gym.registry:
        ids = [i for i in gym.registry if i.startswith("RoboTraj/")]
        raise TrainSetupError(f"unknown env id {env_id!r}{_nearest(env_id, ids)}; RoboTraj ids: {', '.join(ids)}")


def check_setup(config: TrainConfig, *, overwrite: bool = False, engine: str = "sb3") -> None:
    """Refuse, before anything is written, a run that cannot start (:class:`TrainSetupError`).

    The env id must be registered, every env kwarg a parameter of the env's
    constructor, every (sb3) hyperparameter one of the algorithm's, and
    ``config.out`` new or empty unless ``overwrite``.
    """
    from gymnasium.envs.registration import load_env_creator

    check_env_id(config.env_id)
    spec = gym.spec(config.env_id)
    creator = load_env_creator(spec.entry_point) if isinstance(spec.entry_point, str) else spec.entry_point
    if isinstance(creator, type):
        known = _init_parameters(creator)
        for name in config.make_kwargs():
            if name not in known:
                raise TrainSetupError(
                    f"env kwarg {name!r} is not a setting of {config.env_id}{_nearest(name, known)}; "
                    f"it takes: {', '.join(sorted(known))}"
                )
    if config.algo == "bandit":
        _check_bandit(config)
    elif engine == "sb3":
        known = _init_parameters(_algorithm(config.algo))
        for name in config.resolved_hyperparams():
            if name not in known:
                raise TrainSetupError(
                    f"hyperparameter {name!r} is not one of {config.algo.upper()}'s{_nearest(name, known)}"
                )
    out = Path(config.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not overwrite:
        raise TrainSetupError(f"--out {out} already exists and is not empty: pass --overwrite to replace its run")


def _check_bandit(config: TrainConfig) -> None:
    from dataclasses import fields

    from .bandit import BanditSettings, bandit_support

    env = gym.make(config.env_id, **config.make_kwargs())
    try:
        reason = bandit_support(env)
    finally:
        env.close()
    if reason is not None:
        raise TrainSetupError(f"--algo bandit: {reason}")
    known = {f.name for f in fields(BanditSettings)}
    for name in config.resolved_hyperparams():
        if name not in known:
            raise TrainSetupError(f"hyperparameter {name!r} is not one of the bandit's{_nearest(name, known)}")


def load_model(path: str | Path):
    """Load a saved model; the engine and algorithm are read from the config.json beside it.

    An rllib run's checkpoint folder loads as :class:`~robotraj_gym.rl.rllib_engine.RllibPolicy`,
    which has SB3's ``predict``, so :func:`model_policy` drives a model of either engine.
    """
    path = Path(path)
    if not path.exists() and not path.with_name(path.name + ".zip").exists():
        raise FileNotFoundError(
            f"no model at {path} (robotraj train writes OUT/model.zip, or OUT/checkpoint for rllib)"
        )
    config_path = path.with_name("config.json")
    from .rllib_engine import engine_of  # lazy: the module itself imports no Ray, but imports this one

    if engine_of(config_path) == "rllib":
        from .rllib_engine import load_rllib_model  # lazy: Ray is the optional "rllib" extra

        return load_rllib_model(path)
    algo = TrainConfig.load(config_path).algo if config_path.exists() else "ppo"
    if algo == "bandit":
        from .bandit import BanditPolicy

        return BanditPolicy.load(path), TrainConfig.load(config_path)
    return _algorithm(algo).load(path, device="cpu"), (TrainConfig.load(config_path) if config_path.exists() else None)
