"""Trajectory planning in pure numpy/scipy: every planner returns a :class:`Trajectory`.

* :func:`cubic`, :func:`quintic`: point-to-point polynomials (section 7.3);
* :func:`lspb`: linear segments with parabolic blends (eqs. 7.1-7.9);
* :func:`scurve`: jerk-limited seven-phase (double-S) rest-to-rest moves,
  time-synchronised like Ruckig's (beyond the chapter);
* :func:`cubic_via`, :func:`quintic_via`, :func:`lspb_via`: through via
  points (sections 7.3-7.4);
* :func:`cartesian_line`, :func:`compare_joint_cartesian`: straight lines
  in Cartesian space (section 7.6).

Each planner's result is a subclass of :class:`Trajectory` whose read-only
properties hold what the planner computed (:class:`LSPBTrajectory` has
``tb``, ``v_max``, ...; see :mod:`robotraj_gym.planning.results`). The
equations are in docs/reference.md.
"""

from .cartesian import (
    CartesianPlan,
    JointSpacePlan,
    PathReport,
    PlanComparison,
    cartesian_line,
    compare_joint_cartesian,
)
from .errors import InfeasibleTrajectoryError
from .lspb import blend_time, lspb, minimum_time
from .polynomial import cubic, cubic_coefficients, quintic, quintic_coefficients
from .results import (
    HermiteTrajectory,
    LSPBTrajectory,
    LSPBViaTrajectory,
    PolynomialTrajectory,
    QuinticViaTrajectory,
    ViaTrajectory,
)
from .scurve import SCurveTrajectory, SCurveViaTrajectory, scurve, scurve_minimum_time, scurve_via
from .trajectory import SERVO_PERIOD, Samples, Trajectory
from .via_lspb import lspb_via
from .via_polynomial import cubic_via, heuristic_velocities, quintic_via, spline_velocities

__all__ = [
    "SERVO_PERIOD",
    "CartesianPlan",
    "HermiteTrajectory",
    "InfeasibleTrajectoryError",
    "JointSpacePlan",
    "LSPBTrajectory",
    "LSPBViaTrajectory",
    "PathReport",
    "PlanComparison",
    "PolynomialTrajectory",
    "QuinticViaTrajectory",
    "SCurveTrajectory",
    "SCurveViaTrajectory",
    "Samples",
    "Trajectory",
    "ViaTrajectory",
    "blend_time",
    "cartesian_line",
    "compare_joint_cartesian",
    "cubic",
    "cubic_coefficients",
    "cubic_via",
    "heuristic_velocities",
    "lspb",
    "lspb_via",
    "minimum_time",
    "quintic",
    "quintic_coefficients",
    "quintic_via",
    "scurve",
    "scurve_minimum_time",
    "scurve_via",
    "spline_velocities",
]
