"""Response time of the planning-only lecture widgets to a control change.

A response is everything between setting a control's ``value`` (what a
slider drag does) and the new PNG being in the widget's image: the model
(the planner, the clearance or the hazard report) and the view (matplotlib
drawing with Agg, PNG encoding). Traitlets run the observers synchronously,
so timing the assignment times the whole response; the browser's share (the
PNG over the kernel's websocket and its decoding) is not included.

Each case alternates between two control values, so every assignment is a
change. The model alone is timed too, to show where the time goes. The
cases run interleaved (lspb, via, cartesian, lspb, ...) so a burst of load
on the shared machine hits all of them; the table reports medians. There is
no peer: the target is absolute, 100 ms per response.

Alternating two values lets a view reuse the background it drew for each
(axes, ticks and legends are drawn once per set of axis limits and kept).
A drag moves through many values, and now and then the data cross an
axis limit and the whole figure is drawn again; the drag rows step each
slider through a range as a hand would and report the median, the 90th
percentile and the worst response over the drag, redraws included. The servo explorer
and the playback are left out on purpose: one runs a physics simulation per
change, the other renders PyBullet frames.

Run:  python benchmarks/bench_widgets.py [--rounds N] [--no-drags]
"""

from __future__ import annotations

import argparse
import gc
import os
import statistics
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

from robotraj_gym.chapter import FIG_7_2, FIG_7_10
from robotraj_gym.widgets import (
    cartesian_explorer,
    cartesian_model,
    lspb_explorer,
    lspb_model,
    via_model,
    via_point_editor,
)

TARGET = 0.100  # seconds per response


@dataclass
class Case:
    name: str
    change: Callable[[int], object]  # the i-th control change (the widget redraws)
    model: Callable[[int], object]  # the same change, model only
    response: list[float]
    model_only: list[float]


def _timed(fn: Callable[[int], object], i: int) -> float:
    gc.disable()
    try:
        start = time.perf_counter()
        fn(i)
        return time.perf_counter() - start
    finally:
        gc.enable()


def _cases() -> list[Case]:
    lspb_w = lspb_explorer()
    accs = (180.0, 220.0)

    via_w = via_point_editor()
    via_a, via_b = (90.0, -150.0), (95.0, -160.0)
    obstacle = (*FIG_7_10["obstacle_center"], FIG_7_10["obstacle_radius"])

    cart_w = cartesian_explorer("singularity")
    (x0, _), (x1, _) = FIG_7_2["start"], FIG_7_2["goal"]
    heights = (0.15, 0.1)

    def lspb_change(i: int) -> None:
        lspb_w.acc.value = accs[i % 2]

    def via_change(i: int) -> None:
        via_w.via_sliders[0][0].value = (via_a, via_b)[i % 2][0]  # one slider moved: one response

    def cart_change(i: int) -> None:
        y = heights[i % 2]
        cart_w.sliders["start_y"].value = y  # a single slider: the line tilts

    return [
        Case(
            "lspb_explorer: |acc| slider",
            lspb_change,
            lambda i: lspb_model([10, 25], [90, 60], 1.5, accs[i % 2]),
            [],
            [],
        ),
        Case(
            "via_point_editor: via theta1 slider",
            via_change,
            lambda i: via_model([(via_a, via_b)[i % 2]], obstacle=obstacle),
            [],
            [],
        ),
        Case(
            "cartesian_explorer: start y slider (IK every 20 ms)",
            cart_change,
            lambda i: cartesian_model("singularity", (x0, heights[i % 2]), (x1, 0.1), 2.0),
            [],
            [],
        ),
    ]


def _drags() -> list[tuple[str, Callable[[float], object], list[float]]]:
    """Sliders stepped through a range as a hand drags them: (name, set value, values)."""
    lspb_w = lspb_explorer()
    via_w = via_point_editor()
    cart_w = cartesian_explorer("singularity")

    def set_acc(value: float) -> None:
        lspb_w.acc.value = value

    def set_tf(value: float) -> None:
        lspb_w.controls["tf"].value = value

    def set_via(value: float) -> None:
        via_w.via_sliders[0][0].value = value

    def set_start_y(value: float) -> None:
        cart_w.sliders["start_y"].value = value

    return [
        ("lspb_explorer: |acc| dragged 150 -> 600 (step 5)", set_acc, [150.0 + 5.0 * k for k in range(91)]),
        ("lspb_explorer: t_f dragged 1.5 -> 3.0 (step 0.05)", set_tf, [1.5 + 0.05 * k for k in range(31)]),
        ("via_point_editor: via theta1 dragged 60 -> 120 (step 1)", set_via, [60.0 + k for k in range(61)]),
        (
            "cartesian_explorer: start y dragged 0.6 -> 0.05 (step 0.01)",
            set_start_y,
            [0.6 - 0.01 * k for k in range(56)],
        ),
    ]


def _drag_table() -> None:
    print("\n| drag (every value a change) | responses | median (ms) | 90th percentile (ms) | worst (ms) |")
    print("|---|---:|---:|---:|---:|")
    for name, set_value, values in _drags():
        times = [_timed(lambda _, f=set_value, v=v: f(v), 0) for v in values]
        tenth = statistics.quantiles(times, n=10)[-1]
        print(f"| {name} | {len(times)} | {_ms(statistics.median(times))} | {_ms(tenth)} | {_ms(max(times))} |")


def _reference() -> float:
    """A fixed pure-Python workload, so that numbers from a loaded machine can be scaled."""
    return min(_timed(lambda _: sum(range(10**7)), 0) for _ in range(3))


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:,.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--no-drags", action="store_true", help="only the alternating table")
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # matplotlib's layout warnings are not the subject
    cases = _cases()
    for case in cases:  # warm-up: first draws lay out fonts and caches
        case.change(1)
        case.model(1)
    for i in range(args.rounds):
        for case in cases:
            case.response.append(_timed(case.change, i))
            case.model_only.append(_timed(case.model, i))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"{args.rounds} rounds, {os.cpu_count()} cores, load average {load:.1f} while measuring; "
        f"reference: sum(range(10**7)) takes {_reference() * 1e3:.0f} ms here, to scale by\n"
    )
    print("| widget, control | response median (ms) | model alone (ms) | drawing (ms) | target | met |")
    print("|---|---:|---:|---:|---:|:-:|")
    for case in cases:
        response, model = statistics.median(case.response), statistics.median(case.model_only)
        print(
            f"| {case.name} | {_ms(response)} | {_ms(model)} | {_ms(response - model)} | "
            f"< {_ms(TARGET)} | {'yes' if response < TARGET else 'NO'} |"
        )
    if not args.no_drags:
        _drag_table()


if __name__ == "__main__":
    main()
