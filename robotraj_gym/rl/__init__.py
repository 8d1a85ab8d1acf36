"""Training and evaluating stable-baselines3 (or Ray RLlib) agents on the RoboTraj envs, and the baselines they face.

* :func:`train`: SB3 PPO/SAC/TD3 with vectorised envs, a learning curve on
  held-out seeds, model + config + curve CSV written out (``robotraj train``,
  :func:`robotraj_gym.apps.training.train`, also draws the curve's PNG);
* :func:`train_rllib`: the same run on Ray RLlib, locally or on a cluster
  (``robotraj train --engine rllib``, the optional "rllib" extra, docs/rllib.md);
* :func:`evaluate_model`, :func:`evaluate_baseline` (``robotraj evaluate``):
  success, collision, duration and tracking error with 95% intervals on
  seeds never used in training.

Tuned defaults live in ``hyperparams/<algo>.yml`` beside this file (RL Baselines3 Zoo format).
"""

from .baselines import BASELINES, baseline_policy
from .config import ALGORITHMS, TrainConfig, default_hyperparams
from .evaluate import Evaluation, held_out_seeds, run_episodes, summarise, wilson_interval
from .rllib_engine import ENGINES, RllibConfigError, RllibSettings, RllibUnavailable, train_rllib
from .train import (
    TrainResult,
    TrainSetupError,
    check_env_id,
    check_setup,
    load_model,
    make_env_factory,
    model_policy,
    train,
)

__all__ = [
    "ALGORITHMS",
    "BASELINES",
    "ENGINES",
    "Evaluation",
    "RllibConfigError",
    "RllibSettings",
    "RllibUnavailable",
    "TrainConfig",
    "TrainResult",
    "TrainSetupError",
    "baseline_policy",
    "check_env_id",
    "check_setup",
    "default_hyperparams",
    "evaluate_baseline",
    "evaluate_model",
    "held_out_seeds",
    "load_model",
    "make_env_factory",
    "model_policy",
    "run_episodes",
    "summarise",
    "train",
    "train_rllib",
    "wilson_interval",
]


def evaluate_model(
    path, *, episodes: int = 100, seed: int = 0, env_id: str | None = None, env_kwargs: dict | None = None
) -> Evaluation:
    """Evaluate a saved model on ``episodes`` held-out seeds (env and kwargs from its config; ``env_kwargs`` override them)."""
    model, config = load_model(path)
    env_id = env_id or (config.env_id if config else "RoboTraj/ViaPoint2R-v0")
    kwargs = {**(config.make_kwargs() if config else {}), **(env_kwargs or {})}  # given kwargs override the training's
    factory = make_env_factory(env_id, kwargs)
    return summarise(
        f"learned ({config.algo if config else 'model'})",
        env_id,
        run_episodes(factory, model_policy(model), held_out_seeds(seed, episodes)),
    )


def evaluate_baseline(
    name: str,
    *,
    env_id: str = "RoboTraj/ViaPoint2R-v0",
    episodes: int = 100,
    seed: int = 0,
    env_kwargs: dict | None = None,
) -> Evaluation:
    """Evaluate one of :data:`BASELINES` on the same held-out seeds a model would get."""
    factory = make_env_factory(env_id, env_kwargs or {})
    policy = baseline_policy(name, seed=seed)
    return summarise(name, env_id, run_episodes(factory, policy, held_out_seeds(seed, episodes)))
