"""Typed errors of the planners: what was asked, the bound, the joint."""

from __future__ import annotations

from ..validation import format_pair  # one rule for printing two close numbers, shared with the input checks

__all__ = ["InfeasibleTrajectoryError", "format_pair"]


class InfeasibleTrajectoryError(ValueError):
    """A plan the limits do not allow.

    Attributes
    ----------
    quantity : str
        Which input is out of range ("acceleration", "velocity", "duration").
    asked : float
        The value the caller gave.
    bound : float
        The limit it violates (a minimum or a maximum, see ``kind``).
    kind : str
        ``"minimum"`` when ``asked`` must be at least ``bound``, ``"maximum"``
        when it must be at most ``bound``. ``bound`` is also the nearest
        feasible value.
    joint : int or None
        Index of the first joint that violates the bound.
    segment : int or None
        Index of the segment (or via point) for multi-segment planners.
    """

    def __init__(
        self,
        message: str,
        *,
        quantity: str,
        asked: float,
        bound: float,
        kind: str,
        joint: int | None = None,
        segment: int | None = None,
    ):
        super().__init__(message)
        self.quantity = quantity
        self.asked = float(asked)
        self.bound = float(bound)
        self.kind = kind
        self.joint = joint
        self.segment = segment

    @property
    def nearest_feasible(self) -> float:
        """The feasible value closest to what was asked (the bound itself)."""
        return self.bound
