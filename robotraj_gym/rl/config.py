"""Training configuration: what `robotraj train` was asked, plus the tuned hyperparameter files.

The tuned hyperparameters are in ``hyperparams/<algo>.yml`` beside this file,
in the format of the RL Baselines3 Zoo: one entry per env id with
``n_timesteps``, ``policy``, optionally ``n_envs``, and the model's keyword
arguments; ``policy_kwargs`` as the string ``"dict(...)"`` and linear
schedules as ``"lin_X"`` (X falling to 0 over the run). So
``python -m rl_zoo3.train --algo sac --env RoboTraj/ViaPoint2R-v0
--gym-packages robotraj_gym.envs --conf-file .../hyperparams/sac.yml``
trains with exactly what ``robotraj train`` uses (tests/test_rl_zoo.py).
"""

from __future__ import annotations

import ast
import copy
import json
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = [
    "ALGORITHMS",
    "EVAL_SEED_BASE",
    "SB3_ALGORITHMS",
    "TEST_SEED_BASE",
    "HyperparameterError",
    "TrainConfig",
    "default_hyperparams",
    "hyperparams_file",
    "read_hyperparams",
]

#: The stable-baselines3 algorithms (which rl_zoo3 trains from the same files too).
SB3_ALGORITHMS = ("ppo", "sac", "td3")
#: Everything `robotraj train` trains: the sb3 ones and the reward-model bandit (:mod:`.bandit`).
ALGORITHMS = (*SB3_ALGORITHMS, "bandit")

#: Seeds of the periodic evaluation during training (the learning curve).
#: Training envs are seeded with ``seed + rank`` once and then draw every
#: episode from their own generator, so no training episode uses these.
EVAL_SEED_BASE = 1_000_000
#: Seeds of `robotraj evaluate`: ``TEST_SEED_BASE + 10_000 * seed + i``,
#: disjoint from training and from the curve's evaluation.
TEST_SEED_BASE = 2_000_000

#: Zoo keys that set up the run rather than the model (the Zoo's other run keys, such as
#: ``normalize``, ``env_wrapper`` or ``frame_stack``, are refused: robotraj train has no such step).
RUN_KEYS = ("n_timesteps", "policy", "n_envs")
_ZOO_ONLY = ("normalize", "normalize_kwargs", "env_wrapper", "vec_env_wrapper", "frame_stack", "callback", "env_kwargs")
_SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")


class HyperparameterError(ValueError):
    """A hyperparameter file or entry that cannot be used, with the file, the env id and the key."""


def hyperparams_file(algo: str) -> Path:
    """The shipped file of ``algo``: ``robotraj_gym/rl/hyperparams/<algo>.yml``."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {ALGORITHMS}, got {algo!r}")
    return Path(str(resources.files(__package__).joinpath("hyperparams").joinpath(f"{algo}.yml")))


def read_hyperparams(algo: str, env_id: str, conf_file: str | Path | None = None) -> dict[str, Any]:
    """The Zoo entry for ``env_id`` in ``conf_file`` (default: the shipped file of ``algo``), as written.

    As in the Zoo, an env id the file does not name falls back to its ``default`` entry.
    """
    import yaml  # lazy: pyyaml comes with the "rl" extra, and the package imports without it

    path = Path(conf_file) if conf_file is not None else hyperparams_file(algo)
    try:
        table = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise HyperparameterError(f"cannot read the hyperparameter file {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise HyperparameterError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(table, dict):
        raise HyperparameterError(f"{path} must map env ids to hyperparameters, got {type(table).__name__}")
    entry = table.get(env_id, table.get("default"))
    if not isinstance(entry, dict):
        known = ", ".join(sorted(map(str, table))) or "none"
        raise HyperparameterError(f"{path} has no entry for {env_id!r} (and no 'default'); it has: {known}")
    refused = sorted(set(entry) & set(_ZOO_ONLY))
    if refused:
        raise HyperparameterError(
            f"{path}, {env_id}: robotraj train does not support {', '.join(refused)} "
            "(pass env settings with --env-kwargs)"
        )
    return copy.deepcopy(entry)


def default_hyperparams(algo: str, env_id: str | None = None) -> dict[str, Any]:
    """The tuned model hyperparameters for ``algo`` and ``env_id`` (as written, without the run keys)."""
    entry = read_hyperparams(algo, env_id or "RoboTraj/ViaPoint2R-v0")
    return {k: v for k, v in entry.items() if k not in RUN_KEYS}


@dataclass
class TrainConfig:
    """One training run. ``timesteps`` and ``n_envs`` left 0 and ``policy`` left empty come from the
    hyperparameter entry (``n_timesteps``, ``n_envs``, ``policy``) of ``conf_file`` (default: the shipped
    ``hyperparams/<algo>.yml``)."""

    env_id: str = "RoboTraj/ViaPoint2R-v0"
    algo: str = "sac"  # the tuned default (hyperparams/sac.yml says why)
    timesteps: int = 0  # 0: the entry's n_timesteps
    seed: int = 0
    n_envs: int = 0  # 0: the entry's n_envs (1 when it has none)
    out: str = "runs/viapoint2r"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    physics: bool | None = None  # None: the env's default
    eval_every: int = 5_000
    eval_episodes: int = 50
    hyperparams: dict[str, Any] = field(default_factory=dict)
    progress_bar: bool = True
    torch_threads: int = 1  # small MLPs train fastest on one thread; the env workers need the other cores
    conf_file: str | None = None  # a hyperparameter file in the Zoo format (default: the shipped one)
    policy: str = ""  # empty: the entry's (MlpPolicy)

    def __post_init__(self):
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {ALGORITHMS}, got {self.algo!r}")
        if not isinstance(self.env_kwargs, dict):
            raise ValueError(f"env_kwargs must be a JSON object, got {self.env_kwargs!r}")
        if self.timesteps == 0 or self.n_envs == 0 or not self.policy:
            entry = read_hyperparams(self.algo, self.env_id, self.conf_file)
            self.timesteps = self.timesteps or int(entry.get("n_timesteps", 60_000))
            self.n_envs = self.n_envs or int(entry.get("n_envs", 1))
            self.policy = self.policy or str(entry.get("policy", "MlpPolicy"))
        for name in ("timesteps", "n_envs", "eval_every", "eval_episodes", "torch_threads"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)!r}")

    def make_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``gymnasium.make`` (physics folded in when given)."""
        kwargs = dict(self.env_kwargs)
        if self.physics is not None:
            kwargs["physics"] = self.physics
        return kwargs

    def resolved_hyperparams(self) -> dict[str, Any]:
        """The entry's model hyperparameters with ``hyperparams`` on top, as written (JSON-safe)."""
        entry = read_hyperparams(self.algo, self.env_id, self.conf_file)
        merged = {k: v for k, v in entry.items() if k not in RUN_KEYS}
        merged.update(copy.deepcopy(self.hyperparams))
        return merged

    def model_kwargs(self) -> dict[str, Any]:
        """:meth:`resolved_hyperparams` as SB3 takes them: ``"lin_X"`` a schedule from X down to 0,
        ``policy_kwargs`` a dict, ``train_freq`` a tuple (as the Zoo does)."""
        kwargs = {}
        for name, value in self.resolved_hyperparams().items():
            if name in _SCHEDULED:
                value = _schedule(value)
            elif name == "policy_kwargs" and isinstance(value, str):
                value = parse_policy_kwargs(value)
            elif name == "train_freq" and isinstance(value, list):
                value = tuple(value)
            kwargs[name] = value
        return kwargs

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        data["hyperparams"] = self.resolved_hyperparams()
        return data

    @classmethod
    def load(cls, path: str | Path) -> TrainConfig:
        data = json.loads(Path(path).read_text())
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in known})


def parse_policy_kwargs(text: str) -> dict[str, Any]:
    """The Zoo's ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``, read without ``eval``.

    Each keyword's value is a Python literal, or ``nn.<Name>`` (a class of ``torch.nn``).
    """
    try:
        call = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        call = None
    if not (
        isinstance(call, ast.Call) and isinstance(call.func, ast.Name) and call.func.id == "dict" and not call.args
    ):
        raise HyperparameterError(f"policy_kwargs must be written dict(name=value, ...), got {text!r}")
    out: dict[str, Any] = {}
    for keyword in call.keywords:
        node = keyword.value
        if keyword.arg is None:
            raise HyperparameterError(f"policy_kwargs: ** is not allowed, got {text!r}")
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            import torch.nn  # lazy: torch comes with the "rl" extra

            if not isinstance(getattr(torch.nn, node.attr, None), type):
                raise HyperparameterError(f"policy_kwargs: torch.nn has no class {node.attr!r}")
            out[keyword.arg] = getattr(torch.nn, node.attr)
            continue
        try:
            out[keyword.arg] = ast.literal_eval(node)
        except ValueError:
            raise HyperparameterError(
                f"policy_kwargs: {keyword.arg}= must be a literal or nn.<Name>, got {ast.unparse(node)!r}"
            ) from None
    return out


def _schedule(value):
    """The Zoo's ``"lin_X"`` (or ``"linear:X"``, this project's older spelling) -> X times SB3's remaining
    progress (1 at the start, 0 at the end); a number as is."""
    if isinstance(value, str):
        prefix = "lin_" if value.startswith("lin_") else "linear:" if value.startswith("linear:") else None
        try:
            if prefix is None:
                raise ValueError
            return _Linear(float(value[len(prefix) :]))
        except ValueError:
            raise HyperparameterError(f"a linear schedule is written 'lin_<start value>', got {value!r}") from None
    return value


@dataclass(frozen=True)
class _Linear:
    """Picklable linear schedule (SB3 saves schedules with the model)."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining
