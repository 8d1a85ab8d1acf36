"""Baselines a learned policy must beat.

* ``straight``: the via points evenly on the straight joint-space line from
  start to goal: what a planner does that ignores the obstacles
  (``LSPBTuning-v0``: the plan at the limits, full acceleration and minimum
  time, which ignores the motors' torque).
* ``random``: uniform actions in the action Box.
* ``heuristic``: a geometric rule, see :func:`heuristic_action`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BASELINES", "baseline_policy", "heuristic_action"]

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
    it can still fail where the blends cut a corner). The 7-DOF arm envs
    have no such geometry and get the straight action; an env with a
    ``heuristic_action`` method of its own (``LSPBTuning-v0``: half the
    acceleration limit, 10% more than the time that needs) uses it.
    """
    own = getattr(env, "heuristic_action", None)
    if callable(own):  # an env with a rule of its own (LSPBTuning)
        return own()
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
