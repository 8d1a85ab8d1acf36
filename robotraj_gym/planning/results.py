"""What each planner returns: a :class:`~robotraj_gym.planning.Trajectory` with its results.

Every class here is a :class:`Trajectory` (all its methods evaluate the
planned curve) whose read-only properties hold what the planner computed on
the way: blend times, cruise velocities, via times, ... Arrays are float64
and read-only; joints run along their last axis.

========================  ==================================  ==========================================
class                     returned by                         properties
========================  ==================================  ==========================================
PolynomialTrajectory      ``cubic``, ``quintic``              ``tf``
LSPBTrajectory            ``lspb``                            ``tb``, ``v_max``, ``acc``, ``tf``,
                                                              ``blend_intervals``
ViaTrajectory             ``cubic_via``                       ``via_times``, ``via_velocities``
QuinticViaTrajectory      ``quintic_via``                     those and ``via_accelerations``
LSPBViaTrajectory         ``lspb_via``                        ``tb``, ``t_linear``, ``v``, ``acc``,
                                                              ``durations``, ``via_times``, ``via_error``,
                                                              ``points``, ``point_times``,
                                                              ``blend_intervals``
HermiteTrajectory         ``cartesian_line`` (its joints)     ``tf``, ``space``
========================  ==================================  ==========================================

The constructors check their input and copy it; planners, which build valid
arrays themselves, use :meth:`Trajectory.construct_fast` with the facts as
keywords. The facts are also readable by name through
:attr:`Trajectory.facts`, for code that handles every planner alike.
"""

from __future__ import annotations

from typing import ClassVar

import numpy.typing as npt

from ..validation import number
from .trajectory import FloatArray, Trajectory, owned

__all__ = [
    "HermiteTrajectory",
    "LSPBTrajectory",
    "LSPBViaTrajectory",
    "PolynomialTrajectory",
    "QuinticViaTrajectory",
    "ViaTrajectory",
]


class PolynomialTrajectory(Trajectory):
    """One polynomial from ``q0`` to ``qf``: what :func:`~robotraj_gym.planning.cubic` and
    :func:`~robotraj_gym.planning.quintic` return (docs/reference.md, sections
    "Cubic polynomials" and "Quintic polynomials")."""

    _FACTS = ("tf",)
    _tf: float

    def __init__(self, breakpoints: npt.ArrayLike, coefficients: npt.ArrayLike, *, tf: float) -> None:
        super().__init__(breakpoints, coefficients)
        self._set_facts({"tf": number("tf", tf)})

    @property
    def tf(self) -> float:
        """The duration asked for (s), equal to :attr:`duration`."""
        return self._tf


class LSPBTrajectory(Trajectory):
    """Linear segment with parabolic blends: what :func:`~robotraj_gym.planning.lspb` returns
    (eqs. 7.1-7.9; docs/reference.md, section "Linear segments with parabolic blends").

    Per-joint facts have shape ``(n_joints,)``; a joint that does not move has
    ``tb = v_max = acc = 0``.
    """

    _FACTS = ("tb", "v_max", "acc", "tf", "blend_intervals")
    _tb: FloatArray
    _v_max: FloatArray
    _acc: FloatArray
    _tf: float
    _blend_intervals: FloatArray

    def __init__(
        self,
        breakpoints: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        *,
        tb: npt.ArrayLike,
        v_max: npt.ArrayLike,
        acc: npt.ArrayLike,
        tf: float,
        blend_intervals: npt.ArrayLike,
    ) -> None:
        super().__init__(breakpoints, coefficients)
        self._set_facts(
            {
                "tb": owned("tb", tb),
                "v_max": owned("v_max", v_max),
                "acc": owned("acc", acc),
                "tf": number("tf", tf),
                "blend_intervals": owned("blend_intervals", blend_intervals),
            }
        )

    @property
    def tb(self) -> FloatArray:
        """Blend time of every joint (s): the first ``tb`` seconds accelerate, the last ``tb`` decelerate."""
        return self._tb

    @property
    def v_max(self) -> FloatArray:
        """Cruise velocity of every joint, signed like the motion (``acc * tb``, eq. 7.3)."""
        return self._v_max

    @property
    def acc(self) -> FloatArray:
        """Acceleration of the first blend of every joint, signed like the motion."""
        return self._acc

    @property
    def tf(self) -> float:
        """Duration of the move (s), equal to :attr:`duration`."""
        return self._tf

    @property
    def blend_intervals(self) -> FloatArray:
        """``(2, 2, n_joints)``: ``[start, end]`` of the two blends of every joint (plots shade them)."""
        return self._blend_intervals


class ViaTrajectory(Trajectory):
    """Cubic segments through every point: what :func:`~robotraj_gym.planning.cubic_via` returns
    (docs/reference.md, section "Cubic and quintic segments through via points")."""

    _FACTS: ClassVar[tuple[str, ...]] = ("via_times", "via_velocities")
    _via_times: FloatArray
    _via_velocities: FloatArray

    def __init__(
        self,
        breakpoints: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        *,
        via_times: npt.ArrayLike,
        via_velocities: npt.ArrayLike,
    ) -> None:
        super().__init__(breakpoints, coefficients)
        self._set_facts(
            {
                "via_times": owned("via_times", via_times),
                "via_velocities": owned("via_velocities", via_velocities),
            }
        )

    @property
    def via_times(self) -> FloatArray:
        """``(p,)``: when the trajectory passes each point (s), from 0."""
        return self._via_times

    @property
    def via_velocities(self) -> FloatArray:
        """``(p, n_joints)``: the velocity at each point."""
        return self._via_velocities


class QuinticViaTrajectory(ViaTrajectory):
    """Quintic segments through every point: what :func:`~robotraj_gym.planning.quintic_via` returns."""

    _FACTS = (*ViaTrajectory._FACTS, "via_accelerations")
    _via_accelerations: FloatArray

    def __init__(
        self,
        breakpoints: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        *,
        via_times: npt.ArrayLike,
        via_velocities: npt.ArrayLike,
        via_accelerations: npt.ArrayLike,
    ) -> None:
        super().__init__(breakpoints, coefficients, via_times=via_times, via_velocities=via_velocities)
        self._set_facts({"via_accelerations": owned("via_accelerations", via_accelerations)})

    @property
    def via_accelerations(self) -> FloatArray:
        """``(p, n_joints)``: the acceleration at each point."""
        return self._via_accelerations


class LSPBViaTrajectory(Trajectory):
    """Craig's linear segments with parabolic blends through via points: what
    :func:`~robotraj_gym.planning.lspb_via` returns (docs/reference.md, section
    "LSPB through via points").

    The blend and segment facts are those of the P points the equations were
    applied to (:attr:`points`): P = p, or 3p - 4 with ``pass_through``
    (every interior point between its two pseudo via points).
    """

    _FACTS = (
        "tb",
        "t_linear",
        "v",
        "acc",
        "durations",
        "via_times",
        "via_error",
        "points",
        "point_times",
        "blend_intervals",
    )
    _tb: FloatArray
    _t_linear: FloatArray
    _v: FloatArray
    _acc: FloatArray
    _durations: FloatArray
    _via_times: FloatArray
    _via_error: float
    _points: FloatArray
    _point_times: FloatArray
    _blend_intervals: FloatArray

    def __init__(
        self,
        breakpoints: npt.ArrayLike,
        coefficients: npt.ArrayLike,
        *,
        tb: npt.ArrayLike,
        t_linear: npt.ArrayLike,
        v: npt.ArrayLike,
        acc: npt.ArrayLike,
        durations: npt.ArrayLike,
        via_times: npt.ArrayLike,
        via_error: float,
        points: npt.ArrayLike,
        point_times: npt.ArrayLike,
        blend_intervals: npt.ArrayLike,
    ) -> None:
        super().__init__(breakpoints, coefficients)
        arrays = {
            "tb": tb,
            "t_linear": t_linear,
            "v": v,
            "acc": acc,
            "durations": durations,
            "via_times": via_times,
            "points": points,
            "point_times": point_times,
            "blend_intervals": blend_intervals,
        }
        self._set_facts({name: owned(name, value) for name, value in arrays.items()})
        self._set_facts({"via_error": number("via_error", via_error)})

    @property
    def tb(self) -> FloatArray:
        """``(P, n_joints)``: duration of the blend at every point (s), Craig's t_k."""
        return self._tb

    @property
    def t_linear(self) -> FloatArray:
        """``(P-1, n_joints)``: duration of every segment's straight part (s), Craig's t_jk."""
        return self._t_linear

    @property
    def v(self) -> FloatArray:
        """``(P-1, n_joints)``: velocity of every segment's straight part, Craig's v_jk."""
        return self._v

    @property
    def acc(self) -> FloatArray:
        """``(P, n_joints)``: signed acceleration of every blend, Craig's a_k (zero for a blend of no length)."""
        return self._acc

    @property
    def durations(self) -> FloatArray:
        """``(p-1,)``: nominal duration of every segment between the given points (s), Craig's t_djk."""
        return self._durations

    @property
    def via_times(self) -> FloatArray:
        """``(p,)``: nominal time of every given point (s), the sums of :attr:`durations`."""
        return self._via_times

    @property
    def via_error(self) -> float:
        """Largest ``abs(q(T_k) - q_k)`` over the interior points and joints (``abs(a_k) t_k^2 / 8``):
        how far the blends cut the corners; 0 with ``pass_through``."""
        return self._via_error

    @property
    def points(self) -> FloatArray:
        """``(P, n_joints)``: the points the equations were applied to (with any pseudo via points)."""
        return self._points

    @property
    def point_times(self) -> FloatArray:
        """``(P,)``: the nominal times of :attr:`points` (s)."""
        return self._point_times

    @property
    def blend_intervals(self) -> FloatArray:
        """``(P, 2, n_joints)``: ``[start, end]`` of every blend of every joint (s)."""
        return self._blend_intervals


class HermiteTrajectory(Trajectory):
    """Piecewise cubic through the joint positions and velocities at every servo tick:
    the joint motion of a :func:`~robotraj_gym.planning.cartesian_line` plan."""

    _FACTS = ("tf", "space")
    _tf: float
    _space: str

    def __init__(self, breakpoints: npt.ArrayLike, coefficients: npt.ArrayLike, *, tf: float, space: str) -> None:
        super().__init__(breakpoints, coefficients)
        if not isinstance(space, str):
            raise TypeError(f"space must be a str, got {type(space).__name__}")
        self._set_facts({"tf": number("tf", tf), "space": space})

    @property
    def tf(self) -> float:
        """Duration of the move (s), equal to :attr:`duration`."""
        return self._tf

    @property
    def space(self) -> str:
        """Where the motion was planned: ``"cartesian"``."""
        return self._space
