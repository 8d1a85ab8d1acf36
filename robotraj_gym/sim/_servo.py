"""What the joint motors are told at each tick, computed for the whole program at once.

PyBullet's ``POSITION_CONTROL`` motor is a velocity constraint solved at
every physics step ``h``: it asks for the joint velocity

    v' = v + kp (q_target - q) / h + kd (v_target - v)

after the step (``kp``, ``kd`` the normalised ``positionGain`` and
``velocityGain``) and applies whatever torque that takes, up to the effort
limit. With ``kd = 1`` the velocity is set to ``v_target`` plus the
fraction ``kp`` of the position error per step.

The controller sends one setpoint per servo period and the motor holds it
for ``physics_substeps`` physics steps (a zero-order hold) while the arm
moves on. Measured with 1 ms physics steps, 5 per tick, on Example 7.1 (2R
arm) and on a 2 s LSPB of the iiwa from its home (rounded):

=================  ===========================  ===================  ===========  ==============
kp, kd             targets                      2R RMS error (deg)   2R ticks at  iiwa worst
                                                joint 1, joint 2     effort limit RMS (deg)
=================  ===========================  ===================  ===========  ==============
0.1, 1             plan at the period's end     0.17, 0.06           97 %         0.067
0.01, 1            plan at the period's end     0.14, 0.07           73 %         0.072
0.1, 1             hold-compensated             0.031, 0.012         98 %         0.006
0.01, 1            hold-compensated             0.041, 0.002         73 %         0.002
**0.002, 1**       **hold-compensated**         **0.028, 0.009**     **0 %**      **0.005**
0.0025, 0.1        hold-compensated             0.025, 0.08          3 %          0.49
=================  ===========================  ===================  ===========  ==============

(Example 7.1 needs 12 N m of the 2R's 20.) Hence the defaults:

* **Hold-compensated targets**: the plan at the mean instant of the physics
  steps that use them, ``(substeps - 1) / 2`` steps into the period (cubic
  Hermite between the samples at both ends, exact on the quadratic pieces
  of an LSPB), with the planned acceleration fed forward as ``qdd h / kd``
  on the velocity target. Sending the plan of the period's end drives the
  arm half a period ahead.
* **kd = 1**: a softer velocity gain lets gravity and the coupling between
  joints leak through PyBullet's solver (last row).
* **kp = 0.002**, far below PyBullet's usual 0.1-1, which suit 1/240 s
  steps: at 1 ms the position term's pull changes by ``kp v`` every step
  as the arm moves away from the held target, which takes ``I kp v / h``
  of torque (31 N m on the 2R's joint 1 at kp = 0.01): the torque swings
  between the effort limits inside every period. At 0.002 the error still
  decays at ``kp / h = 2`` per second.

Within a period the motors make up its change of velocity in the first
physics step or two and coast through the rest, so the torque a log
reports, that of the last physics step, is not the period's average.
Computed-torque control (``control="computed_torque"``) holds one torque
over the whole period and logs it.
"""

from __future__ import annotations

import math

import numpy as np

from ..planning import Samples

__all__ = ["commands_for", "motor_commands", "torque_setpoints"]


def _hermite(q0, v0, q1, v1, dt: float, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of the cubic through (q0, v0) and (q1, v1) a fraction ``s`` into ``dt``.

    The Hermite basis written with ``h00 = 1 - h01`` and ``d00 = -d01``:
    fewer array operations, and this runs before every execution.
    """
    s2, s3 = s * s, s * s * s
    h01, h10, h11 = -2 * s3 + 3 * s2, s3 - 2 * s2 + s, s3 - s2
    d01, d10, d11 = -6 * s2 + 6 * s, 3 * s2 - 4 * s + 1, 3 * s2 - 2 * s
    step = q1 - q0
    q = q0 + h01 * step + (dt * h10) * v0 + (dt * h11) * v1
    v = (d01 / dt) * step + d10 * v0 + d11 * v1
    return q, v


def motor_commands(samples: Samples, servo_dt: float, substeps: int, velocity_gain: float) -> tuple[list, list]:
    """Target positions and velocities for every tick, as lists (row ``k`` is sent at tick ``k``).

    Row 0 is never sent (it is the starting state).
    """
    q, qd, qdd = samples.q, samples.qd, samples.qdd
    fraction = (substeps - 1) / (2.0 * substeps)
    q_cmd, v_cmd = np.empty_like(q), np.empty_like(qd)
    q_cmd[0], v_cmd[0] = q[0], qd[0]
    q_cmd[1:], v_cmd[1:] = _hermite(q[:-1], qd[:-1], q[1:], qd[1:], servo_dt, fraction)
    lead = servo_dt / substeps / velocity_gain
    v_cmd[1:] += (1.0 - fraction) * lead * qdd[:-1] + fraction * lead * qdd[1:]
    if not (math.isfinite(float(q_cmd.sum())) and math.isfinite(float(v_cmd.sum()))):
        raise ValueError("the motor targets overflow: the program's setpoints are too large")
    return q_cmd.tolist(), v_cmd.tolist()


def torque_setpoints(samples: Samples) -> tuple[list, list, list]:
    """For computed torque: the planned q and qd at every tick, and the mean planned
    acceleration over every period (row ``k`` covers ``t[k-1] .. t[k]``)."""
    qdd = samples.qdd
    mean = np.empty_like(qdd)
    mean[0] = qdd[0]
    mean[1:] = 0.5 * (qdd[:-1] + qdd[1:])
    return samples.q.tolist(), samples.qd.tolist(), mean.tolist()


def commands_for(control: str, samples: Samples, servo_dt: float, substeps: int, gains: dict) -> tuple:
    """What the loop of ``control`` sends, for the whole program."""
    if control == "computed_torque":
        return torque_setpoints(samples)
    return motor_commands(samples, servo_dt, substeps, gains["velocity_gain"])
