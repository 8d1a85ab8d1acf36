"""Training configuration: what `robotraj train` was asked, plus the tuned defaults file."""

from __future__ import annotations

import copy
import json
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["ALGORITHMS", "EVAL_SEED_BASE", "TEST_SEED_BASE", "TrainConfig", "default_hyperparams"]

ALGORITHMS = ("ppo", "sac", "td3")

#: Seeds of the periodic evaluation during training (the learning curve).
#: Training envs are seeded with ``seed + rank`` once and then draw every
#: episode from their own generator, so no training episode uses these.
EVAL_SEED_BASE = 1_000_000
#: Seeds of `robotraj evaluate`: ``TEST_SEED_BASE + 10_000 * seed + i``,
#: disjoint from training and from the curve's evaluation.
TEST_SEED_BASE = 2_000_000


def default_hyperparams(algo: str, env_id: str | None = None) -> dict[str, Any]:
    """The tuned hyperparameters for ``algo`` (and ``env_id``) from hyperparams.json."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {ALGORITHMS}, got {algo!r}")
    table = json.loads(resources.files(__package__).joinpath("hyperparams.json").read_text())
    chosen = copy.deepcopy(table[algo]["default"])
    chosen.update(copy.deepcopy(table[algo].get(env_id, {})))
    return chosen


@dataclass
class TrainConfig:
    env_id: str = "RoboTraj/ViaPoint2R-v0"
    algo: str = "sac"  # the tuned default (hyperparams.json says why)
    timesteps: int = 60_000
    seed: int = 0
    n_envs: int = 1
    out: str = "runs/viapoint2r"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    physics: bool | None = None  # None: the env's default
    eval_every: int = 5_000
    eval_episodes: int = 50
    hyperparams: dict[str, Any] = field(default_factory=dict)
    progress_bar: bool = True
    torch_threads: int = 1  # small MLPs train fastest on one thread; the env workers need the other cores

    def __post_init__(self):
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {ALGORITHMS}, got {self.algo!r}")
        for name in ("timesteps", "n_envs", "eval_every", "eval_episodes", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")
        if not isinstance(self.env_kwargs, dict):
            raise ValueError(f"env_kwargs must be a JSON object, got {self.env_kwargs!r}")

    def make_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``gymnasium.make`` (physics folded in when given)."""
        kwargs = dict(self.env_kwargs)
        if self.physics is not None:
            kwargs["physics"] = self.physics
        return kwargs

    def resolved_hyperparams(self) -> dict[str, Any]:
        merged = default_hyperparams(self.algo, self.env_id)
        merged.update(copy.deepcopy(self.hyperparams))
        return merged

    def model_kwargs(self) -> dict[str, Any]:
        """:meth:`resolved_hyperparams` as SB3 takes them: ``"linear:X"`` becomes a schedule from X down to 0."""
        return {name: _schedule(value) for name, value in self.resolved_hyperparams().items()}

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["hyperparams"] = self.resolved_hyperparams()
        return data

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        data = json.loads(Path(path).read_text())
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in known})


def _schedule(value):
    """``"linear:X"`` -> X times SB3's remaining progress (1 at the start, 0 at the end); anything else as is."""
    if isinstance(value, str) and value.startswith("linear:"):
        try:
            start = float(value.split(":", 1)[1])
        except ValueError:
            raise ValueError(f"a linear schedule is written 'linear:<start value>', got {value!r}") from None
        return _Linear(start)
    return value


@dataclass(frozen=True)
class _Linear:
    """Picklable linear schedule (SB3 saves schedules with the model)."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining
