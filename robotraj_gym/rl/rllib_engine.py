"""Train and evaluate on Ray RLlib: ``robotraj train --engine rllib`` (the optional "rllib" extra).

The same envs, the same run folder as the stable-baselines3 engine: ``config.json``
(the :class:`~robotraj_gym.rl.TrainConfig` fields plus ``"engine": "rllib"`` and the
:class:`RllibSettings` under ``"rllib"``), ``curve.csv`` with the same columns on the same
held-out seeds, ``summary.json``, and an RLlib checkpoint folder ``checkpoint/``
(:meth:`Algorithm.save_to_path`). ``robotraj evaluate --model OUT/checkpoint`` reads the
engine from the config.json beside it and acts greedily with the restored RLModule and
the checkpoint's own connector pipelines (:func:`load_rllib_model`).

Ray runs locally by default (``ray.init()`` on this machine's cores) or joins a running
cluster (``RllibSettings.ray_address``; docs/rllib.md has the recipe). Every node needs
this package with the same extras installed: the env runners build the envs there.

Ray is imported only inside the functions here, so importing this module costs nothing
without the extra; a missing extra is :class:`RllibUnavailable`.
"""

from __future__ import annotations

import copy
import json
import socket
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ._runs import TrainResult, make_env_factory
from ._runs import write_curve_csv as _write_csv
from .config import EVAL_SEED_BASE, TrainConfig
from .evaluate import run_episodes, summarise

__all__ = [
    "ENGINES",
    "RLLIB_ALGORITHMS",
    "RLLIB_DEFAULTS",
    "RllibConfigError",
    "RllibPolicy",
    "RllibSettings",
    "RllibUnavailable",
    "engine_of",
    "load_rllib_model",
    "train_rllib",
]

ENGINES = ("sb3", "rllib")
RLLIB_ALGORITHMS = ("ppo",)
#: Where :func:`train_rllib` saves the algorithm (``robotraj evaluate --model OUT/checkpoint``).
CHECKPOINT_DIR = "checkpoint"
_INSTALL_HINT = 'pip install "robotraj-gym[rllib]" (Ray RLlib 2.61, on every node of a cluster)'

#: PPOConfig.training() arguments, in RLlib's own names. They mirror hyperparams/ppo.yml of the
#: stable-baselines3 engine: episodes are one step (gamma 0, lambda 1), rollouts of 512 steps
#: cut into minibatches of 128, 10 epochs. ``model_config`` goes to ``.rl_module(model_config=...)``.
RLLIB_DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": {
        "lr": 5e-4,
        "gamma": 0.0,
        "lambda_": 1.0,
        "train_batch_size_per_learner": 512,
        "minibatch_size": 128,
        "num_epochs": 10,
        "entropy_coeff": 0.0,
        "clip_param": 0.2,
        "model_config": {"fcnet_hiddens": [128, 128]},
    }
}


class RllibUnavailable(RuntimeError):
    """The rllib engine was asked for but Ray RLlib is not installed, or Ray cannot be started or joined."""


class RllibConfigError(ValueError):
    """An rllib run that cannot be set up (algorithm, hyperparameter, env runners), named with the value given."""


@dataclass
class RllibSettings:
    """What the rllib engine adds to a :class:`TrainConfig` (saved in config.json under ``"rllib"``).

    ``num_env_runners`` None: ``TrainConfig.n_envs`` when it is above 1, else 0 (RLlib then
    samples in the driver process). ``hyperparams`` are RLlib's names on top of
    :data:`RLLIB_DEFAULTS` (e.g. ``{"lr": 1e-4, "model_config": {"fcnet_hiddens": [64, 64]}}``).
    """

    ray_address: str | None = None  # None: a local Ray on this machine's cores
    num_env_runners: int | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        if self.num_env_runners is not None and int(self.num_env_runners) < 0:
            raise RllibConfigError(f"num_env_runners must be >= 0, got {self.num_env_runners!r}")
        if not isinstance(self.hyperparams, dict):
            raise RllibConfigError(f"hyperparams must be a JSON object, got {self.hyperparams!r}")

    def env_runners(self, config: TrainConfig) -> int:
        if self.num_env_runners is not None:
            return int(self.num_env_runners)
        n_envs = int(config.n_envs or 1)
        return n_envs if n_envs > 1 else 0

    def resolved_hyperparams(self, algo: str) -> dict[str, Any]:
        merged = copy.deepcopy(RLLIB_DEFAULTS[algo])
        merged.update(copy.deepcopy(self.hyperparams))
        return merged


def engine_of(config_path: str | Path) -> str:
    """The engine that wrote a run's config.json: its ``engine`` field, ``"sb3"`` when absent (older runs)."""
    path = Path(config_path)
    if not path.exists():
        return "sb3"
    return str(json.loads(path.read_text()).get("engine", "sb3"))


def _require_rllib():
    try:
        import ray  # type: ignore[import-not-found, unused-ignore]  # lazy: ray is the optional "rllib" extra
        from ray.rllib.algorithms.ppo import PPOConfig  # type: ignore[import-not-found, unused-ignore]  # lazy: as above
    except ImportError as exc:
        raise RllibUnavailable(f"the rllib engine needs Ray RLlib ({exc.name} is missing): {_INSTALL_HINT}") from None
    return ray, {"ppo": PPOConfig}


def make_rllib_env(env_config: dict[str, Any]) -> gym.Env[Any, Any]:
    """The env creator registered with ``ray.tune.registry.register_env`` (runs on every env runner)."""
    from .. import envs as _envs  # noqa: F401  # lazy: registers the RoboTraj/... ids in a fresh Ray worker

    return gym.make(env_config["env_id"], **env_config.get("env_kwargs", {}))


def _algorithm_config(config: TrainConfig, settings: RllibSettings):
    """The RLlib AlgorithmConfig of a run; a misspelt hyperparameter is an RllibConfigError naming it."""
    ray, configs = _require_rllib()
    from ray.rllib.core.rl_module.default_model_config import (  # type: ignore[import-not-found, unused-ignore]  # lazy: the "rllib" extra
        DefaultModelConfig,
    )
    from ray.tune.registry import register_env  # type: ignore[import-not-found, unused-ignore]  # lazy: the "rllib" extra

    if config.algo not in RLLIB_ALGORITHMS:
        raise RllibConfigError(f"the rllib engine trains algo {RLLIB_ALGORITHMS}, got {config.algo!r}")
    hyper = settings.resolved_hyperparams(config.algo)
    model_config = hyper.pop("model_config", {})
    register_env(config.env_id, make_rllib_env)
    algo_config = (
        configs[config.algo]()
        .environment(env=config.env_id, env_config={"env_id": config.env_id, "env_kwargs": config.make_kwargs()})
        .env_runners(num_env_runners=settings.env_runners(config))
        .debugging(seed=config.seed)
    )
    try:
        algo_config = algo_config.training(**hyper).rl_module(model_config=DefaultModelConfig(**model_config))
    except TypeError as exc:  # an argument RLlib does not take: say which
        raise RllibConfigError(f"RLlib {config.algo.upper()} hyperparameters: {exc}") from None
    return ray, algo_config


def _connect(ray, settings: RllibSettings) -> bool:
    """Start (or join) Ray; True when this call started it, so the caller shuts it down."""
    if ray.is_initialized():
        return False
    _check_reachable(settings.ray_address)
    try:
        if settings.ray_address:
            ray.init(address=settings.ray_address)
        else:
            ray.init()  # a local Ray on all of this machine's cores
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = settings.ray_address or "a local Ray"
        raise RllibUnavailable(f"cannot start or join Ray at {where}: {exc}") from None
    return True


def _check_reachable(address: str | None, timeout: float = 5.0) -> None:
    """Fail fast on a ``host:port`` that does not answer: ``ray.init`` would retry it for minutes."""
    address = address or ""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit() or "://" in address:  # local, "auto", or a ray:// client address
        return
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise RllibUnavailable(
            f"cannot reach the Ray head at {address}: {exc} (is `ray start --head` running?)"
        ) from None


def train_rllib(config: TrainConfig, settings: RllibSettings | None = None) -> TrainResult:
    """Train with RLlib until ``config.timesteps`` env steps are sampled; write the run folder (module docstring)."""
    settings = settings or RllibSettings()
    ray, algo_config = _algorithm_config(config, settings)  # bad input fails here, before any file is written
    started_ray = _connect(ray, settings)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    config_path = out / "config.json"
    config_path.write_text(json.dumps(_config_json(config, settings), indent=2))
    import torch  # lazy: torch comes with the optional extras

    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)  # the driver's learner; env runners are their own processes
    try:
        algo = algo_config.build_algo()
        try:
            rows, wall = _train_loop(algo, config, out)
        finally:
            algo.stop()
    finally:
        torch.set_num_threads(threads)
        if started_ray:
            ray.shutdown()
    _write_csv(rows, out / "curve.csv")
    (out / "summary.json").write_text(json.dumps({"final": rows[-1], "wall_seconds": wall}, indent=2))
    return TrainResult(
        out, out / CHECKPOINT_DIR, config_path, out / "curve.csv", float(rows[-1]["success_rate"]), wall, tuple(rows)
    )


def _config_json(config: TrainConfig, settings: RllibSettings) -> dict[str, Any]:
    data = config.to_json()
    data["hyperparams"] = {}  # the stable-baselines3 ones do not apply; RLlib's are under "rllib"
    data["engine"] = "rllib"
    data["rllib"] = {**asdict(settings), "hyperparams": settings.resolved_hyperparams(config.algo)}
    return data


def _train_loop(algo, config: TrainConfig, out: Path) -> tuple[list[dict[str, Any]], float]:
    """``algo.train()`` until the step budget; save and evaluate the checkpoint every ``eval_every`` steps."""
    from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME  # type: ignore[import-not-found, unused-ignore]  # lazy: the "rllib" extra

    rows: list[dict[str, Any]] = []
    started = time.perf_counter()
    steps, next_eval = 0, config.eval_every
    while steps < int(config.timesteps or 0):
        steps = int(algo.train()[NUM_ENV_STEPS_SAMPLED_LIFETIME])
        if steps >= next_eval or steps >= int(config.timesteps or 0):
            next_eval = (steps // config.eval_every + 1) * config.eval_every
            rows.append(_curve_row(algo, config, out, steps, time.perf_counter() - started))
            _write_csv(rows, out / "curve.csv")  # as it goes, so a long run can be watched
    return rows, time.perf_counter() - started


def _curve_row(algo, config: TrainConfig, out: Path, steps: int, wall: float) -> dict[str, Any]:
    """Save the checkpoint and evaluate it as ``robotraj evaluate`` would, on the curve's fixed seeds."""
    algo.save_to_path(str((out / CHECKPOINT_DIR).resolve()))
    policy = RllibPolicy.from_checkpoint(out / CHECKPOINT_DIR)
    seeds = [EVAL_SEED_BASE + i for i in range(config.eval_episodes)]
    ev = summarise(
        "curve", config.env_id, run_episodes(make_env_factory(config.env_id, config.make_kwargs()), policy, seeds)
    )
    return {
        "timesteps": steps,
        "success_rate": ev.success.mean,
        "collision_rate": ev.collision.mean,
        "mean_return": ev.episode_return.mean,
        "wall_seconds": round(wall, 1),
    }


class RllibPolicy:
    """A restored RLlib policy acting greedily from the observation alone.

    The RLModule and the env-to-module / module-to-env connector pipelines come from the
    checkpoint, so observations and actions go through what training used (RLlib's action
    normalisation included); ``explore=False`` takes the distribution's deterministic action.
    Each call is a fresh one-observation episode: the default RLlib model has no memory.
    """

    def __init__(self, module, env_to_module, module_to_env):
        self.module = module
        self._env_to_module = env_to_module
        self._module_to_env = module_to_env

    @classmethod
    def from_checkpoint(cls, path: str | Path) -> RllibPolicy:
        _require_rllib()
        # lazy: the "rllib" extra
        from ray.rllib.connectors.env_to_module import EnvToModulePipeline  # type: ignore[import-not-found, unused-ignore]
        from ray.rllib.connectors.module_to_env import ModuleToEnvPipeline  # type: ignore[import-not-found, unused-ignore]
        from ray.rllib.core import (  # type: ignore[import-not-found, unused-ignore]
            COMPONENT_ENV_RUNNER,
            COMPONENT_ENV_TO_MODULE_CONNECTOR,
            COMPONENT_LEARNER,
            COMPONENT_LEARNER_GROUP,
            COMPONENT_MODULE_TO_ENV_CONNECTOR,
            COMPONENT_RL_MODULE,
            DEFAULT_MODULE_ID,
        )
        from ray.rllib.core.rl_module.rl_module import RLModule  # type: ignore[import-not-found, unused-ignore]

        root = Path(path).resolve()
        if not (root / "rllib_checkpoint.json").exists():
            raise FileNotFoundError(f"{path} is not an RLlib checkpoint folder (no rllib_checkpoint.json)")
        runner = root / COMPONENT_ENV_RUNNER
        module_dir = root / COMPONENT_LEARNER_GROUP / COMPONENT_LEARNER / COMPONENT_RL_MODULE / DEFAULT_MODULE_ID
        return cls(
            RLModule.from_checkpoint(module_dir),
            EnvToModulePipeline.from_checkpoint(runner / COMPONENT_ENV_TO_MODULE_CONNECTOR),
            ModuleToEnvPipeline.from_checkpoint(runner / COMPONENT_MODULE_TO_ENV_CONNECTOR),
        )

    def predict(self, obs, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """SB3's ``model.predict`` signature, so :func:`robotraj_gym.rl.model_policy` drives both engines."""
        from ray.rllib.core.columns import Columns  # type: ignore[import-not-found, unused-ignore]  # lazy: the "rllib" extra
        from ray.rllib.env.single_agent_episode import SingleAgentEpisode  # type: ignore[import-not-found, unused-ignore]  # lazy: as above

        episode = SingleAgentEpisode(observations=[obs])
        shared: dict[str, Any] = {}
        explore = not deterministic
        batch = self._env_to_module(episodes=[episode], rl_module=self.module, explore=explore, shared_data=shared)
        output = self.module.forward_inference(batch) if deterministic else self.module.forward_exploration(batch)
        to_env = self._module_to_env(
            batch=output, episodes=[episode], rl_module=self.module, explore=explore, shared_data=shared
        )
        return np.asarray(to_env[Columns.ACTIONS_FOR_ENV][0]), None

    def __call__(self, obs, env) -> np.ndarray:
        """The :data:`robotraj_gym.rl.evaluate.Policy` signature: greedy action for ``obs``."""
        return self.predict(obs, deterministic=True)[0]


def load_rllib_model(path: str | Path) -> tuple[RllibPolicy, TrainConfig]:
    """The policy of an rllib run's checkpoint folder and the run's TrainConfig (config.json beside it)."""
    path = Path(path)
    return RllibPolicy.from_checkpoint(path), TrainConfig.load(path.with_name("config.json"))
