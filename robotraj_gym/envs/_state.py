"""Copies and saved states of the environments.

An environment is its settings, its random generator, its episode (a few
fields each env names in :attr:`EpisodeStateMixin.EPISODE_FIELDS`) and its
world (:class:`~._world.SimWorld`: the PyBullet client, the obstacles, the
arm's joint state). Everything but the PyBullet client is plain Python and
numpy and copies as it is; the world copies as its
:class:`~._world.WorldState` and rebuilds a client of its own. So
``copy.deepcopy``, ``pickle`` and ``cloudpickle`` of an env, at any point
of an episode, give an independent env in the same state: the same action
gives the same step in both, and nothing done to one changes the other.
(An env with a window, ``render_mode="human"``, raises ``TypeError``.)

:meth:`EpisodeStateMixin.save_state`, :meth:`~EpisodeStateMixin.restore_state`
and :meth:`~EpisodeStateMixin.remove_state` are panda-gym's calls: save the
episode as it is now under an id, go back to it as often as wanted (even
after later resets: the episode's obstacles come back with it), forget it.
They keep the random generator as it is: a restored episode is the saved
one, and the next ``reset()`` still draws the next new episode.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._task import Scenario
from ._world import SimWorld, WorldState

__all__ = ["EpisodeStateMixin", "SavedState", "action_batch"]

_MISSING = object()


@dataclass(frozen=True)
class SavedState:
    """One saved episode: the env's episode fields (copies) and its world."""

    fields: dict[str, Any]
    world: WorldState


class EpisodeStateMixin:
    """What every env shares about its episode: ``scenario``, ``world``, ``close``, and
    ``save_state`` / ``restore_state`` / ``remove_state`` / ``evaluate_actions`` for an env whose
    episode is :attr:`EPISODE_FIELDS`."""

    #: The attributes that hold the current episode (set by ``reset`` and ``step``).
    EPISODE_FIELDS: ClassVar[tuple[str, ...]] = ()
    _world: SimWorld
    _scenario: Scenario | None

    if TYPE_CHECKING:  # what the env classes this is mixed into provide
        executor: Any
        ideal_executor: Any
        render_mode: str | None
        action_space: gym.spaces.Box[np.float32]

        def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]: ...

    # ------------------------------------------------- what every env shows
    @property
    def scenario(self) -> Scenario | None:
        """This episode (start, goal, obstacles and what its task keeps in ``extra``); None before the first reset."""
        return self._scenario

    @property
    def world(self) -> SimWorld:
        """The PyBullet side of this env (its simulator is made on first use)."""
        return self._world

    def _require_scenario(self) -> Scenario:
        if self._scenario is None:
            raise RuntimeError("call reset() before step(): there is no episode yet")
        return self._scenario

    def close(self) -> None:
        world = getattr(self, "_world", None)  # a constructor that failed early made none
        if world is not None:
            world.close()

    # ----------------------------------------------------------- saved states
    def _saved_states(self) -> dict[int, SavedState]:
        # made on first use: the envs' constructors need not know about saved states
        saved: dict[int, SavedState] | None = self.__dict__.get("_saved")
        if saved is None:
            saved = self.__dict__["_saved"] = {}
        return saved

    def save_state(self) -> int:
        """Save the episode as it is now; returns the id :meth:`restore_state` takes."""
        fields = {name: copy.deepcopy(getattr(self, name, _MISSING)) for name in self.EPISODE_FIELDS}
        saved = self._saved_states()
        state_id = self.__dict__.get("_next_state_id", 0)
        self.__dict__["_next_state_id"] = state_id + 1
        saved[state_id] = SavedState({k: v for k, v in fields.items() if v is not _MISSING}, self._world.snapshot())
        return state_id

    def restore_state(self, state_id: int) -> None:
        """Go back to the episode saved as ``state_id`` (it stays saved: restore it again at will)."""
        saved = self._require_state(state_id)
        for name in self.EPISODE_FIELDS:
            if name in saved.fields:
                setattr(self, name, copy.deepcopy(saved.fields[name]))
        self._world.restore(saved.world)

    def remove_state(self, state_id: int) -> None:
        """Forget the state saved as ``state_id``."""
        self._require_state(state_id)
        del self._saved_states()[state_id]

    def evaluate_actions(self, actions: ArrayLike) -> tuple[NDArray[np.float64], list[dict[str, Any]]]:
        """The rewards ``(K,)`` and infos of K actions ``(K, action size)`` from the current state, none of them taken.

        Each action is one :meth:`step` from the state as it is now, run
        through the env's executor without dynamics (``ideal_executor``):
        with ``physics=False`` they equal K separate steps from this state.
        The env is left as it was (episode, arm, random generator).
        """
        batch = action_batch(actions, self.action_space.shape[0])
        saved, executor, render_mode = self.save_state(), self.executor, self.render_mode
        self.executor, self.render_mode = self.ideal_executor, None
        rewards, infos = np.empty(len(batch)), []
        try:
            for k, action in enumerate(batch):
                self.restore_state(saved)
                _, reward, _, _, info = self.step(action.astype(np.float32))
                rewards[k] = float(reward)
                infos.append(info)
        finally:
            self.executor, self.render_mode = executor, render_mode
            self.restore_state(saved)
            self.remove_state(saved)
        return rewards, infos

    def _require_state(self, state_id: int) -> SavedState:
        saved = self._saved_states()
        if state_id not in saved:
            known = sorted(saved)
            raise KeyError(
                f"state_id {state_id!r} is not a saved state of this env (saved: {known or 'none'}); "
                "save_state() returns the ids"
            )
        return saved[state_id]


def action_batch(actions: ArrayLike, size: int) -> NDArray[np.float64]:
    """``actions`` as a ``(K, size)`` array, K >= 1 (one action of ``size`` entries counts as K = 1).

    Only the shape is checked here; each row is then checked as ``step``
    checks an action (NaN or out of the Box is that row's invalid action).
    """
    try:
        batch = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"actions must be numbers of shape (K, {size}), got {actions!r}") from exc
    if batch.ndim == 1 and batch.size == size:
        batch = batch[None]
    if batch.ndim != 2 or batch.shape[1] != size or batch.shape[0] == 0:
        raise ValueError(f"actions must have shape (K, {size}) with K >= 1, got shape {batch.shape}")
    return batch
