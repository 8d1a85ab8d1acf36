"""Gymnasium environments whose actions are via points or planner parameters.

=================================  =============================================  ==============================
id                                 task                                           class
=================================  =============================================  ==============================
``RoboTraj/ViaPoint2R-v0``         via points around circles, planar 2R, 1 step   :class:`ViaPoint2REnv`
``RoboTraj/SequentialVia2R-v0``    the same task, one via point per step          :class:`SequentialVia2REnv`
``RoboTraj/ViaPointArm-v0``        via points around spheres and boxes, 6-7 DOF   :class:`ViaPointArmEnv`
``RoboTraj/LSPBTuning-v0``         LSPB acceleration and duration for a move      :class:`LSPBTuningEnv`
=================================  =============================================  ==============================

The ids are registered when this module is imported::

    import gymnasium as gym
    import robotraj_gym.envs  # registers the RoboTraj/... ids

    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False)

(``gym.register_envs(robotraj_gym.envs)`` after the import keeps linters from
dropping it.) ``import robotraj_gym`` alone registers them only when
Gymnasium is already imported, since it must not load Gymnasium itself;
``gym.make("robotraj_gym:RoboTraj/ViaPoint2R-v0")`` (Gymnasium's
``module:id`` form) imports the package with Gymnasium loaded, so it works
with no import at all. Registration uses string entry points and imports
nothing but Gymnasium: the classes (and PyBullet) load when an env is made.

Every env takes ``physics=True`` (execute on the PyBullet arm through the
5 ms servo loop of :mod:`robotraj_gym.sim`) or ``physics=False`` (ideal
tracking: setpoints applied kinematically, collisions checked at every
tick, no dynamics; much faster, see :mod:`robotraj_gym.sim.kinematic`).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from gymnasium.envs.registration import register, registry

if TYPE_CHECKING:  # the type checker sees the lazy classes below as what they are
    from .lspb_tuning import LSPBTuningEnv
    from .sequential_via_2r import SequentialVia2REnv
    from .via_point_2r import ViaPoint2REnv
    from .via_point_arm import ViaPointArmEnv

__all__ = ["ENV_IDS", "LSPBTuningEnv", "SequentialVia2REnv", "ViaPoint2REnv", "ViaPointArmEnv", "register_envs"]

#: id -> "module:Class" entry point.
ENV_IDS = {
    "RoboTraj/ViaPoint2R-v0": "robotraj_gym.envs.via_point_2r:ViaPoint2REnv",
    "RoboTraj/SequentialVia2R-v0": "robotraj_gym.envs.sequential_via_2r:SequentialVia2REnv",
    "RoboTraj/ViaPointArm-v0": "robotraj_gym.envs.via_point_arm:ViaPointArmEnv",
    "RoboTraj/LSPBTuning-v0": "robotraj_gym.envs.lspb_tuning:LSPBTuningEnv",
}

# Step limits gymnasium.make wraps the multi-step env in (TimeLimit); the
# one-step envs end themselves.
_MAX_EPISODE_STEPS = {"RoboTraj/SequentialVia2R-v0": None}

_CLASSES = {
    "ViaPoint2REnv": "via_point_2r",
    "SequentialVia2REnv": "sequential_via_2r",
    "ViaPointArmEnv": "via_point_arm",
    "LSPBTuningEnv": "lspb_tuning",
}


def register_envs() -> None:
    """Register every id with Gymnasium (idempotent: ids already there are left alone)."""
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point=entry_point, max_episode_steps=_MAX_EPISODE_STEPS.get(env_id))


register_envs()


def __getattr__(name: str) -> object:
    # lazy: the env classes load PyBullet; importing this module only registers the ids
    if name in _CLASSES:
        return getattr(importlib.import_module(f".{_CLASSES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
