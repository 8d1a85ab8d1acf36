"""Baselines a learned policy must beat.

* ``straight``: the via points evenly on the straight joint-space line from
  start to goal, at the nominal duration: what a planner does that ignores
  the obstacles (``SequentialVia2R-v0``: every via point straight towards
  the goal; ``LSPBTuning-v0``: the plan at the limits, full acceleration
  and minimum time, which ignores the motors' torque). Every env provides
  it as its ``straight_action()``.
* ``random``: uniform actions in the action Box.
* ``heuristic``: a geometric rule, see :func:`heuristic_action`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BASELINES", "baseline_policy", "heuristic_action", "sequential_heuristic_action"]

BASELINES = ("straight", "random", "heuristic")


#: Clearance (m) the heuristic wants between the via polyline and every obstacle.
HEURISTIC_MARGIN = 0.05


def heuristic_action(env) -> np.ndarray:
    """Shift the via points beside the obstacle until their polyline clears it.

    The rule (planar 2R envs): start from the via points evenly on the
    straight joint-space line; try shifting all of them by one common
    joint-space offset, in 8 directions and 4 sizes (a quarter of the via
    range up to all of it), smallest first; keep the first shift whose
    polyline start -> vias -> goal keeps the arm at least 5 cm from every
    obstacle by the exact link-circle distance, or else the shift with the
    most clearance. It looks only at the straight polyline through the
    points, not at the planned trajectory, which blends past the vias (so
    it can still fail where the blends cut a corner). ``SequentialVia2R-v0``
    gets the same rule one via point at a time (:func:`sequential_heuristic_action`).
    The 7-DOF arm envs have no such geometry and get the straight action; an
    env with a ``heuristic_action`` method of its own (``LSPBTuning-v0``:
    half the acceleration limit, 10% more than the time that needs) uses it.
    """
    own = getattr(env, "heuristic_action", None)
    if callable(own):  # an env with a rule of its own (LSPBTuning)
        return own()
    if callable(getattr(env, "via_point", None)):  # one via point per step (SequentialVia2R)
        return sequential_heuristic_action(env)
    task, scenario = getattr(env, "task", None), getattr(env, "_scenario", None)
    if task is None or scenario is None or not hasattr(task, "polyline_clearance"):
        return env.straight_action()
    start, goal = scenario.start, scenario.goal
    centers, radii = scenario.extra.get("centers"), scenario.extra.get("radii")
    if centers is None or len(radii) == 0:
        return env.straight_action()
    k = env.n_vias
    straight = start + (np.arange(1, k + 1)[:, None] / (k + 1)) * (goal - start)
    offsets = [np.zeros(2), *list(task.detour_offsets(env.frame.half_range, env.frame.via_range))]
    vias = np.array([straight + offset for offset in offsets])
    polylines = np.concatenate(
        [np.broadcast_to(start, (len(vias), 1, 2)), vias, np.broadcast_to(goal, (len(vias), 1, 2))], axis=1
    )
    clearance = task.polyline_clearance(polylines, centers, radii)
    good = np.flatnonzero(clearance >= HEURISTIC_MARGIN)
    best = int(good[0]) if good.size else int(np.argmax(clearance))
    return env.encode(vias[best], start, goal)


def sequential_heuristic_action(env) -> np.ndarray:
    """The heuristic for ``SequentialVia2R-v0``: this step's via point beside the obstacles.

    From where the arm is, the zero action puts the via straight towards the
    goal. The rule tries that and the common offsets of the one-shot rule (8
    directions x 4 sizes of the via range, smallest first), and keeps the
    first whose polyline now -> via -> goal (now -> goal where the via snaps
    to it) keeps the arm 5 cm from every obstacle by the exact link-circle
    distance, or else the one with the most clearance. Re-planned every
    step from the new state, it walks around an obstacle in a few detours;
    like the one-shot rule it looks at the polyline, not at the executed
    cubic or quintic segment, which starts with the arm's current velocity.
    """
    scenario = env._require_scenario()
    task = env.task
    centers, radii = scenario.extra["centers"], scenario.extra["radii"]
    if len(radii) == 0:
        return env.straight_action()
    unit = env.frame.via_range * env.frame.half_range
    offsets = [np.zeros(2), *list(task.detour_offsets(env.frame.half_range, env.frame.via_range))]
    blocks = [np.clip(offset / unit, -1.0, 1.0) for offset in offsets]
    polylines = []
    for block in blocks:
        via, final = env.via_point(block)
        polylines.append(np.vstack([env._q, scenario.goal, scenario.goal] if final else [env._q, via, scenario.goal]))
    clearance = task.polyline_clearance(np.array(polylines), centers, radii)
    good = np.flatnonzero(clearance >= HEURISTIC_MARGIN)
    best = int(good[0]) if good.size else int(np.argmax(clearance))
    return env.encode(blocks[best])


def baseline_policy(name: str, *, seed: int = 0):
    if name not in BASELINES:
        raise ValueError(f"baseline must be one of {BASELINES}, got {name!r}")
    if name == "straight":
        return lambda obs, env: env.straight_action()
    if name == "heuristic":
        return lambda obs, env: heuristic_action(env)
    rng = np.random.default_rng(seed)

    def random_action(obs, env):
        space = env.action_space
        return rng.uniform(space.low, space.high).astype(space.dtype)

    return random_action
