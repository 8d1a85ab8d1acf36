"""Trajectory planning in pure numpy/scipy: every planner returns a :class:`Trajectory`.

* :func:`cubic`, :func:`quintic`: point-to-point polynomials (section 7.3);
* :func:`lspb`: linear segments with parabolic blends (eqs. 7.1-7.9).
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
from .trajectory import SERVO_PERIOD, Samples, Trajectory
from .via import cubic_via, heuristic_velocities, lspb_via, quintic_via, spline_velocities

__all__ = [
    "SERVO_PERIOD",
    "CartesianPlan",
    "InfeasibleTrajectoryError",
    "JointSpacePlan",
    "PathReport",
    "PlanComparison",
    "Samples",
    "Trajectory",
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
    "spline_velocities",
]
