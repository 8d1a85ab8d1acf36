"""Trajectories through a sequence of points (chapter sections 7.3-7.4): the names of both families.

* :func:`cubic_via`, :func:`quintic_via`, :func:`heuristic_velocities`,
  :func:`spline_velocities`: polynomial segments through every point, in
  :mod:`robotraj_gym.planning.via_polynomial` (docs/reference.md,
  ``#cubic-and-quintic-segments-through-via-points``);
* :func:`lspb_via`: Craig's linear segments with parabolic blends, in
  :mod:`robotraj_gym.planning.via_lspb` (docs/reference.md,
  ``#lspb-through-via-points-section-74`` and
  ``#where-the-blends-sit-and-the-via-error``).

This module keeps ``robotraj_gym.planning.via.<name>`` working; the package,
``from robotraj_gym.planning import lspb_via``, is the usual way in.
"""

from __future__ import annotations

from .via_lspb import lspb_via
from .via_polynomial import cubic_via, heuristic_velocities, quintic_via, spline_velocities

__all__ = ["cubic_via", "heuristic_velocities", "lspb_via", "quintic_via", "spline_velocities"]
