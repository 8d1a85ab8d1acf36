"""The small interface every robot model offers (see the package docstring)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["IK_CAUSES", "IKStep", "Robot"]


#: Why a tick was not reached (``IKStep.cause``): the pose is out of the
#: arm's reach, or reachable only with a joint beyond its limit.
IK_CAUSES = ("workspace", "joint_limit")


class IKStep(NamedTuple):
    """One servo tick of inverse kinematics (what ``Robot.ik_track`` returns).

    ``q`` is always finite: the solution when ``reached`` is True, otherwise
    the best effort (the configuration that comes closest). ``error`` is the
    task-space residual: the position error in m for the planar arm, the pair
    (position error in m, orientation error in rad) for URDF arms.

    When ``reached`` is False, ``cause`` says why (one of :data:`IK_CAUSES`):
    ``"workspace"`` when no configuration reaches the pose even with the
    joint limits removed, ``"joint_limit"`` when one does but needs ``joint``
    (index from 0) beyond its limit, where the best effort is pinned.
    """

    q: NDArray[np.float64]
    reached: bool
    error: float | tuple[float, float]
    cause: str | None = None
    joint: int | None = None


@runtime_checkable
class Robot(Protocol):
    """What :func:`robotraj_gym.planning.cartesian_line` and the simulator use.

    The data members are read-only here: a model may hold them as class
    attributes, instance attributes or properties.
    """

    @property
    def task(self) -> str: ...

    @property
    def n_joints(self) -> int: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def joint_limits(self) -> NDArray[np.float64]: ...

    @property
    def velocity_limits(self) -> NDArray[np.float64]: ...

    @property
    def effort_limits(self) -> NDArray[np.float64]: ...

    @property
    def home(self) -> NDArray[np.float64]: ...

    def fk(self, q: ArrayLike) -> NDArray[np.float64]: ...

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]: ...

    def manipulability(self, q: ArrayLike) -> float | NDArray[np.float64]: ...

    def is_singular(self, q: ArrayLike, tol: float = ...) -> bool | NDArray[np.bool_]: ...

    def ik_endpoint(
        self, pose: ArrayLike, *, q_seed: ArrayLike | None = None, elbow: str | None = None, what: str = "pose"
    ) -> NDArray[np.float64]: ...

    def ik_track(self, pose: ArrayLike, q_seed: ArrayLike) -> IKStep: ...

    def urdf(self, path: str | os.PathLike[str] | None = None) -> Path: ...
