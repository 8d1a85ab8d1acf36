"""``playback(log)``: scrub or play an :class:`~robotraj_gym.sim.ExecutionLog` as pictures of the arm.

Each frame puts the simulated arm at the measured joints of one tick
(:meth:`Simulator.reset(q) <robotraj_gym.sim.Simulator.reset>`) and renders
the scene headless (:meth:`Simulator.render`, PyBullet's TinyRenderer); a
frame is rendered the first time it is shown and kept. Any run works: an
``execute`` of the simulator, an env's episode (``info["log"]`` with
``return_log=True``; pass the env's simulator as ``sim`` to see its
obstacles), a slide demo.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np

from ..sim import PLANAR_BASE_HEIGHT, ExecutionLog, Simulator
from ._view import png_bytes

__all__ = ["Playback", "frame_ticks", "playback"]


def frame_ticks(log: ExecutionLog, fps: float) -> np.ndarray:
    """The log row of every frame: one per ``1 / fps`` s of simulated time, the last row always included."""
    if fps <= 0:
        raise ValueError(f"fps must be positive, got {fps}")
    every = max(1, round(1.0 / (fps * log.servo_dt)))
    last = log.t.size - 1  # row 0 is the initial state, then one row per tick
    ticks = np.arange(0, last + 1, every)
    return ticks if ticks[-1] == last else np.append(ticks, last)


def _sphere_position(center: Sequence[float]) -> list[float]:
    """A 2-D centre lies in the planar arm's plane."""
    c = [float(x) for x in center]
    return c if len(c) == 3 else [c[0], c[1], PLANAR_BASE_HEIGHT]


class Playback(w.VBox):
    """The widget :func:`playback` returns: ``frame`` (a slider linked to ``play``) picks the tick shown in ``image``.

    ``run_log`` is the log played, ``ticks`` the tick of every frame.
    """

    def __init__(self, log: ExecutionLog, sim: Any, owns_sim: bool, fps: float, size: tuple[int, int]) -> None:
        self.run_log = log
        self.ticks = frame_ticks(log, fps)
        self._sim = sim
        self._owns_sim = owns_sim
        self._size = size
        self._frames: dict[int, bytes] = {}
        last = len(self.ticks) - 1
        self.play = w.Play(value=0, min=0, max=last, interval=round(1000.0 / fps), description="play")
        self.frame = w.IntSlider(value=0, min=0, max=last, description="frame", continuous_update=True)
        w.jslink((self.play, "value"), (self.frame, "value"))
        self.image = w.Image(format="png", width=size[0], height=size[1])
        self.caption = w.HTML()
        self.frame.observe(self._show, names="value")
        super().__init__(children=[w.HBox([self.play, self.frame]), self.image, self.caption])
        self._show()

    def frame_png(self, index: int) -> bytes:
        """PNG bytes of frame ``index`` (the arm at tick ``ticks[index]``), rendered once."""
        if index not in self._frames:
            tick = int(self.ticks[index])
            self._sim.reset(self.run_log.q[tick])
            self._frames[index] = png_bytes(self._sim.render(*self._size))
        return self._frames[index]

    def _show(self, _change: Any = None) -> None:
        index = self.frame.value
        tick = int(self.ticks[index])
        self.image.value = self.frame_png(index)
        error = np.degrees(np.abs(self.run_log.error[tick]))
        touching = [c for c in self.run_log.contacts if c.t_first <= self.run_log.t[tick] <= c.t_last]
        self.caption.value = (
            f"t = {self.run_log.t[tick]:.3f} s (tick {tick} of {self.run_log.ticks}); tracking error "
            + ", ".join(f"{name} {e:.3f}°" for name, e in zip(self.run_log.joint_names, error, strict=True))
            + (' · <b style="color:#b00020">contact</b>' if touching else "")
        )

    def close(self) -> None:
        """Close the widget and the simulator it made (one it was given stays open)."""
        if getattr(self, "_owns_sim", False) and self._sim is not None:
            self._sim.close()
            self._sim = None
        super().close()


def playback(
    log: ExecutionLog,
    *,
    sim: Any = None,
    obstacles: Iterable[tuple[Sequence[float], float]] = (),
    fps: float = 20.0,
    width: int = 400,
    height: int = 300,
) -> Playback:
    """A player for ``log``: a play button and a frame slider over pictures of the arm.

    ``sim`` is a :class:`~robotraj_gym.sim.Simulator` to draw in (its
    obstacles show); without one a simulator of ``log.robot`` is made with
    spheres ``obstacles`` (``(centre, radius)``, a 2-D centre in the planar
    arm's plane) and closed with the widget. ``fps`` frames per simulated
    second.
    """
    owns = sim is None
    if owns:
        sim = Simulator(log.robot)
        for center, radius in obstacles:
            sim.add_sphere(_sphere_position(center), radius)
    return Playback(log, sim, owns, fps, (width, height))
