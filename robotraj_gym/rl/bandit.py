"""``robotraj train --algo bandit``: a contextual bandit with a learned reward model over candidate plans.

An episode of the via-point envs is one decision (a contextual bandit:
observation in, one whole trajectory out, one reward). Instead of learning
a policy network by gradient through a critic (SAC, TD3) or by policy
gradients (PPO), this learner fits the reward itself and searches it:

* **Candidates.** From the observation alone (:meth:`PlanarTask.observed_geometry
  <robotraj_gym.envs._planar_task.PlanarTask.observed_geometry>`: start,
  goal, obstacle centres and radii) the policy builds a fixed set of
  candidate actions: the straight move and the heuristic's common detour
  offsets (8 directions x 4 sizes of the via range), each at the duration
  entries :data:`DURATION_ENTRIES` when the env has a duration entry (its
  minimum time, 1.5 and 2 times it). Each candidate gets features that the
  observation determines: its action entries, the clearance of its via
  polyline to the obstacles (the heuristic's only criterion) and its
  polyline's length relative to the straight one.
* **Reward model.** An MLP predicts the env's reward from (observation,
  candidate features). Training labels every candidate of every training
  episode at once through the env's ``evaluate_actions`` (no physics, the
  same reward a step would give): full-information feedback, so the model
  learns from C samples per episode, where a step-based learner gets one.
* **Action.** The candidate with the highest predicted reward. The policy
  never calls the simulator at evaluation time: it sees the observation,
  computes the candidates' features and asks the model.

The heuristic takes the first candidate whose polyline clears 5 cm; the
model learns from outcomes where that rule is too cautious (a faster timing,
a smaller detour) and where it is not cautious enough (blends that cut a
corner), and chooses accordingly.

``n_timesteps`` counts training episodes (each judges every candidate);
``n_envs`` is the number of worker processes that label episodes. The
hyperparameters (``hyperparams/bandit.yml``): ``net_arch``,
``learning_rate``, ``batch_size``, ``epochs`` (passes over all the data so
far after each chunk of episodes, warm-started: a chunk is ``--eval-every``
episodes or a quarter of the run, whichever is smaller, and the learning
curve has a point after each) and ``weight_decay``.
Supported: envs whose task can read its geometry back from the observation
(``RoboTraj/ViaPoint2R-v0``).
"""

from __future__ import annotations

import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ._runs import TrainResult, make_env_factory, write_curve_csv
from .config import EVAL_SEED_BASE, TrainConfig
from .evaluate import run_episodes, summarise

__all__ = [
    "BANDIT_SEED_BASE",
    "DURATION_ENTRIES",
    "BanditPolicy",
    "BanditSettings",
    "Candidates",
    "bandit_support",
    "train_bandit",
]

#: Duration entries of the candidates (with a duration entry): T_min, 1.5 T_min and 2 T_min.
DURATION_ENTRIES = (-1.0, -0.5, 0.0)
#: Training episodes are drawn from envs seeded once with ``BANDIT_SEED_BASE + 100_000 * seed + chunk``
#: (then from their own generator), apart from the curve's and the test seeds.
BANDIT_SEED_BASE = 3_000_000
#: The curve has a point after every ``eval_every`` episodes or every quarter of the run, whichever comes first.
_CURVE_POINTS = 4
#: The polyline clearance feature is clipped to this (m): farther makes no difference.
_CLEARANCE_FEATURE_CAP = 0.5


@dataclass(frozen=True)
class BanditSettings:
    """The reward model's hyperparameters (one entry of ``hyperparams/bandit.yml``)."""

    net_arch: tuple[int, ...] = (256, 256)
    learning_rate: float = 1e-3
    batch_size: int = 1024
    epochs: int = 20
    weight_decay: float = 0.0

    @classmethod
    def from_hyperparams(cls, hyper: dict[str, Any]) -> BanditSettings:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(hyper) - known)
        if unknown:
            raise ValueError(f"bandit hyperparameter {unknown[0]!r} is not one of {sorted(known)}")
        values = dict(hyper)
        if "net_arch" in values:
            values["net_arch"] = tuple(int(v) for v in values["net_arch"])
        return cls(**values)


def bandit_support(env: gym.Env) -> str | None:
    """Why ``env`` cannot be trained with the bandit (None when it can)."""
    base = env.unwrapped
    task, actions = getattr(base, "task", None), getattr(base, "actions", None)
    if task is None or actions is None or not hasattr(task, "observed_geometry"):
        return f"{base.spec.id if base.spec else type(base).__name__} has no geometry the bandit's candidates can read from the observation (supported: RoboTraj/ViaPoint2R-v0)"
    if actions.frame.frame not in ("line", "absolute"):
        return f"the bandit's candidates are common shifts of the straight line: use via_frame 'line' or 'absolute', not {actions.frame.frame!r}"
    return None


class Candidates:
    """The candidate actions of an observation and their features (see the module docstring)."""

    def __init__(self, env: gym.Env):
        reason = bandit_support(env)
        if reason is not None:
            raise ValueError(reason)
        base: Any = env.unwrapped  # a via-point env (bandit_support checked it)
        self.task, self.actions = base.task, base.actions
        frame = self.actions.frame
        self.offsets = np.array([np.zeros(2), *self.task.detour_offsets(frame.half_range, frame.via_range)])
        self.durations = DURATION_ENTRIES if self.actions.duration_action else (None,)

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(actions (C, A) float32, features (C, F) float32)`` for one observation."""
        start, goal, centers, radii = self.task.observed_geometry(obs)
        straight = self.actions.straight_vias(start, goal)
        # the duration entry is set per candidate below: any stretch will do here (the nominal one costs a plan)
        stretch = 1.0 if self.actions.duration_action else None
        encoded = np.array([self.actions.encode(straight + offset, start, goal, stretch) for offset in self.offsets])
        vias = np.array([self.actions.decode(a, start, goal)[0] for a in encoded])
        ends = np.broadcast_to(start, (len(vias), 1, 2)), np.broadcast_to(goal, (len(vias), 1, 2))
        polylines = np.concatenate([ends[0], vias, ends[1]], axis=1)
        if len(radii):
            clearance = self.task.polyline_clearance(polylines, centers, radii)
        else:
            clearance = np.full(len(vias), _CLEARANCE_FEATURE_CAP)
        length = np.linalg.norm(np.diff(polylines, axis=1), axis=2).sum(axis=1)
        ratio = length / max(float(np.linalg.norm(goal - start)), 1e-6)
        shape = np.column_stack([np.clip(clearance, -_CLEARANCE_FEATURE_CAP, _CLEARANCE_FEATURE_CAP), ratio])
        actions, extras = [], []
        for entry in self.durations:
            timed = encoded.copy()
            if entry is not None:
                timed[:, -1] = entry
            actions.append(timed)
            extras.append(shape)
        stacked = np.concatenate(actions)
        obs_part = np.broadcast_to(np.asarray(obs, dtype=np.float32), (len(stacked), len(obs)))
        features = np.concatenate([obs_part, stacked, np.concatenate(extras)], axis=1)
        return stacked.astype(np.float32), features.astype(np.float32)


# ------------------------------------------------------------------ the model
def _network(n_in: int, settings: BanditSettings):
    import torch.nn as nn  # lazy: torch is the optional "rl" extra

    layers: list[nn.Module] = []
    width = n_in
    for size in settings.net_arch:
        layers += [nn.Linear(width, size), nn.ReLU()]
        width = size
    layers.append(nn.Linear(width, 1))
    return nn.Sequential(*layers)


class RewardModel:
    """An MLP from candidate features to the predicted reward, inputs standardised by the training data."""

    def __init__(self, n_in: int, settings: BanditSettings, mean=None, std=None, state=None):
        import torch  # lazy: the optional "rl" extra

        self.settings = settings
        self.net = _network(n_in, settings)
        if state is not None:
            self.net.load_state_dict(state)
        self.mean = torch.zeros(n_in) if mean is None else torch.as_tensor(mean, dtype=torch.float32)
        self.std = torch.ones(n_in) if std is None else torch.as_tensor(std, dtype=torch.float32)
        self.optimiser = torch.optim.Adam(
            self.net.parameters(), lr=settings.learning_rate, weight_decay=settings.weight_decay
        )

    def fit(self, x: np.ndarray, y: np.ndarray, rng: np.random.Generator) -> float:
        """``epochs`` passes of Adam on the mean squared error; the last pass's loss."""
        import torch

        self.mean = torch.as_tensor(x.mean(axis=0), dtype=torch.float32)
        self.std = torch.as_tensor(np.maximum(x.std(axis=0), 1e-6), dtype=torch.float32)
        xs = (torch.as_tensor(x) - self.mean) / self.std
        ys = torch.as_tensor(y, dtype=torch.float32)[:, None]
        batch = self.settings.batch_size
        loss_sum = 0.0
        self.net.train()
        for _ in range(self.settings.epochs):
            order = torch.as_tensor(rng.permutation(len(xs)))
            loss_sum = 0.0
            for i in range(0, len(xs), batch):
                index = order[i : i + batch]
                loss = torch.mean((self.net(xs[index]) - ys[index]) ** 2)
                self.optimiser.zero_grad()
                loss.backward()
                self.optimiser.step()
                loss_sum += loss.item() * len(index)
        self.net.eval()
        return loss_sum / len(xs)

    def predict(self, features: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return self.net((torch.as_tensor(features) - self.mean) / self.std)[:, 0].numpy()


class BanditPolicy:
    """The trained bandit: candidates from the observation, the model's best one (SB3's ``predict`` signature)."""

    def __init__(self, model: RewardModel, env_id: str, env_kwargs: dict[str, Any]):
        self.model, self.env_id, self.env_kwargs = model, env_id, dict(env_kwargs)
        self._env = gym.make(env_id, **self.env_kwargs)  # its settings only: never reset or stepped
        self.candidates = Candidates(self._env)

    def act(self, obs: np.ndarray) -> np.ndarray:
        actions, features = self.candidates(obs)
        return actions[int(np.argmax(self.model.predict(features)))]

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim == 2:  # a vector env's batch
            return np.array([self.act(row) for row in obs]), None
        return self.act(obs), None

    def save(self, path: Path) -> None:
        import torch

        torch.save(
            {
                "state": self.model.net.state_dict(),
                "mean": self.model.mean,
                "std": self.model.std,
                "n_in": int(self.model.mean.numel()),
                "settings": asdict(self.model.settings),
                "env_id": self.env_id,
                "env_kwargs": self.env_kwargs,
            },
            path,
        )

    @classmethod
    def load(cls, path: str | Path, env_kwargs: dict[str, Any] | None = None) -> BanditPolicy:
        """A saved policy; ``env_kwargs`` override the saved env settings of the candidates (e.g. physics)."""
        import torch

        data = torch.load(Path(path), map_location="cpu", weights_only=True)
        settings = BanditSettings(**{**data["settings"], "net_arch": tuple(data["settings"]["net_arch"])})
        model = RewardModel(data["n_in"], settings, data["mean"], data["std"], data["state"])
        return cls(model, data["env_id"], {**data["env_kwargs"], **(env_kwargs or {})})

    def close(self) -> None:
        self._env.close()


# ------------------------------------------------------------------ training
def label_episodes(env_id: str, env_kwargs: dict[str, Any], seed: int, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Features ``(count * C, F)`` and rewards of every candidate of ``count`` training episodes.

    The env is seeded once with ``seed``; the episodes after the first are
    drawn from its own generator. Run in a worker process.
    """
    env = gym.make(env_id, **env_kwargs)
    candidates = Candidates(env)
    base: Any = env.unwrapped
    xs, ys = [], []
    try:
        for i in range(count):
            obs, _ = env.reset(seed=seed if i == 0 else None)
            actions, features = candidates(obs)
            rewards, _ = base.evaluate_actions(actions)
            xs.append(features)
            ys.append(rewards.astype(np.float32))
    finally:
        env.close()
    return np.concatenate(xs), np.concatenate(ys)


def _acting(policy: BanditPolicy):
    """The ``(obs, env) -> action`` form :func:`~.evaluate.run_episodes` plays."""
    return lambda obs, env: policy.act(obs)


def _chunks(total: int, size: int) -> list[int]:
    return [min(size, total - start) for start in range(0, total, size)]


def train_bandit(config: TrainConfig) -> TrainResult:
    """Label ``config.timesteps`` training episodes with ``config.n_envs`` workers, fitting as the data comes.

    After every ``eval_every`` episodes the model is fitted again on all the
    data so far (warm-started) and evaluated on the curve's held-out seeds,
    as the sb3 trainer does every ``eval_every`` steps.
    """
    import torch  # lazy: the optional "rl" extra

    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    config_path = out / "config.json"
    config_path.write_text(json.dumps(config.to_json(), indent=2))
    settings = BanditSettings.from_hyperparams(config.resolved_hyperparams())
    env_kwargs = config.make_kwargs()
    factory = make_env_factory(config.env_id, env_kwargs)
    curve_seeds = [EVAL_SEED_BASE + i for i in range(config.eval_episodes)]
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(config.torch_threads)
    rows: list[dict[str, Any]] = []
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    started = time.perf_counter()
    policy: BanditPolicy | None = None
    seen = 0
    try:
        with ProcessPoolExecutor(config.n_envs, mp_context=multiprocessing.get_context("spawn")) as pool:
            chunks = _chunks(config.timesteps, min(config.eval_every, -(-config.timesteps // _CURVE_POINTS)))
            for number, size in enumerate(chunks):
                parts = _chunks(size, -(-size // config.n_envs))
                seeds = [BANDIT_SEED_BASE + 100_000 * config.seed + 1_000 * number + k for k in range(len(parts))]
                jobs = [
                    pool.submit(label_episodes, config.env_id, env_kwargs, s, n)
                    for s, n in zip(seeds, parts, strict=True)
                ]
                for job in jobs:
                    x, y = job.result()
                    xs.append(x)
                    ys.append(y)
                seen += size
                data_x, data_y = np.concatenate(xs), np.concatenate(ys)
                if policy is None:
                    policy = BanditPolicy(RewardModel(data_x.shape[1], settings), config.env_id, env_kwargs)
                loss = policy.model.fit(data_x, data_y, rng)
                ev = summarise("curve", config.env_id, run_episodes(factory, _acting(policy), curve_seeds))
                rows.append(
                    {
                        "timesteps": seen,
                        "success_rate": ev.success.mean,
                        "collision_rate": ev.collision.mean,
                        "mean_return": ev.episode_return.mean,
                        "wall_seconds": round(time.perf_counter() - started, 1),
                        "judged_actions": len(data_y),
                        "train_mse": round(loss, 5),
                    }
                )
                write_curve_csv(rows, out / "curve.csv")
    finally:
        torch.set_num_threads(threads)
    assert policy is not None  # timesteps >= 1: at least one chunk
    wall = time.perf_counter() - started
    model_path = out / "model.pt"
    policy.save(model_path)
    policy.close()
    (out / "summary.json").write_text(json.dumps({"final": rows[-1], "wall_seconds": wall}, indent=2))
    return TrainResult(
        out, model_path, config_path, out / "curve.csv", float(rows[-1]["success_rate"]), wall, tuple(rows)
    )
