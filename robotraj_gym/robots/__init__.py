"""Robot models: kinematics of the planar 2R arm and of URDF arms.

* :class:`Planar2R`: the analytic two-link arm of Example 7.1;
* :func:`load_arm`: ``"kuka_iiwa"``, ``"panda"`` (arm joints only, fingers
  held) or ``"xarm6"`` from ``pybullet_data``, each with its own PyBullet
  ``DIRECT`` client.

The robot interface
-------------------
Planners (:func:`robotraj_gym.planning.cartesian_line`) and the simulator use
robots by duck typing; both models offer:

* ``task``: ``"planar"`` (a pose is ``(x, y)``) or ``"spatial"`` (a pose is
  a 4 x 4 homogeneous transform of the end effector in the world);
* ``n_joints``, ``joint_names``: the controlled joints, in order;
* ``joint_limits`` ``(n, 2)``: lower and upper positions (rad; +-inf when
  free); ``velocity_limits``, ``effort_limits`` ``(n,)``: rad/s and N m;
* ``home``: a non-singular configuration, the default IK seed;
* ``urdf(path=None)``: path of a URDF describing the arm (the 2R writes one);
* ``fk(q)``: the 2R gives ``(x, y, phi)``, URDF arms the 4 x 4 pose;
* ``jacobian(q)``: rows matching the task, 2 x 2 ``(vx, vy)`` for the 2R,
  6 x n ``(v, omega)`` in world axes for URDF arms;
* ``manipulability(q)``: ``sqrt(det(J J^T))`` (``|det J|`` for the square
  2R Jacobian); ``is_singular(q, tol)``: ``manipulability(q) <= tol``;
* ``ik_endpoint(pose, *, q_seed=None, elbow=None, what="pose")``: the
  configuration a plan starts or ends in, solved globally (the solution
  nearest ``q_seed`` among several starts); raises :class:`WorkspaceError`
  (or :class:`IKError`) naming ``what`` when the pose cannot be reached
  within the joint limits, and says which joint is pinned at its limit when
  that is why;
* ``ik_track(pose, q_seed)``: IK for one servo tick, warm-started from the
  previous solution; returns :class:`IKStep` ``(q, reached, error, cause,
  joint)`` with a best effort instead of raising, and why a tick is not
  reached (out of reach, or a joint at its limit);
* ``fk(q)`` warns (:class:`JointLimitWarning`) for a configuration outside
  the joint limits;
* ``branch(q)`` (the 2R only): ``"up"``, ``"down"`` or None, its IK branch.

The native IK calls are ``Planar2R.ik(xy, elbow="up"|"down")`` and
``UrdfArm.ik(pose, q_seed)``. For simulation a URDF arm also exposes
``joint_indices``, ``ee_link_index`` and ``fixed_joints`` (PyBullet index ->
held position), and the 2R's generated URDF names its joints ``joint1``,
``joint2`` and its tool link ``tool``.
"""

from typing import TYPE_CHECKING

from ._protocol import IK_CAUSES, IKStep, Robot
from .errors import IKError, JointLimitWarning, WorkspaceError
from .planar2r import Planar2R

if TYPE_CHECKING:  # the type checker sees the lazy names below as what they are
    from .urdf_arm import ARMS, ORIENTATION_TOL, POSITION_TOL, UrdfArm, load_arm, pose

    def _implements_robot(model: Planar2R | UrdfArm) -> Robot:
        """Never called: mypy checks here that both models implement the interface."""
        return model


# The URDF arms need PyBullet, which announces itself on stderr when
# imported: load it only when one of them is asked for, so the 2R (and the
# figures drawn with it) stay quiet and light.
_URDF_NAMES = ("ARMS", "ORIENTATION_TOL", "POSITION_TOL", "UrdfArm", "load_arm", "pose")


def __getattr__(name: str) -> object:
    if name in _URDF_NAMES:
        from . import urdf_arm  # lazy: the URDF arms load PyBullet; the 2R does not need it

        return getattr(urdf_arm, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ARMS",
    "IK_CAUSES",
    "ORIENTATION_TOL",
    "POSITION_TOL",
    "IKError",
    "IKStep",
    "JointLimitWarning",
    "Planar2R",
    "Robot",
    "UrdfArm",
    "WorkspaceError",
    "load_arm",
    "pose",
]
