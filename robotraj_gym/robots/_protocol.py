"""The small interface every robot model offers (see the package docstring)."""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

__all__ = ["IKStep", "Robot"]


class IKStep(NamedTuple):
    """One servo tick of inverse kinematics (what ``Robot.ik_track`` returns).

    ``q`` is always finite: the solution when ``reached`` is True, otherwise
    the best effort (the configuration that comes closest). ``error`` is the
    task-space residual: the position error in m for the planar arm, the pair
    (position error in m, orientation error in rad) for URDF arms.
    """

    q: np.ndarray
    reached: bool
    error: Any


@runtime_checkable
class Robot(Protocol):
    """What :func:`robotraj_gym.planning.cartesian_line` and the simulator use."""

    task: str
    n_joints: int
    joint_names: tuple
    joint_limits: np.ndarray
    velocity_limits: np.ndarray
    effort_limits: np.ndarray
    home: np.ndarray

    def fk(self, q): ...

    def jacobian(self, q): ...

    def manipulability(self, q): ...

    def is_singular(self, q, tol=...): ...

    def ik_endpoint(self, pose, *, q_seed=None, elbow=None) -> np.ndarray: ...

    def ik_track(self, pose, q_seed) -> IKStep: ...

    def urdf(self, path=None): ...
