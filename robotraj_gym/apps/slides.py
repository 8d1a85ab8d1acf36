"""GIFs for lecture slides: the widgets of :mod:`robotraj_gym.widgets` moved step by step, one frame a step.

What ``robotraj demo via-points``, ``cartesian-hazards`` and ``servo-period``
write. Each maker drives a widget the way an instructor would (setting its
controls), so a slide shows exactly what the widget shows in class:

* :func:`via_points`: Fig. 7.10's via point pushed from the straight
  joint-space line (the arm hits the obstacle) to the chapter's via point
  (it clears it): the collision turns off part way;
* :func:`cartesian_hazards`: Fig. 7.2's straight line stepped toward the
  base, where the joint-speed spike grows past the limit; then the lines of
  Figs. 7.3 (leaving the workspace) and 7.4 (a change of elbow);
* :func:`servo_period`: Example 7.1 on the simulated arm with servo periods
  from 1 to 20 ms; the RMS tracking error against the period builds up.

Each writes the GIF and, optionally, the last frame as a still.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..chapter import FIG_7_2, FIG_7_10
from ..sim.render import write_frames
from ..widgets import cartesian_explorer, servo_explorer, via_point_editor
from ..widgets.servo import PERIODS_MS

__all__ = ["SLIDES", "SlideResult", "cartesian_hazards", "run_slide", "servo_period", "via_points"]

# Slides advance slowly enough to read the numbers; the last frame is held.
_FPS = 3.0
_HOLD = 4


@dataclass(frozen=True)
class SlideResult:
    """What a slide maker wrote: the GIF, the still (or None), and how many distinct steps it shows."""

    gif: Path
    figure: Path | None
    steps: int


def _write(frames: list[np.ndarray], gif, out, echo: Callable[[str], None]) -> SlideResult:
    held = frames + [frames[-1]] * _HOLD
    gif_path = Path(gif)
    write_frames(gif_path, held, _FPS)
    echo(f"wrote {gif_path} ({len(frames)} steps)")
    still = None
    if out is not None:
        from PIL import Image  # Pillow comes with matplotlib

        still = Path(out)
        still.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(frames[-1]).save(still)
        echo(f"wrote {still}")
    return SlideResult(gif_path, still, len(frames))


def _via_sweep(steps: int) -> Iterator[tuple[float, float]]:
    """From the middle of the straight joint-space move to Fig. 7.10's via point."""
    q0, qf = np.asarray(FIG_7_10["q0"]), np.asarray(FIG_7_10["qf"])
    start, end = (q0 + qf) / 2.0, np.asarray(FIG_7_10["via"])
    for s in np.linspace(0.0, 1.0, steps):
        a, b = start + s * (end - start)
        yield float(a), float(b)


def via_points(gif, out=None, *, steps: int = 12, echo: Callable[[str], None] = print) -> SlideResult:
    """The via point pushed off the obstacle (Fig. 7.10), through the via-point editor."""
    editor = via_point_editor()
    frames, verdicts = [], []
    for theta1, theta2 in _via_sweep(steps):
        editor.set_via(0, theta1, theta2)
        frames.append(editor.frame())
        verdicts.append(editor.result.collided)
    editor.close()
    echo(f"via point sweep: collision in {sum(verdicts)} of {len(verdicts)} steps (first step hits: {verdicts[0]})")
    return _write(frames, gif, out, echo)


def cartesian_hazards(gif, out=None, *, steps: int = 8, echo: Callable[[str], None] = print) -> SlideResult:
    """Fig. 7.2's line stepped toward the singularity, then the cases of Figs. 7.3 and 7.4."""
    explorer = cartesian_explorer("singularity")
    (x0, _), (x1, y_end) = FIG_7_2["start"], FIG_7_2["goal"]
    frames = []
    for y in np.linspace(0.8, y_end, steps):
        explorer.set_line((x0, float(y)), (x1, float(y)))
        frames.append(explorer.frame())
        echo(f"line at y = {y:.2f} m: peak joint speed {explorer.result.peak_speed:.2f} rad/s")
    for hazard in ("workspace", "branch"):
        explorer.hazard.value = hazard
        frames += [explorer.frame()] * 2
        echo(f"{hazard}: hazards {', '.join(explorer.result.hazards) or 'none'}")
    explorer.close()
    return _write(frames, gif, out, echo)


def servo_period(gif, out=None, *, echo: Callable[[str], None] = print) -> SlideResult:
    """Example 7.1 executed with every servo period of the explorer, shortest first."""
    explorer = servo_explorer(period_ms=PERIODS_MS[0])
    frames = [explorer.frame()]
    for next_period in PERIODS_MS[1:]:
        explorer.controls["period_ms"].value = next_period
        frames.append(explorer.frame())
    for period, rms in sorted(next(iter(explorer.history.values())).items()):
        echo(f"servo period {period:g} ms: RMS tracking error of joint 1 {rms:.4f} deg")
    explorer.close()
    return _write(frames, gif, out, echo)


#: The slide makers by ``robotraj demo`` name.
SLIDES: dict[str, Callable[..., SlideResult]] = {
    "via-points": via_points,
    "cartesian-hazards": cartesian_hazards,
    "servo-period": servo_period,
}


def run_slide(name: str, *, gif, out=None, echo: Callable[[str], None] = print) -> SlideResult:
    """Write the GIF of slide demo ``name`` (see :data:`SLIDES`) to ``gif``, its last frame to ``out``."""
    if name not in SLIDES:
        raise ValueError(f"no slide demo named {name!r}; slide demos: {', '.join(SLIDES)}")
    return SLIDES[name](gif, out, echo=echo)
