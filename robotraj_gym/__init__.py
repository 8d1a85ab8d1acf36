"""robotraj-gym: trajectory planning for robot arms, as a Gymnasium gym and a course kit.

Importing the package is cheap: it loads numpy and nothing of Gymnasium,
PyBullet or matplotlib. The ``RoboTraj/...`` env ids are registered by
``import robotraj_gym.envs``; when Gymnasium is already imported (``import
gymnasium as gym`` above ``import robotraj_gym``), importing this package
registers them as well, so ``gym.make("RoboTraj/ViaPoint2R-v0")`` works.
"""

import sys as _sys
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import overload as _overload

import numpy as _np

if _TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__version__ = "0.1.0"


@_overload
def deg(radians: float) -> _np.float64: ...
@_overload
def deg(radians: "ArrayLike") -> "NDArray[_np.float64]": ...
def deg(radians: "ArrayLike") -> "_np.float64 | NDArray[_np.float64]":
    """Radians to degrees (the chapter works in degrees)."""
    return _np.degrees(radians)


@_overload
def rad(degrees: float) -> _np.float64: ...
@_overload
def rad(degrees: "ArrayLike") -> "NDArray[_np.float64]": ...
def rad(degrees: "ArrayLike") -> "_np.float64 | NDArray[_np.float64]":
    """Degrees to radians."""
    return _np.radians(degrees)


__all__ = ["__version__", "deg", "rad"]

if "gymnasium" in _sys.modules:  # registering costs nothing more once Gymnasium is loaded
    from . import envs as _envs  # noqa: F401 - importing it registers the RoboTraj/... ids
