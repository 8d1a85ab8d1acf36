"""``servo_explorer()``: the servo period, the gains and the control mode against the tracking error (section 7.5).

Example 7.1 (LSPB, ``|θ̈|`` = 200 °/s², t_f = 1.5 s) runs on the simulated 2R
arm through the simulator's servo loop: every period the setpoint goes to
the joints, the physics advances in 1 ms steps, the joints are read back.
Lengthening the period from the chapter's 5 ms to 20 ms holds each setpoint
four times as long and the error grows; the gains and the control mode
(PyBullet's position motors or computed torque) change it too. The plot
shows the error over time and the RMS error of every run made so far
against its period, so the trend builds up as the slider moves.

Every change is a whole physics run, not a plan, so the sliders act when
released. :func:`servo_model` is the pure
part; :func:`servo_explorer` the widget.
"""

from __future__ import annotations

from dataclasses import dataclass

import ipywidgets as w  # type: ignore[import-untyped]  # ships no type information
import numpy as np

from ..chapter import EXAMPLE_7_1
from ..planning import LSPBTrajectory, lspb
from ..sim import CONTROL_MODES, ExecutionLog, Simulator
from ._view import Explorer, FigureView

__all__ = ["PERIODS_MS", "PHYSICS_STEP", "ServoData", "servo_explorer", "servo_model"]

#: The servo periods offered (ms): the chapter's 5 ms and around it.
PERIODS_MS = (1, 2, 5, 10, 20)
#: The physics step (s) kept for every period: the period is a whole number of these.
PHYSICS_STEP = 0.001


def example_7_1_plan() -> LSPBTrajectory:
    """Example 7.1 in radians (the simulator's unit)."""
    rad = np.radians
    return lspb(rad(EXAMPLE_7_1["q0"]), rad(EXAMPLE_7_1["qf"]), tf=EXAMPLE_7_1["tf"], acc=rad(EXAMPLE_7_1["acc"]))


@dataclass(frozen=True)
class ServoData:
    """One run of Example 7.1: the settings, the :class:`~robotraj_gym.sim.ExecutionLog`, its errors in degrees."""

    period_ms: float
    control: str
    position_gain: float
    kp: float
    kd: float
    log: ExecutionLog

    @property
    def rms_error(self) -> np.ndarray:
        """RMS tracking error per joint (degrees)."""
        return np.degrees(self.log.rms_error)

    @property
    def max_error(self) -> np.ndarray:
        return np.degrees(self.log.max_error)


def servo_model(
    period_ms: float = 5.0,
    control: str = "position",
    position_gain: float = 0.002,
    kp: float = 400.0,
    kd: float = 40.0,
) -> ServoData:
    """Execute Example 7.1 with this servo period (ms), control mode and gains; return the run.

    ``position_gain`` is PyBullet's normalised motor gain (position
    control); ``kp``, ``kd`` are the computed-torque gains (1/s², 1/s). The
    physics step stays :data:`PHYSICS_STEP`, so only the period changes.
    """
    substeps = round(period_ms * 1e-3 / PHYSICS_STEP)
    if substeps < 1 or not np.isclose(substeps * PHYSICS_STEP, period_ms * 1e-3):
        raise ValueError(
            f"period_ms must be a whole number of {PHYSICS_STEP * 1e3:g} ms physics steps, got {period_ms}"
        )
    with Simulator(
        "planar2r",
        servo_dt=substeps * PHYSICS_STEP,
        physics_substeps=substeps,
        control=control,
        position_gain=position_gain,
        torque_gains=(kp, kd),
    ) as sim:
        log = sim.execute(example_7_1_plan())
    return ServoData(float(period_ms), control, float(position_gain), float(kp), float(kd), log)


class _ServoView:
    def __init__(self) -> None:
        self.view = FigureView((10.0, 4.2))
        self.ax_e, self.ax_r = self.view.figure.subplots(1, 2, width_ratios=[1.5, 1])
        self.ax_e.set_xlabel("time (s)")
        self.ax_e.set_ylabel("tracking error q_des − q (°)")
        self.ax_r.set_xlabel("servo period (ms)")
        self.ax_r.set_ylabel("RMS error, joint 1 (°)")
        self.ax_r.set_xscale("log")
        self.ax_r.set_xticks(PERIODS_MS, [str(p) for p in PERIODS_MS])
        self.ax_r.minorticks_off()
        for ax in (self.ax_e, self.ax_r):
            ax.grid(True, alpha=0.3)
        self.history: dict[tuple[str, float, float, float], dict[float, float]] = {}
        self.numbers = w.HTML()

    def draw(self, data: ServoData) -> None:
        v, log = self.view, data.log
        v.forget()
        for j, name in enumerate(log.joint_names):
            label = f"{name}: RMS {data.rms_error[j]:.4f}°, max {data.max_error[j]:.4f}°"
            v.keep(self.ax_e.plot(log.t, np.degrees(log.error[:, j]), color=f"C{j}", label=label))
        self.ax_e.relim()
        self.ax_e.autoscale_view()
        key = (data.control, data.position_gain, data.kp, data.kd)
        self.history.setdefault(key, {})[data.period_ms] = float(data.rms_error[0])
        for n, (settings, runs) in enumerate(self.history.items()):
            periods = sorted(runs)
            current = settings == key
            style = {"lw": 2.0 if current else 1.0, "alpha": 1.0 if current else 0.4, "color": f"C{n % 10}"}
            v.keep(self.ax_r.plot(periods, [runs[p] for p in periods], "o-", label=_settings_label(settings), **style))
        v.keep(self.ax_r.plot([data.period_ms], [data.rms_error[0]], "o", ms=11, mfc="none", mec="k"))
        self.ax_r.relim()
        self.ax_r.autoscale_view()
        v.legend(self.ax_e, loc="upper right", fontsize="x-small")
        v.legend(self.ax_r, loc="upper left", fontsize="x-small")
        v.keep(
            self.view.figure.suptitle(
                f"Example 7.1 on the simulated 2R: {data.control} control, servo period {data.period_ms:g} ms "
                f"({log.ticks} ticks)",
                fontsize="medium",
            )
        )
        self.numbers.value = (
            f"<b>RMS tracking error</b> θ1 {data.rms_error[0]:.4f}°, θ2 {data.rms_error[1]:.4f}° · "
            f"max θ1 {data.max_error[0]:.4f}°, θ2 {data.max_error[1]:.4f}° · simulated in {log.wall_time * 1e3:.0f} ms"
        )
        v.show()


def _settings_label(settings: tuple[str, float, float, float]) -> str:
    control, gain, kp, kd = settings
    return f"position, gain {gain:g}" if control == "position" else f"computed torque, Kp {kp:g}, Kd {kd:g}"


class ServoExplorer(Explorer):
    """The widget :func:`servo_explorer` returns; ``result`` is a :class:`ServoData`."""

    def __init__(self, period_ms: float, control: str) -> None:
        style = {"description_width": "130px"}
        wide = w.Layout(width="470px")
        self._view = _ServoView()
        controls = {
            "period_ms": w.SelectionSlider(
                options=PERIODS_MS,
                value=period_ms,
                description="servo period (ms)",
                style=style,
                layout=wide,
                continuous_update=False,
            ),
            "control": w.ToggleButtons(options=CONTROL_MODES, value=control, description="control", style=style),
            "position_gain": w.FloatLogSlider(
                value=0.002,
                base=10,
                min=-4,
                max=-1,
                step=0.1,
                description="position gain",
                style=style,
                layout=wide,
                continuous_update=False,
                readout_format=".4f",
            ),
            "kp": w.FloatLogSlider(
                value=400.0,
                base=10,
                min=1,
                max=4,
                step=0.1,
                description="Kp (1/s²)",
                style=style,
                layout=wide,
                continuous_update=False,
                readout_format=".0f",
            ),
            "kd": w.FloatLogSlider(
                value=40.0,
                base=10,
                min=0,
                max=3,
                step=0.1,
                description="Kd (1/s)",
                style=style,
                layout=wide,
                continuous_update=False,
                readout_format=".1f",
            ),
        }
        rows = [
            controls["period_ms"],
            controls["control"],
            controls["position_gain"],
            w.HBox([controls["kp"], controls["kd"]]),
            self._view.numbers,
            self._view.view.image,
        ]
        super().__init__(controls, servo_model, self._draw, rows, self._view.view)
        self.refresh()

    def _draw(self, data: ServoData) -> None:
        position = data.control == "position"
        self.controls["position_gain"].disabled = not position
        self.controls["kp"].disabled = self.controls["kd"].disabled = position
        self._view.draw(data)

    @property
    def history(self) -> dict[tuple[str, float, float, float], dict[float, float]]:
        """RMS error of joint 1 (degrees) by settings ``(control, position gain, Kp, Kd)`` and period (ms)."""
        return self._view.history


def servo_explorer(period_ms: float = 5.0, control: str = "position") -> ServoExplorer:
    """Servo period, control mode and gains against the tracking error of Example 7.1 on the simulated 2R."""
    if period_ms not in PERIODS_MS:
        raise ValueError(f"period_ms must be one of {PERIODS_MS}, got {period_ms}")
    if control not in CONTROL_MODES:
        raise ValueError(f"control must be one of {CONTROL_MODES}, got {control!r}")
    return ServoExplorer(period_ms, control)
