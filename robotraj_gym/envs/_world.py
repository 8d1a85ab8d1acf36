"""The PyBullet side of an environment: one :class:`~robotraj_gym.sim.Simulator`, its obstacles, pictures.

The simulator is made on first use, so an environment that never needs it
(the 2R in ``physics=False`` mode checks collisions analytically) never
opens a PyBullet client unless it renders.

Obstacles change every episode. The simulator watches every obstacle body
it has at every tick, so :meth:`SimWorld.set_obstacles` keeps exactly the
episode's obstacles there: a body whose shape matches one of the new
obstacles is moved, the rest are removed and the missing ones added. The
simulator shares shapes between bodies of one size and parks removed bodies
for reuse (:mod:`robotraj_gym.sim._shapes`), so a long run of episodes does
not grow the process.

**Copies.** A simulator owns a PyBullet client, which can be neither copied
nor shared: a copy that held the same client would move the original's arm,
and closing it would disconnect the original. So a :class:`SimWorld` is
copied (``copy.deepcopy``, ``pickle``, ``cloudpickle``) as its
:class:`WorldState`, the obstacles and the arm's joint state, and the copy
builds a simulator of its own from it, with the same bodies and the arm in
the same place, moving as fast. A world with a window (``gui=True``)
cannot be copied (PyBullet opens one window per process) and raises
``TypeError``. :meth:`SimWorld.snapshot` and :meth:`SimWorld.restore` are
the same state for the environments' ``save_state`` / ``restore_state``.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..sim import GuiUnavailableError, Simulator
from ..sim.render import default_camera, project

__all__ = ["Obstacle", "SimWorld", "WorldState"]

_PATH, _VIAS, _GOAL = (240, 130, 20), (40, 90, 220), (40, 170, 60)


class Obstacle(NamedTuple):
    """A fixed obstacle: ``kind`` ``"sphere"`` (``size = (r,)``) or ``"box"`` (``size`` = half extents)."""

    kind: str
    position: tuple[float, ...]
    size: tuple[float, ...]

    @property
    def shape_key(self) -> tuple[object, ...]:
        return (self.kind, *np.round(self.size, 6).tolist())


class WorldState(NamedTuple):
    """What a world is, apart from its PyBullet client: the obstacles and the arm's joint state.

    ``arm`` is ``(q, qd)`` (rad, rad/s) when the simulator was open, None when
    it was not made yet (the arm then starts wherever the environment puts it).
    """

    obstacles: tuple[Obstacle, ...]
    arm: tuple[NDArray[np.float64], NDArray[np.float64]] | None


class SimWorld:
    """A lazily created simulator for one environment, with its obstacles in sync."""

    def __init__(self, robot: object, *, gui: bool = False, sim_options: Mapping[str, Any] | None = None):
        self.robot = robot
        self.gui = gui
        self.sim_options = dict(sim_options or {})
        self._sim: Simulator | None = None
        self._bodies: list[tuple[tuple[object, ...], int]] = []  # (shape key, body id), in slot order
        self._wanted: list[Obstacle] = []
        self._synced = True
        self.gui_failed: str | None = None

    @property
    def sim(self) -> Simulator:
        """The simulator (made now if it was not yet), obstacles up to date."""
        if self._sim is None:
            self._sim = self._make_sim()
        if not self._synced:
            self._apply(self._sim, self._wanted)
            self._synced = True
        return self._sim

    @property
    def is_open(self) -> bool:
        return self._sim is not None

    def _make_sim(self) -> Simulator:
        if self.gui:
            try:
                return Simulator(self.robot, "gui", **self.sim_options)
            except GuiUnavailableError as exc:
                # A headless machine (CI, check_env's render-mode loop) still gets a working env.
                self.gui_failed = str(exc)
                warnings.warn(
                    f"render_mode='human' without a window: {exc}; rendering nothing", RuntimeWarning, stacklevel=3
                )
        return Simulator(self.robot, "direct", **self.sim_options)

    def set_obstacles(self, obstacles: Iterable[Obstacle]) -> None:
        """The episode's obstacles; the simulator follows when it is next used through :attr:`sim`.

        Nothing reaches PyBullet here: an episode whose steps never use the
        simulator (the analytic checks) costs no ``saveState``.
        """
        wanted = list(obstacles)
        if wanted != self._wanted:
            self._wanted = wanted
            self._synced = False

    @property
    def raw_sim(self) -> Simulator:
        """The simulator with whatever obstacles it holds now (made if needed, not synced).

        For checks of the arm alone (its own and floor contacts), which need
        not wait for the episode's obstacles to be placed.
        """
        if self._sim is None:
            self._sim = self._make_sim()
        return self._sim

    def obstacle_ids(self) -> list[int]:
        """Body ids of the episode's obstacles, in slot order (syncs first)."""
        self.sim  # noqa: B018 - makes and syncs
        return [body for _, body in self._bodies]

    def _apply(self, sim: Simulator, obstacles: list[Obstacle]) -> None:
        with sim.obstacle_changes():  # one save of PyBullet's state for the whole episode's changes
            self._apply_each(sim, obstacles)

    def _apply_each(self, sim: Simulator, obstacles: list[Obstacle]) -> None:
        spare = list(self._bodies)
        placed: list[tuple[tuple[object, ...], int] | None] = [None] * len(obstacles)
        for i, ob in enumerate(obstacles):
            match = next((entry for entry in spare if entry[0] == ob.shape_key), None)
            if match is not None:
                spare.remove(match)
                sim.move_obstacle(match[1], ob.position)
                placed[i] = match
        for _, body in spare:
            sim.remove_obstacle(body)
        self._bodies = [
            (ob.shape_key, self._add(sim, ob)) if entry is None else entry
            for entry, ob in zip(placed, obstacles, strict=True)
        ]

    # ---------------------------------------------------------------- state
    def snapshot(self) -> WorldState:
        """The obstacles and (when the simulator is open) the arm's joint state, as copies."""
        arm = None
        if self._sim is not None:
            q, qd = self._sim.joint_state()
            arm = (q.copy(), qd.copy())
        return WorldState(tuple(self._wanted), arm)

    def restore(self, state: WorldState) -> None:
        """Put the obstacles and the arm back as :meth:`snapshot` found them.

        An arm state is put back into the simulator (made now if needed);
        with none the simulator, if open, is left at its rest state.
        """
        self.set_obstacles(state.obstacles)
        if state.arm is not None:
            self.sim.reset(*state.arm)
        elif self._sim is not None:
            self._sim.reset()

    def __getstate__(self) -> dict[str, Any]:
        if self.gui:
            raise TypeError(
                "an environment with render_mode='human' cannot be copied or pickled: PyBullet opens one "
                "window per process; make the copy from an env without a window"
            )
        state = {k: v for k, v in self.__dict__.items() if k not in ("_sim", "_bodies", "_synced")}
        state["_snapshot"] = self.snapshot()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        snapshot = state.pop("_snapshot")
        self.__dict__.update(state)
        self._sim, self._bodies, self._synced = None, [], False
        # a simulator of its own, in the original's state (none if the original had none yet)
        if snapshot.arm is not None:
            self.restore(snapshot)

    @staticmethod
    def _add(sim: Simulator, ob: Obstacle) -> int:
        if ob.kind == "sphere":
            return sim.add_sphere(ob.position, ob.size[0])
        return sim.add_box(ob.position, ob.size)

    def render(
        self,
        width: int,
        height: int,
        *,
        path: NDArray[np.float64] | None = None,
        goal: NDArray[np.float64] | None = None,
        vias: NDArray[np.float64] | None = None,
    ) -> NDArray[np.uint8]:
        """A frame of the scene, with the executed tool path (orange), the via points' tool
        positions (blue) and the goal's (green) drawn over it (joint configurations in, rad)."""
        frame = self.sim.render(width, height)
        marks = [(q, color) for q, color in ((path, _PATH), (vias, _VIAS), (goal, _GOAL)) if q is not None]
        if not marks:
            return frame
        from PIL import Image, ImageDraw  # lazy: Pillow is no declared dependency (it comes with matplotlib)

        camera, arm = default_camera(self.sim), self.sim.arm
        picture = Image.fromarray(frame)
        draw = ImageDraw.Draw(picture)
        for q, color in marks:
            projected = project(arm.tool_path(np.atleast_2d(q)), camera, width, height)
            pixels = [tuple(p) for p in projected[np.isfinite(projected).all(axis=1)].tolist()]
            if color is _PATH and len(pixels) > 1:
                draw.line(pixels, fill=color, width=2)
            elif color is not _PATH:
                for x, y in pixels:
                    draw.ellipse([x - 4, y - 4, x + 4, y + 4], outline=color, width=2)
        return np.asarray(picture)

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None
            self._bodies = []
            self._synced = False
