"""Baselines a learned policy must beat.

* ``straight``: the via points evenly on the straight joint-space line from
  start to goal, at the nominal duration: what a planner does that ignores
  the obstacles (``SequentialVia2R-v0``: every via point straight towards
  the goal; ``LSPBTuning-v0``: the plan at the limits, full acceleration
  and minimum time, which ignores the motors' torque). Every env provides
  it as its ``straight_action()``.
* ``random``: uniform actions in the action Box.
* ``heuristic``: a geometric rule, see :func:`heuristic_action`.
* ``cem``: the cross-entropy method on the episode's own rewards, without
  physics (:func:`cem_action`): a search baseline, not a policy, since it
  tries hundreds of actions per episode through ``evaluate_actions``.
* ``oracle``: a wider search on the same rewards (:func:`oracle_action`):
  the cross-entropy method restarted from the straight and the heuristic
  action with a larger population, the best of all. It estimates what is
  achievable in the action space, an upper bound for a policy that acts
  from the observation alone (which cannot try actions first).
"""

from __future__ import annotations

import numpy as np

from ..envs._planar_task import HEURISTIC_MARGIN

__all__ = [
    "BASELINES",
    "baseline_policy",
    "cem_action",
    "heuristic_action",
    "oracle_action",
    "sequential_heuristic_action",
]

BASELINES = ("straight", "random", "heuristic", "cem", "oracle")

#: The cross-entropy search's defaults: K actions per round, the best ones kept, rounds,
#: the first round's spread (in action units), how much of the old spread a round keeps.
CEM_POPULATION, CEM_ELITES, CEM_ITERATIONS, CEM_INITIAL_STD, CEM_SMOOTHING = 64, 8, 4, 0.5, 0.2
#: The oracle's search: each restart's population, elites and rounds (three times the cem's budget per restart).
ORACLE_POPULATION, ORACLE_ELITES, ORACLE_ITERATIONS = 128, 16, 6


def heuristic_action(env) -> np.ndarray:
    """Shift the via points beside the obstacle until their polyline clears it.

    The rule (planar 2R envs, :meth:`PlanarTask.heuristic_vias
    <robotraj_gym.envs._planar_task.PlanarTask.heuristic_vias>`): start from
    the via points evenly on the straight joint-space line; try shifting all
    of them by one common joint-space offset, in 8 directions and 4 sizes (a
    quarter of the via range up to all of it), smallest first; keep the
    first shift whose polyline start -> vias -> goal keeps the arm at least
    5 cm from every obstacle by the exact link-circle distance, or else the
    shift with the most clearance. It looks only at the straight polyline
    through the points, not at the planned trajectory, which blends past
    the vias (so it can still fail where the blends cut a corner). In the
    ``"residual"`` frame it is the zero action (the rule searched over the
    whole joint range). ``SequentialVia2R-v0`` gets the same rule one via
    point at a time (:func:`sequential_heuristic_action`). The 7-DOF arm
    envs have no such geometry and get the straight action; an env with a
    ``heuristic_action`` method of its own (``LSPBTuning-v0``: half the
    acceleration limit, 10% more than the time that needs) uses it.
    """
    own = getattr(env, "heuristic_action", None)
    if callable(own):  # an env with a rule of its own (LSPBTuning)
        return own()
    if callable(getattr(env, "via_point", None)):  # one via point per step (SequentialVia2R)
        return sequential_heuristic_action(env)
    vias = env.heuristic_vias()
    scenario = env.scenario
    return env.encode(vias, scenario.start, scenario.goal)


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
    scenario, task, now = env.scenario, env.task, env.commanded_q
    centers, radii = scenario.extra["centers"], scenario.extra["radii"]
    if len(radii) == 0:
        return env.straight_action()
    unit = env.frame.via_range * env.frame.half_range
    offsets = [np.zeros(2), *list(task.detour_offsets(env.frame.half_range, env.frame.via_range))]
    blocks = [np.clip(offset / unit, -1.0, 1.0) for offset in offsets]
    polylines = []
    for block in blocks:
        via, final = env.via_point(block)
        polylines.append(np.vstack([now, scenario.goal, scenario.goal] if final else [now, via, scenario.goal]))
    clearance = task.polyline_clearance(np.array(polylines), centers, radii)
    good = np.flatnonzero(clearance >= HEURISTIC_MARGIN)
    best = int(good[0]) if good.size else int(np.argmax(clearance))
    return env.encode(blocks[best])


def cem_action(
    env,
    rng: np.random.Generator,
    *,
    population: int = CEM_POPULATION,
    elites: int = CEM_ELITES,
    iterations: int = CEM_ITERATIONS,
    initial_std: float = CEM_INITIAL_STD,
    smoothing: float = CEM_SMOOTHING,
    start: np.ndarray | None = None,
) -> np.ndarray:
    """The best action the cross-entropy method finds for the env's current state.

    A Gaussian over the action Box, centred on ``start`` (default: the straight action) with
    ``initial_std`` per entry; each round draws ``population`` actions
    (clipped into the Box), judges them all with
    ``env.evaluate_actions`` (no physics, the env unchanged), and moves the
    Gaussian to the mean and spread of the ``elites`` best, keeping
    ``smoothing`` of the old values. Returns the best action judged in any
    round (float32), ``start`` included, so it is never worse than ``start``
    on the judged rewards. The judged rewards are the ideal-tracking ones:
    with physics the executed reward can differ.
    """
    for name, value, low in (("population", population, 2), ("elites", elites, 1), ("iterations", iterations, 1)):
        if int(value) != value or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    if elites > population:
        raise ValueError(f"elites must be at most population ({population}), got {elites}")
    space = env.action_space
    low, high = space.low.astype(float), space.high.astype(float)
    mean = np.asarray(env.straight_action() if start is None else start, dtype=float)
    std = np.full(mean.shape, float(initial_std))
    best, best_reward = mean.copy(), -np.inf
    for iteration in range(int(iterations)):
        actions = np.clip(mean + std * rng.standard_normal((int(population), mean.size)), low, high)
        if iteration == 0:
            actions[0] = mean  # the start is judged too: the search never returns worse
        rewards, _ = env.evaluate_actions(actions)
        order = np.argsort(-rewards, kind="stable")
        if rewards[order[0]] > best_reward:
            best, best_reward = actions[order[0]].copy(), float(rewards[order[0]])
        top = actions[order[: int(elites)]]
        mean = smoothing * mean + (1.0 - smoothing) * top.mean(axis=0)
        std = smoothing * std + (1.0 - smoothing) * top.std(axis=0)
    return best.astype(np.float32)


def oracle_action(
    env,
    rng: np.random.Generator,
    *,
    population: int = ORACLE_POPULATION,
    elites: int = ORACLE_ELITES,
    iterations: int = ORACLE_ITERATIONS,
) -> np.ndarray:
    """The best action of a wide search on the episode's own rewards: an estimate of what is achievable.

    :func:`cem_action` restarted from the straight action and from the
    heuristic's (:func:`heuristic_action`, which is the straight action on
    the 3D arm, where the second restart then starts from the same mean with
    fresh draws), each with ``population`` actions and ``elites`` kept for
    ``iterations`` rounds; the best of the restarts' results by
    ``env.evaluate_actions`` (ties: the first). It sees every candidate's
    reward before choosing, which no policy acting from the observation can,
    so it bounds the learned rows from above (up to the search's own misses).
    """
    starts = [np.asarray(env.straight_action(), dtype=float), np.asarray(heuristic_action(env), dtype=float)]
    found = np.array(
        [
            cem_action(env, rng, population=population, elites=elites, iterations=iterations, start=start)
            for start in starts
        ]
    )
    rewards, _ = env.evaluate_actions(found)
    return found[int(np.argmax(rewards))].astype(np.float32)


def baseline_policy(name: str, *, seed: int = 0):
    """A policy ``(obs, env) -> action`` for a baseline name of :data:`BASELINES` (``env`` the unwrapped env)."""
    if name not in BASELINES:
        raise ValueError(f"baseline must be one of {BASELINES}, got {name!r}")
    if name == "straight":
        return lambda obs, env: env.straight_action()
    if name == "heuristic":
        return lambda obs, env: heuristic_action(env)
    rng = np.random.default_rng(seed)
    if name == "cem":
        return lambda obs, env: cem_action(env, rng)
    if name == "oracle":
        return lambda obs, env: oracle_action(env, rng)

    def random_action(obs, env):
        space = env.action_space
        return rng.uniform(space.low, space.high).astype(space.dtype)

    return random_action
