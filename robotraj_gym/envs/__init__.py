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

What every env promises:

* The episode drawn for a seed depends on the seed and the world settings
  (robot, obstacle counts and sizes, ``collision_share``), never on the
  action settings (``via_range``, ``n_vias``, ``planner``,
  ``duration_action``, ...), so results of different action settings
  compare seed for seed.
* Every step returns the same ``info`` keys (``env.unwrapped.info_keys()``
  for the via-point envs); a value that was not computed is NaN, or the
  default its env's docstring gives.
* Every spec has ``max_episode_steps`` (:data:`MAX_EPISODE_STEPS`): 1 for
  the one-step envs, 8 for ``SequentialVia2R-v0``. ``gymnasium.make`` wraps
  the env in a ``TimeLimit`` of that many steps, which also marks the one
  step of a one-step episode *truncated*; it is terminated all the same, and
  a learner must treat it as terminated (stable-baselines3 does: its
  ``TimeLimit.truncated`` is ``truncated and not terminated``).

* An env copies: ``copy.deepcopy``, ``pickle`` and ``cloudpickle`` at any
  point of an episode give an env of its own (its own PyBullet client) in
  the same state, whose next step equals the original's; nothing done to
  the copy changes the original. An env with a window
  (``render_mode="human"``) raises ``TypeError`` instead (one window per
  process). ``env.unwrapped.save_state()`` returns an id that
  ``restore_state(id)`` goes back to (the episode, its obstacles, the arm's
  joint state; the random generator is left alone) and ``remove_state(id)``
  forgets, as in panda-gym.
* ``env.unwrapped.evaluate_actions(actions)`` judges K actions ``(K, size)``
  for the current state without taking any: the K rewards and infos that
  K separate steps would give, run without dynamics (batched where the
  executor can), for bandit and search methods; the ``cem`` baseline of
  :mod:`robotraj_gym.rl.baselines` searches with it.
* ``env.unwrapped.scenario`` is the episode (start, goal, obstacles, the
  straight move's features, a known solution where one was found) and
  ``env.unwrapped.world`` the PyBullet side, both read-only.

**How an env is made.** Each env is a :class:`~._task.Task` (draws the
episodes, observes, says when the goal is reached), a world (the PyBullet
scene through :class:`~robotraj_gym.sim.Simulator`), an executor chosen in
the constructor (physics, kinematic or analytic: :mod:`._executors`) and its
action settings, composed; each env's module is its docstring table and that
composition. :mod:`._task` says more.

**Vector envs and autoreset.** Every env declares
``metadata["autoreset_mode"] = AutoresetMode.SAME_STEP``: the mode it should
be vectorised with. Gymnasium's vector envs do not read it; they take an
``autoreset_mode`` argument whose default is ``NEXT_STEP``. In that mode a
sub-env whose episode ended is reset by its *next* ``step`` call, which
ignores its action and returns the reset observation, reward 0 and the
reset's ``info``. A one-step env then spends every other step resetting:
half of the vector steps (and of a learner's step budget) yield no episode,
their actions are thrown away, and a learner must mask those transitions
out. The wall-clock time per episode hardly changes (the env resets once
per episode either way); the episodes per step halve. With ``SAME_STEP``
the reset happens inside the step that ended the episode, every step runs
an episode, and the ended episode's observation and info are in
``info["final_obs"]`` and ``info["final_info"]``::

    from gymnasium.vector import AutoresetMode

    envs = gym.make_vec("RoboTraj/ViaPoint2R-v0", num_envs=4, vectorization_mode="async",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, physics=False)

stable-baselines3's vector envs reset inside the step on their own (the final
observation in ``info["terminal_observation"]``) and are not affected.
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

__all__ = [
    "ENV_IDS",
    "MAX_EPISODE_STEPS",
    "LSPBTuningEnv",
    "SequentialVia2REnv",
    "ViaPoint2REnv",
    "ViaPointArmEnv",
    "register_envs",
]

#: id -> "module:Class" entry point.
ENV_IDS = {
    "RoboTraj/ViaPoint2R-v0": "robotraj_gym.envs.via_point_2r:ViaPoint2REnv",
    "RoboTraj/SequentialVia2R-v0": "robotraj_gym.envs.sequential_via_2r:SequentialVia2REnv",
    "RoboTraj/ViaPointArm-v0": "robotraj_gym.envs.via_point_arm:ViaPointArmEnv",
    "RoboTraj/LSPBTuning-v0": "robotraj_gym.envs.lspb_tuning:LSPBTuningEnv",
}

#: Steps per episode at most, as registered (``gymnasium.make`` wraps the env in
#: a ``TimeLimit`` of that many steps): 1 for the one-step envs, which end
#: themselves after their step; SequentialVia2R's ``max_segments`` default.
MAX_EPISODE_STEPS = {
    "RoboTraj/ViaPoint2R-v0": 1,
    "RoboTraj/SequentialVia2R-v0": 8,
    "RoboTraj/ViaPointArm-v0": 1,
    "RoboTraj/LSPBTuning-v0": 1,
}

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
            register(id=env_id, entry_point=entry_point, max_episode_steps=MAX_EPISODE_STEPS[env_id])


register_envs()


def __getattr__(name: str) -> object:
    # lazy: the env classes load PyBullet; importing this module only registers the ids
    if name in _CLASSES:
        return getattr(importlib.import_module(f".{_CLASSES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
