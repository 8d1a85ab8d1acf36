"""From a program to servo setpoints: steps 2-4 of chapter section 7.5, done once.

A controller fetches each segment, converts it to joint space and generates
desired positions and velocities every servo period. Here the whole program
is sampled before the loop starts (one vectorised call), so the loop itself
only sends numbers it already has; that keeps each tick as cheap as a bare
PyBullet loop.

Programs
--------
* a :class:`~robotraj_gym.planning.Trajectory`;
* a list or tuple of them, executed back to back (each must start where the
  previous one ends, at the same velocity: :meth:`Trajectory.then`);
* a plan with a joint-space ``trajectory`` attribute
  (:class:`~robotraj_gym.planning.cartesian.CartesianPlan`: the IK was solved
  at planning time, step 3 of section 7.5);
* :class:`~robotraj_gym.planning.Samples` already on the servo grid
  ``0, dt, 2 dt, ...`` (for callers that generate setpoints themselves).

The servo grid never shortens a period: a program whose duration is not a
multiple of the period gets one more tick, at which the setpoint holds the
final position at rest (what a :class:`Trajectory` does after its end).
"""

from __future__ import annotations

import numpy as np

from ..planning import Samples, Trajectory
from ..validation import positive

__all__ = ["check_servo_period", "setpoints"]

# Relative tolerance for "on the servo grid".
_GRID_RTOL = 1e-9


def check_servo_period(servo_dt) -> float:
    """``servo_dt`` as a float, or ``ValueError`` unless finite and > 0."""
    return positive("servo_dt", servo_dt, hint="seconds; the chapter uses 0.005 s")


def _as_trajectory(program) -> Trajectory | None:
    if isinstance(program, Trajectory):
        return program
    if isinstance(program, (list, tuple)) and not isinstance(program, Samples):  # Samples is a tuple too
        if not program:
            raise ValueError("the program is an empty list: give at least one Trajectory")
        bad = [type(p).__name__ for p in program if not isinstance(p, Trajectory)]
        if bad:
            raise TypeError(f"a program list must hold Trajectory objects only, got {', '.join(bad)}")
        chained = program[0]
        for k, segment in enumerate(program[1:], start=1):
            if segment.n_joints != chained.n_joints:
                raise ValueError(
                    f"segment {k} of the program has {segment.n_joints} joints, segment 0 has {chained.n_joints}"
                )
            chained = chained.then(segment)
        return chained
    inner = getattr(program, "trajectory", None)
    if isinstance(inner, Trajectory):
        return inner
    return None


def _on_grid(trajectory: Trajectory, servo_dt: float) -> Samples:
    s = trajectory.sample(servo_dt)
    if s.t.size > 1 and s.t[-1] - s.t[-2] < servo_dt * (1.0 - _GRID_RTOL):
        t = s.t.copy()
        t[-1] = (t.size - 1) * servo_dt
        qd, qdd = s.qd.copy(), s.qdd.copy()
        qd[-1] = 0.0
        qdd[-1] = 0.0
        return Samples(t, s.q, qd, qdd)
    return s


def _check_samples(s: Samples, servo_dt: float) -> Samples:
    t = np.asarray(s.t, dtype=float)
    arrays = [np.asarray(a, dtype=float) for a in (s.q, s.qd, s.qdd)]
    if t.ndim != 1 or t.size < 1 or any(a.ndim != 2 or a.shape[0] != t.size for a in arrays):
        shapes = ", ".join(str(np.shape(a)) for a in (s.t, s.q, s.qd, s.qdd))
        raise ValueError(f"Samples must have t (N,) and q, qd, qdd (N, n_joints), got shapes {shapes}")
    expected = np.arange(t.size) * servo_dt
    if not np.allclose(t, expected, rtol=0.0, atol=_GRID_RTOL * max(servo_dt, float(expected[-1]))):
        raise ValueError(f"Samples must lie on the servo grid 0, {servo_dt:g}, {2 * servo_dt:g}, ... s")
    return Samples(t, *arrays)


def setpoints(program, servo_dt: float, n_joints: int) -> Samples:
    """Desired position, velocity and acceleration at every servo tick.

    Raises ``ValueError`` when the program's joint count is not
    ``n_joints`` or a setpoint is NaN or infinite (a huge polynomial can
    overflow when sampled), and ``TypeError`` for what is not a program.
    """
    servo_dt = check_servo_period(servo_dt)
    trajectory = _as_trajectory(program)
    if trajectory is not None:
        s = _on_grid(trajectory, servo_dt)
    elif isinstance(program, Samples):
        s = _check_samples(program, servo_dt)
    else:
        raise TypeError(
            f"cannot execute a {type(program).__name__}: give a Trajectory, a list of them, "
            "a plan with a .trajectory (CartesianPlan) or Samples on the servo grid"
        )
    if s.q.shape[1] != n_joints:
        raise ValueError(f"the program has {s.q.shape[1]} joints but the robot has {n_joints}")
    for name, values in (("position", s.q), ("velocity", s.qd), ("acceleration", s.qdd)):
        if not np.isfinite(values).all():
            tick, joint = np.argwhere(~np.isfinite(values))[0]
            raise ValueError(
                f"non-finite desired {name} {values[tick, joint]!r} for joint {joint} at t = {s.t[tick]:.6g} s (tick {tick})"
            )
    return s
