"""Lecture widgets: the chapter's quantities under an instructor's hands, in a notebook (ipywidgets).

* :func:`lspb_explorer`: θ_i, θ_f, t_f, ``|θ̈|`` and the joint count against
  the LSPB, its blend times, cruise velocity and feasibility bound; cubic,
  quintic and S-curve overlays (planner);
* :func:`via_point_editor`: via points and the obstacle of Fig. 7.10,
  clearance and collision; a button executes and plays back (planner, then
  simulator);
* :func:`servo_explorer`: servo period, gains and control mode against the
  tracking error (simulator);
* :func:`cartesian_explorer`: a straight line's ends and the three hazards
  of section 7.2 (planner);
* :func:`playback`: scrub or play any :class:`~robotraj_gym.sim.ExecutionLog`
  (renderer).

Each widget is a small pure *model* (:func:`lspb_model`, :func:`via_model`,
:func:`servo_model`, :func:`cartesian_model`: control values in, the data
drawn out, built on :mod:`robotraj_gym.planning` and :mod:`robotraj_gym.sim`)
and a thin view around it. A widget's ``controls`` maps the model's
arguments to their sliders; setting a control's ``value`` from code is the
same as moving it, and ``result`` is what is on screen, as data. Figures
are drawn by Agg into an ``ipywidgets.Image``, so they show in JupyterLab
with any matplotlib backend (or none) and in headless kernels alike.

Needs ``ipywidgets`` (the ``course`` extra). Usage, in a notebook::

    from robotraj_gym.widgets import lspb_explorer
    lspb_explorer()
"""

from .cartesian import CartesianData, cartesian_explorer, cartesian_model
from .lspb import SCURVE_AVAILABLE, LSPBData, lspb_explorer, lspb_model
from .playback import playback
from .servo import ServoData, servo_explorer, servo_model
from .via import ViaData, via_model, via_point_editor

__all__ = [
    "SCURVE_AVAILABLE",
    "CartesianData",
    "LSPBData",
    "ServoData",
    "ViaData",
    "cartesian_explorer",
    "cartesian_model",
    "lspb_explorer",
    "lspb_model",
    "playback",
    "servo_explorer",
    "servo_model",
    "via_model",
    "via_point_editor",
]
