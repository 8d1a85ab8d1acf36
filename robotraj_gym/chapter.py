"""Numbers from the chapter's worked examples and figures, in one place.

The planners, figures, demos, notebooks and the grader's reference answers
all read them from here, so a figure and the test that checks it can never
disagree about the input.

Each constant is a read-only mapping (a :class:`~types.MappingProxyType`);
its keys and their types are given by the ``TypedDict`` beside it (for the
type checker: the keys are read-only).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, TypedDict, TypeVar, cast

if TYPE_CHECKING:  # PEP 705 read-only keys (typing.ReadOnly from Python 3.13)
    from typing_extensions import ReadOnly

_Params = TypeVar("_Params", bound=Mapping[str, object])


def _frozen(params: _Params) -> _Params:
    """A read-only view of ``params``, with the type of ``params`` (its keys are ReadOnly)."""
    return cast(_Params, MappingProxyType(params))


class JointMove(TypedDict):
    """A one-segment move of several joints: ``q0`` to ``qf`` in ``tf`` s with acceleration ``acc``."""

    q0: ReadOnly[tuple[float, float]]
    qf: ReadOnly[tuple[float, float]]
    tf: ReadOnly[float]
    acc: ReadOnly[float]


class AccelerationPair(TypedDict):
    """One joint's move ``q0`` to ``qf`` in ``tf`` s, planned with each of two accelerations."""

    q0: ReadOnly[float]
    qf: ReadOnly[float]
    tf: ReadOnly[float]
    accelerations: ReadOnly[tuple[float, float]]


class TimedPoints(TypedDict):
    """One joint's via points and the times it passes them."""

    points: ReadOnly[tuple[float, ...]]
    times: ReadOnly[tuple[float, ...]]


class ViaLSPB(TypedDict):
    """One joint's via points, segment durations, blend acceleration and a letter per point."""

    points: ReadOnly[tuple[float, ...]]
    durations: ReadOnly[tuple[float, ...]]
    acc: ReadOnly[float]
    labels: ReadOnly[str]


class PosePath(TypedDict):
    """Planar tool poses ``(label, x, y, phi)`` and the timing of each straight segment."""

    points: ReadOnly[tuple[tuple[str, float, float, float], ...]]
    segment_tf: ReadOnly[float]
    acc: ReadOnly[float]


class CartesianCase(TypedDict):
    """A straight Cartesian line for a 2R arm (links, joint limits in degrees or None) and its timing."""

    l1: ReadOnly[float]
    l2: ReadOnly[float]
    joint_limits_deg: ReadOnly[tuple[tuple[float, float], tuple[float, float]] | None]
    start: ReadOnly[tuple[float, float]]
    goal: ReadOnly[tuple[float, float]]
    tf: ReadOnly[float]
    acc: ReadOnly[float]
    elbow: ReadOnly[str]


class ArmParameters(TypedDict):
    """Keyword arguments of :class:`~robotraj_gym.robots.Planar2R` for the simulated arm."""

    l1: ReadOnly[float]
    l2: ReadOnly[float]
    link_masses: ReadOnly[tuple[float, float]]
    effort_limits: ReadOnly[float]
    velocity_limits: ReadOnly[float]


class ObstacleAvoidance(TypedDict):
    """A 2R move past a spherical obstacle: straight, and through a via point."""

    q0: ReadOnly[tuple[float, float]]
    qf: ReadOnly[tuple[float, float]]
    via: ReadOnly[tuple[float, float]]
    durations: ReadOnly[tuple[float, float]]
    via_acc: ReadOnly[float]
    straight_acc: ReadOnly[float]
    obstacle_center: ReadOnly[tuple[float, float]]
    obstacle_radius: ReadOnly[float]


#: Example 7.1: a 2R arm, one LSPB segment per joint, degrees and seconds.
#: The chapter's answers: tb = 0.347 s and 0.128 s, vmax = 69.4 and 25.5 deg/s.
EXAMPLE_7_1 = _frozen(JointMove({"q0": (10.0, 25.0), "qf": (90.0, 60.0), "tf": 1.5, "acc": 200.0}))

#: Fig. 7.6: the same move and duration with a gentle and a hard acceleration
#: (joint 1 of Example 7.1; its minimum acceleration is 4*80/1.5^2 = 142.2 deg/s^2).
FIG_7_6 = _frozen(AccelerationPair({"q0": 10.0, "qf": 90.0, "tf": 1.5, "accelerations": (160.0, 400.0)}))

#: Fig. 7.5: two cubic segments for one joint through a via point; the first
#: segment ends at t = 5 s, where the acceleration jumps (Craig's heuristic
#: via velocity, the mean of the two slopes 9 and 10 deg/s).
FIG_7_5 = _frozen(TimedPoints({"points": (30.0, 75.0, 105.0), "times": (0.0, 5.0, 8.0)}))

#: Fig. 7.11: a four-segment LSPB for one joint from A through the via points
#: B, C, D to E (degrees, seconds, deg/s^2).
FIG_7_11 = _frozen(
    ViaLSPB(
        {"points": (10.0, 35.0, 25.0, 40.0, 15.0), "durations": (2.0, 1.5, 1.5, 2.0), "acc": 40.0, "labels": "ABCDE"}
    )
)

#: Fig. 7.1: a path A -> B -> C of planar tool poses (label, x m, y m, phi deg).
#: Timed, each straight segment takes segment_tf seconds, its fraction
#: travelled following an LSPB with acceleration acc (1/s^2).
FIG_7_1 = _frozen(
    PosePath(
        {
            "points": (("A", 0.3, 0.4, 0.0), ("B", 1.1, 1.2, 75.0), ("C", 1.9, 0.5, -30.0)),
            "segment_tf": 1.0,
            "acc": 6.0,
        }
    )
)

#: Fig. 7.2: a straight line that passes 0.1 m from the base of a 2R arm with
#: equal links, where the arm is nearly folded (q2 near +-180 deg): joint 1
#: must spin half a turn while the tool crosses, far above its 3 rad/s limit.
FIG_7_2 = _frozen(
    CartesianCase(
        {
            "l1": 1.0,
            "l2": 1.0,
            "joint_limits_deg": None,
            "start": (-1.0, 0.1),
            "goal": (1.0, 0.1),
            "tf": 2.0,
            "acc": 3.0,
            "elbow": "up",
        }
    )
)

#: Fig. 7.3: with l2 < l1 the workspace is an annulus; the straight line
#: between two reachable points crosses its hole (radius 0.5 m).
FIG_7_3 = _frozen(
    CartesianCase(
        {
            "l1": 1.0,
            "l2": 0.5,
            "joint_limits_deg": None,
            "start": (-1.2, 0.2),
            "goal": (1.2, 0.2),
            "tf": 2.0,
            "acc": 3.0,
            "elbow": "up",
        }
    )
)

#: Fig. 7.4: joint 1 may turn only from -30 to 180 deg. The start is reached
#: elbow up, the goal only elbow down, so following the line needs a change
#: of configuration part way.
FIG_7_4 = _frozen(
    CartesianCase(
        {
            "l1": 1.0,
            "l2": 1.0,
            "joint_limits_deg": ((-30.0, 180.0), (-170.0, 170.0)),
            "start": (1.2, 0.6),
            "goal": (-1.2, 0.6),
            "tf": 3.0,
            "acc": 2.0,
            "elbow": "up",
        }
    )
)

#: The simulated 2R arm of Example 7.1 (the chapter gives no dimensions):
#: two 1 m links of 1 kg, uniform boxes 4 cm square, joints turning about
#: vertical axes (the arm moves in a horizontal plane, so gravity does not
#: load the joints), effort limits 20 N m and velocity limits 3 rad/s.
#: Example 7.1 needs at most 11.7 N m (inverse dynamics: joint 1 at
#: 200 deg/s^2 with the arm nearly stretched, inertia about 2.6 kg m^2, while
#: joint 2 blends too) and 1.2 rad/s.
EXAMPLE_7_1_ARM = _frozen(
    ArmParameters({"l1": 1.0, "l2": 1.0, "link_masses": (1.0, 1.0), "effort_limits": 20.0, "velocity_limits": 3.0})
)

#: Fig. 7.10: via points to avoid a collision, on the simulated 2R arm of
#: EXAMPLE_7_1_ARM (degrees, seconds, metres). A sphere of radius 0.15 m sits
#: 1.5 m from the base at 45 degrees, in the plane of the arm. The straight
#: joint-space LSPB from q0 to qf swings the stretched arm into it; the
#: via-point LSPB (Craig's, section 7.4) tucks the forearm in (elbow near
#: -160 deg) while the arm turns past it, and clears it by about 0.28 m.
FIG_7_10 = _frozen(
    ObstacleAvoidance(
        {
            "q0": (-10.0, 20.0),
            "qf": (130.0, -60.0),
            "via": (95.0, -160.0),
            "durations": (1.25, 1.25),
            "via_acc": 500.0,
            "straight_acc": 180.0,
            "obstacle_center": (1.06, 1.06),
            "obstacle_radius": 0.15,
        }
    )
)
