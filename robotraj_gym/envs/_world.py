"""The PyBullet side of an environment: one :class:`~robotraj_gym.sim.Simulator`, its obstacles, pictures.

The simulator is made on first use, so an environment that never needs it
(the 2R in ``physics=False`` mode checks collisions analytically) never
opens a PyBullet client unless it renders.

Obstacles change every episode. PyBullet never frees a removed shape (about
4.5 KB per ``add_sphere`` measured here), and the simulator watches every
obstacle body it has at every tick (a parked body would cost as much as a
real one), so :meth:`SimWorld.sync` keeps exactly the episode's obstacles:
a body whose shape matches one of the new obstacles is moved there, the rest
are removed and the missing ones added. The envs draw obstacle sizes from
short grids so that most bodies are reused.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..sim import GuiUnavailableError, Simulator
from ..sim.render import default_camera, project

__all__ = ["Obstacle", "SimWorld"]

_PATH, _VIAS, _GOAL = (240, 130, 20), (40, 90, 220), (40, 170, 60)


class Obstacle(NamedTuple):
    """A fixed obstacle: ``kind`` ``"sphere"`` (``size = (r,)``) or ``"box"`` (``size`` = half extents)."""

    kind: str
    position: tuple[float, ...]
    size: tuple[float, ...]

    @property
    def shape_key(self) -> tuple[object, ...]:
        return (self.kind, *np.round(self.size, 6).tolist())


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
        """The episode's obstacles; the simulator follows when it is next used."""
        self._wanted = list(obstacles)
        self._synced = False
        if self._sim is not None:
            self._apply(self._sim, self._wanted)
            self._synced = True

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
