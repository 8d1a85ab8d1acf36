"""What every widget shares: a figure drawn into an image, and the explorer that ties controls to a model.

A view draws a :class:`matplotlib.figure.Figure` made once (its axes are
kept, only the plotted artists change) and shows it as PNG bytes in an
``ipywidgets.Image``. That needs no matplotlib backend in the kernel
(inline, widget or none), shows the same in JupyterLab, in a headless
kernel and in a test process, and gives tests the bytes that were drawn.
"""

from __future__ import annotations

import contextlib
import functools
import io
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np
from matplotlib import font_manager
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from PIL import Image, ImageDraw  # Pillow comes with matplotlib

__all__ = ["Explorer", "FigureView", "error_html", "figure_rgb", "nice_limits", "png_bytes", "slider_factory"]


def slider_factory(label_width: str, width: str, readout: Callable[[float], str]) -> Callable[..., w.FloatSlider]:
    """``slider(description, value, low, high, step)``: the float sliders of one widget, alike in look.

    ``readout(step)`` gives the number format shown beside the slider.
    """
    style = {"description_width": label_width}
    layout = w.Layout(width=width)

    def slider(description: str, value: float, low: float, high: float, step: float) -> w.FloatSlider:
        return w.FloatSlider(
            value=value,
            min=low,
            max=high,
            step=step,
            description=description,
            style=style,
            layout=layout,
            readout_format=readout(step),
        )

    return slider


def figure_rgb(figure: Figure) -> np.ndarray:
    """The figure drawn once by Agg, as an RGB array ``(H, W, 3)`` uint8 (a frame for a GIF)."""
    canvas = figure.canvas if isinstance(figure.canvas, FigureCanvasAgg) else FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def png_bytes(rgb: np.ndarray) -> bytes:
    """An RGB array as PNG bytes, compressed lightly (the bytes go to the browser at once; speed matters more)."""
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="png", compress_level=1)
    return buffer.getvalue()


def error_html(message: str | None) -> str:
    """An infeasible plan's message, shown in place of the numbers (empty when there is none)."""
    if not message:
        return ""
    return (
        '<div style="color:#b00020;border-left:3px solid #b00020;padding:2px 8px;'
        f'white-space:pre-wrap;font-family:monospace">{_escape(message)}</div>'
    )


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


@dataclass(frozen=True)
class _Label:
    """A text drawn onto the finished picture (pixel position, Pillow anchor, style)."""

    xy: tuple[float, float]
    text: str
    anchor: str
    color: tuple[int, int, int]
    size: float


_HA = {"left": "l", "center": "m", "right": "r"}
_VA = {"top": "a", "center": "m", "bottom": "d", "baseline": "s"}


@functools.lru_cache(maxsize=16)
def _font(size_px: int) -> Any:
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont(font_manager.FontProperties()), size_px)


def _points(size: float | str) -> float:
    return float(font_manager.FontProperties(size=size).get_size_in_points())


class FigureView:
    """A figure whose axes are made once; :meth:`show` puts its current picture into ``image``.

    Drawing text is most of what Agg spends on a figure, so a picture is
    put together in layers instead of drawn whole. The *background* (axes,
    grid, ticks, labels) is drawn once for each set of axis limits and
    kept; the *legends* are drawn once for each set of labels onto a
    transparent layer; what one update plots (``keep``: lines, patches,
    collections, marked animated so the background leaves them out) is
    drawn onto a copy of the background, the legends are laid over it and
    the update's numbers (``text``, ``title``) are written last with the
    same font by Pillow. A view that sets its axis limits explicitly (in
    steps, :func:`nice_limits`) redraws only the plotted artists while a
    slider moves.

    ``artists`` collects what one update drew, so the next update removes
    exactly that (making axes costs far more than drawing lines into them).
    """

    def __init__(self, figsize: tuple[float, float], *, dpi: float = 72.0, layers: int = 12) -> None:
        self.figure = Figure(figsize=figsize, dpi=dpi, layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)
        self.image = w.Image(format="png", layout=w.Layout(max_width="100%"))
        self.artists: list[Any] = []
        self.labels: list[tuple[Any, ...]] = []  # text, where and how, until the picture is put together
        self.last: np.ndarray | None = None  # the picture shown
        self._layers: OrderedDict[tuple[Any, ...], tuple[Any, Any, Any]] = OrderedDict()
        self._max_layers = layers
        self._legends: dict[Any, tuple[tuple[Any, ...], Any]] = {}
        self._title: Any = None
        self._lines: dict[tuple[Any, ...], Any] = {}  # lines and bands made once, moved by set_data
        self.fixed: list[Any] = []  # drawn over the background at every update, kept across updates

    def forget(self) -> None:
        """Remove what the last update drew (the reused lines are hidden until :meth:`line` shows them again)."""
        for artist in self.artists:
            artist.remove()
        self.artists.clear()
        self.labels.clear()
        for made in self._lines.values():
            made.set_visible(False)
            made.set_label("_hidden")

    def fix(self, artist: Any) -> None:
        """Draw ``artist`` over the background at every update until :meth:`unfix` (its data changes rarely)."""
        artist.set_animated(True)
        self.fixed.append(artist)

    def unfix(self, artist: Any) -> None:
        self.fixed.remove(artist)
        artist.remove()

    def line(self, ax: Any, key: Any, x: Any, y: Any, *, transform: Any = None, **style: Any) -> Any:
        """A line of this update, made on first use and moved with ``set_data`` after (``key`` names it)."""
        made = self._lines.get((ax, key))
        if made is None:
            made = Line2D([], [], transform=ax.transData if transform is None else transform)
            made.set_animated(True)
            ax.add_line(made)
            self._lines[(ax, key)] = made
        made.set_data(x, y)
        made.set(label=style.pop("label", "_nolegend_"), visible=True, **style)
        return made

    def span(self, ax: Any, key: Any, start: float, end: float, **style: Any) -> Any:
        """A band across ``ax`` from ``start`` to ``end`` on the x axis (as ``axvspan``, reused)."""
        made = self._lines.get((ax, "span", key))
        if made is None:
            made = Rectangle((0.0, 0.0), 0.0, 1.0, transform=ax.get_xaxis_transform(), lw=0)
            made.set_animated(True)
            ax.add_artist(made)  # not add_patch: the band must not widen the data limits
            self._lines[(ax, "span", key)] = made
        made.set(x=start, width=end - start, label=style.pop("label", "_nolegend_"), visible=True, **style)
        return made

    def circle(self, ax: Any, key: Any, center: tuple[float, float], radius: float, **style: Any) -> Any:
        """A circle of this update (an obstacle, a workspace boundary), made once and moved after."""
        made = self._lines.get((ax, "circle", key))
        if made is None:
            made = Circle((0.0, 0.0), 1.0)
            made.set_animated(True)
            ax.add_artist(made)  # limits are set by the view, not widened by the patch
            self._lines[(ax, "circle", key)] = made
        made.set(center=center, radius=radius, label=style.pop("label", "_nolegend_"), visible=True, **style)
        return made

    def hline(self, ax: Any, key: Any, y: float, **style: Any) -> Any:
        """A horizontal line across ``ax`` at ``y`` (as ``axhline``, reused)."""
        return self.line(ax, key, [0.0, 1.0], [y, y], transform=ax.get_yaxis_transform(), **style)

    def vline(self, ax: Any, key: Any, x: float, **style: Any) -> Any:
        """A vertical line across ``ax`` at ``x`` (as ``axvline``, reused)."""
        return self.line(ax, key, [x, x], [0.0, 1.0], transform=ax.get_xaxis_transform(), **style)

    def keep(self, *artists: Any) -> None:
        """Mark artists (or lists of them, as ``ax.plot`` returns) as this update's: drawn over the background."""
        for artist in artists:
            if isinstance(artist, (list, tuple)):
                self.keep(*artist)
            else:
                artist.set_animated(True)
                self.artists.append(artist)

    def legend(self, ax: Any, **options: Any) -> None:
        """A legend of what ``ax`` labels, if it labels anything (made again only when the labels change)."""
        handles, labels = ax.get_legend_handles_labels()
        key = tuple(zip(labels, map(_look, handles), strict=True))  # a red arm's entry is not a green arm's
        known = self._legends.get(ax)
        if known is not None and known[0] == key:
            return
        if known is not None and known[1] is not None:
            known[1].remove()
        made = ax.legend(handles, labels, **options) if labels else None
        if made is not None:
            made.set_animated(True)  # drawn on its own layer, above the plotted artists
        self._legends[ax] = (key, made)

    def text(
        self,
        x: float,
        y: float,
        text: str,
        transform: Any,
        *,
        color: Any = "k",
        size: float | str = "x-small",
        ha: str = "left",
        va: str = "baseline",
        offset: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Write ``text`` at ``(x, y)`` in ``transform``'s coordinates (``offset`` in points) on top of the picture."""
        self.labels.append((x, y, text, transform, color, size, ha, va, offset))

    def title(self, text: str, *, size: float | str = "medium") -> None:
        """The figure's title line for this update (the layout keeps room for it)."""
        if self._title is None:  # a blank suptitle where the text goes: constrained layout keeps its line free
            self._title = self.figure.suptitle(" ", fontsize=size)
        self.labels.append((0.5, 0.98, text, self.figure.transFigure, "k", size, "center", "top", (0.0, 0.0)))

    def _placed(self) -> list[_Label]:
        height = self.figure.bbox.height
        scale = self.figure.dpi / 72.0
        placed = []
        for x, y, text, transform, color, size, ha, va, (dx, dy) in self.labels:
            px, py = transform.transform((x, y))
            rgb = tuple(round(255 * c) for c in to_rgb(color))
            xy = (float(px + dx * scale), float(height - py - dy * scale))
            anchor = _HA[ha] + ("d" if va == "baseline" and "\n" in text else _VA[va])
            placed.append(_Label(xy, text, anchor, rgb, _points(size) * scale))  # type: ignore[arg-type]
        return placed

    def _signature(self) -> tuple[Any, ...]:
        limits = tuple((ax.get_xlim(), ax.get_ylim()) for ax in self.figure.axes)
        legends = tuple((id(ax), labels) for ax, (labels, _) in self._legends.items())
        return limits, legends

    def _layer(self) -> tuple[Any, Any]:
        """The background (axes without the update's artists) and the legends' layer, drawn when first needed."""
        key = self._signature()
        if key in self._layers:
            self._layers.move_to_end(key)
            background, overlay, positions = self._layers[key]
            for ax, (original, active) in zip(self.figure.axes, positions, strict=True):
                # where this background has the axes; the private setter, since the public one also
                # takes the axes out of the layout
                ax._set_position(original, which="original")  # type: ignore[attr-defined]
                ax._set_position(active, which="active")  # type: ignore[attr-defined]
            return background, overlay
        for ax in self.figure.axes:  # lay out from the grid every time, so the result does not depend on the past
            spec = ax.get_subplotspec()
            if spec is not None:
                ax._set_position(spec.get_position(self.figure))  # type: ignore[attr-defined]
        self.canvas.draw()  # the animated artists (this update's, the legends) are left out
        background = self.canvas.copy_from_bbox(self.figure.bbox)
        renderer = self.canvas.get_renderer()
        renderer.clear()
        legends = [made for _, made in self._legends.values() if made is not None]
        for made in legends:
            made.axes.draw_artist(made)
        overlay = _image(self.canvas).copy() if legends else None
        positions = [(ax.get_position(original=True), ax.get_position()) for ax in self.figure.axes]
        self._layers[key] = (background, overlay, positions)
        while len(self._layers) > self._max_layers:
            self._layers.popitem(last=False)
        return background, overlay

    def rgb(self) -> np.ndarray:
        """The current picture as RGB ``(H, W, 3)``: background, this update's artists, legends, numbers."""
        background, overlay = self._layer()
        self.canvas.restore_region(background)
        shown = self.fixed + self.artists + [made for made in self._lines.values() if made.get_visible()]
        for artist in sorted(shown, key=lambda a: a.get_zorder()):
            if artist.axes is not None:
                artist.axes.draw_artist(artist)
            else:
                self.figure.draw_artist(artist)
        picture = _image(self.canvas)
        if overlay is not None:
            picture = Image.alpha_composite(picture, overlay)
        picture = picture.convert("RGB")
        labels = self._placed()
        if labels:
            draw = ImageDraw.Draw(picture)
            for label in labels:
                font = _font(max(1, round(label.size)))
                spacing = max(1, round(0.2 * label.size))
                draw.multiline_text(
                    label.xy, label.text, fill=label.color, font=font, anchor=label.anchor, spacing=spacing
                )
        return np.asarray(picture)

    def show(self) -> None:
        self.last = self.rgb()
        self.image.width = str(self.last.shape[1])  # its own size: the page must not stretch the pixels
        self.image.value = png_bytes(self.last)


def _look(handle: Any) -> tuple[Any, ...]:
    """What a legend entry copies from its artist: colours, line and marker style, alpha."""
    props: tuple[str, ...]
    if isinstance(handle, Line2D):
        props = ("color", "linestyle", "linewidth", "marker", "markersize", "markerfacecolor", "markeredgecolor")
    else:
        props = ("facecolor", "edgecolor", "linewidth", "linestyle", "hatch")
    return (
        type(handle).__name__,
        handle.get_alpha(),
        *(str(getattr(handle, f"get_{p}")()) for p in props if hasattr(handle, f"get_{p}")),
    )


def _image(canvas: FigureCanvasAgg) -> Any:
    """The canvas's pixels as a Pillow RGBA image (a copy: the canvas is drawn over next)."""
    rgba = np.asarray(canvas.buffer_rgba())
    return Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba.tobytes(), "raw", "RGBA", 0, 1)


def nice_limits(low: float, high: float, *, margin: float = 0.06) -> tuple[float, float]:
    """Axis limits around ``[low, high]`` that move in steps: whole multiples of a round step (1, 1.2, 1.5, 2, ... x 10^k).

    The step is about a fifth of the span, so the limits change only when
    the data cross one of them; limits that change now and then let a view
    reuse its background (ticks, labels) while a slider moves the data.
    """
    if high - low < 1e-9:  # a joint that does not move: a unit either side
        low, high = low - 1.0, high + 1.0
    span = high - low
    step = _nice_ceil((1.0 + 2.0 * margin) * span / 5.0)
    return (
        float(np.floor((low - margin * span) / step) * step),
        float(np.ceil((high + margin * span) / step) * step),
    )


_LADDER = (1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)


def _nice_ceil(x: float) -> float:
    power = 10.0 ** np.floor(np.log10(x))
    return float(next(step for step in _LADDER if step * power >= x * (1 - 1e-12)) * power)


class Explorer(w.VBox):
    """A widget: named controls, a pure model from their values to a result, and a view that draws the result.

    Every change of a control runs ``model(**values)`` and then
    ``draw(result)``; the last result is :attr:`result`, so a test (or a
    notebook cell) reads what is on screen as data. :attr:`controls` maps
    the model's argument names to their widgets; setting a control's
    ``value`` from code is the same as moving it.
    """

    def __init__(
        self,
        controls: Mapping[str, w.ValueWidget],
        model: Callable[..., Any],
        draw: Callable[[Any], None],
        children: list[w.Widget],
        view: FigureView,
    ) -> None:
        super().__init__(children=children)
        self.controls = dict(controls)
        self.view = view
        self._model = model
        self._draw = draw
        self.result: Any = None
        self._holding = 0
        for control in self.controls.values():
            control.observe(self._changed, names="value")

    def frame(self) -> np.ndarray:
        """The plot as it is now, as RGB ``(H, W, 3)``: a frame for slides."""
        return self.view.last if self.view.last is not None else self.view.rgb()

    def values(self) -> dict[str, Any]:
        """The controls' current values, by model argument."""
        return {name: control.value for name, control in self.controls.items()}

    def _changed(self, _change: Any = None) -> None:
        if not self._holding:
            self.refresh()

    @contextlib.contextmanager
    def changing(self) -> Iterator[None]:
        """Change several controls inside the block; the model runs and the view redraws once, at its end."""
        self._holding += 1
        try:
            yield
        finally:
            self._holding -= 1
            if not self._holding:
                self.refresh()

    def refresh(self) -> None:
        """Run the model on the controls' values and draw the result."""
        self.result = self._model(**self.values())
        self._draw(self.result)
