"""Classifying ViaPointArm's straight move: capsules (numpy) against the env's PyBullet kinematic run.

For each arm (iiwa, Panda, xArm6) a set of episodes is drawn with
``RoboTraj/ViaPointArm-v0`` (``physics=False``); their start, goal and
obstacles are then classified again, in interleaved rounds (``_timing``):

1. **classify**: the env's own ``_classified(start, goal, obstacles)``
   (obstacles into the simulator, endpoint contacts, the straight LSPB
   planned and run kinematically in PyBullet, every tick checked, the
   outcome read) against :meth:`ArmCapsules.straight_move` of the same
   move and obstacles (plus building the :class:`Obstacles`): the time an
   episode draw spends deciding "blocked or free".
2. **straight-move check only**: ``execute_kinematic`` + ``outcome_from_log``
   of the already planned trajectory, obstacles already in place (the
   PyBullet geometry work alone), against ``straight_move``; medians per
   episode, then the median over the episodes.

3. **reset (episode draw)**: ``env.reset`` as it is, against the env with
   the proposed wiring (:func:`capsule_classified` and :func:`capsule_witness`
   below, bound to the instance: nothing in ``envs/`` is changed), episodes
   per second without physics.

Then how the two decide: the env's rule (every obstacle penetrated or
cleared by 3 cm) on PyBullet's clearances, against the capsule rule
(``upper <= -3 cm``: surely penetrated; ``lower >= 3 cm``: surely clear;
anything else undecided), per obstacle and per episode, and how far the
capsule bracket ``lower <= PyBullet <= upper`` is from PyBullet's clearance.

Run:  python benchmarks/bench_arm_geometry.py [arm ...]  (a few minutes)
"""

from __future__ import annotations

import itertools
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gymnasium as gym
from _timing import Row, calls_for, compare, markdown_table, per_call

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs._common import outcome_from_log
from robotraj_gym.robots.capsules import Obstacles, arm_capsules
from robotraj_gym.sim.kinematic import execute_kinematic

ARMS = ("kuka_iiwa", "panda", "xarm6")
EPISODES = 24
MARGIN = 0.03  # the env's decision margin (m)
TARGET = 10.0  # capsules at least this many times faster than the PyBullet classification
#: What a classification needs (the proposed ViaPointArm wiring): the clearance to 5 mm, and only
#: between -6 cm and 10 cm (the 3 cm decision margin with room to spare; PyBullet's own monitor
#: samples clearances beyond 10 cm coarsely too).
DECISION = {"max_error": 0.005, "band": (-0.06, 0.1)}


def episodes(env, count: int):
    """``(start, goal, obstacles)`` of ``count`` episodes as the env draws them."""
    out = []
    for seed in range(count):
        env.reset(seed=seed)
        s = env.scenario
        out.append((np.array(s.start), np.array(s.goal), list(s.obstacles)))
    return out


def _planned(env, start, goal):
    reference = getattr(env, "reference", None)
    if reference is not None:  # the env's fixed reference settings (newer envs)
        return reference.plan(reference.straight(start, goal), start, goal).trajectory
    planned = env.plan(env.straight_action(), start, goal)
    return planned[0] if isinstance(planned, tuple) else planned.trajectory


def rows_for(name: str, cases):
    env = gym.make("RoboTraj/ViaPointArm-v0", robot=name, physics=False).unwrapped
    model = arm_capsules(env._world.sim.robot)
    scenarios = episodes(env, EPISODES)
    cycle_ours = itertools.cycle(scenarios)
    cycle_peer = itertools.cycle(scenarios)
    cycle_default = itertools.cycle(scenarios)

    def ours():
        start, goal, obstacles = next(cycle_ours)
        return model.straight_move(start, goal, Obstacles.from_shapes(obstacles), **DECISION)

    def ours_default():
        start, goal, obstacles = next(cycle_default)
        return model.straight_move(start, goal, Obstacles.from_shapes(obstacles))

    def peer():
        start, goal, obstacles = next(cycle_peer)
        return env._classified(start, goal, obstacles, force=True)

    rows = [
        compare(f"{name}: classify a straight move", ours, "env._classified (PyBullet)", peer, TARGET),
        compare(f"{name}: same, capsules to 2 mm everywhere", ours_default, "env._classified (PyBullet)", peer, 1.0),
    ]

    # the PyBullet check alone, obstacles in place, trajectory planned
    ours_t, peer_t = [], []
    sim = env._world.sim
    for start, goal, obstacles in scenarios[:8]:
        env._world.set_obstacles(obstacles)
        keys = env._world.obstacle_ids()
        trajectory = _planned(env, start, goal)
        shapes = Obstacles.from_shapes(obstacles)

        def check_ours(start=start, goal=goal, shapes=shapes):
            return model.straight_move(start, goal, shapes, **DECISION)

        def check_peer(trajectory=trajectory, keys=keys):
            log = execute_kinematic(sim, trajectory)
            return outcome_from_log(log, keys, acc_ref=env.acc, grounded_links=env._resting)

        n_ours, n_peer = calls_for(check_ours), calls_for(check_peer)
        o, p = [], []
        for _ in range(7):
            o.append(per_call(check_ours, n_ours))
            p.append(per_call(check_peer, n_peer))
        ours_t.append(statistics.median(o))
        peer_t.append(statistics.median(p))
    rows.append(
        Row(
            f"{name}: straight-move check only",
            statistics.median(ours_t),
            "execute_kinematic + outcome",
            statistics.median(peer_t),
            TARGET,
        )
    )

    # how they decide
    for start, goal, obstacles in scenarios:
        scenario = env._classified(start, goal, obstacles, force=True)
        move = model.straight_move(start, goal, Obstacles.from_shapes(obstacles), **DECISION)
        theirs = np.asarray(scenario.line_clearance, dtype=float)
        cases.append((name, theirs, move, scenario, model))
    env.close()
    return rows


def capsule_decision(move, model) -> tuple[bool, bool, bool]:
    """``(blocked, decided, self_or_floor_doubt)`` by the proposed rule on the capsule bracket."""
    blocked = bool((move.upper <= -MARGIN).any())
    clean = bool(np.all((move.upper <= -MARGIN) | (move.lower >= MARGIN)))
    floor = move.floor_lower[model.moving & (model.floor_at_home > 0.0)]
    doubt = bool((move.self_lower <= 0.0).any() or (floor <= 0.0).any())
    return blocked, clean and (blocked or not doubt), doubt


def decision_table(cases) -> str:
    lines = [
        "| arm | obstacles | PyBullet decided | capsules decided | same decision | capsules undecided where PyBullet decided | "
        "contradictions | PyBullet - lower (median, p95, mm) | upper - PyBullet (median, p95, mm) | samples (median) |",
        "|---|---:|---:|---:|---:|---:|---:|---|---|---:|",
    ]
    episodes_lines = [
        "| arm | episodes | env decided | capsules decided | both, same blocked | contradictions | "
        "self/floor doubt (free moves) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name in ARMS:
        mine = [(t, m, sc, model) for n, t, m, sc, model in cases if n == name]
        if not mine:
            continue
        theirs = np.concatenate([t for t, _, _, _ in mine])
        lower = np.concatenate([m.lower for _, m, _, _ in mine])
        upper = np.concatenate([m.upper for _, m, _, _ in mine])
        pb = np.where(theirs <= -MARGIN, -1, np.where(theirs >= MARGIN, 1, 0))
        caps = np.where(upper <= -MARGIN, -1, np.where(lower >= MARGIN, 1, 0))
        decided = pb != 0
        both = decided & (caps != 0)
        capped = theirs < 2.0  # the env caps far clearances at 2 m
        below = (theirs - lower)[capped] * 1e3
        above = (upper - theirs)[capped & np.isfinite(upper)] * 1e3  # upper is +inf above the band
        lines.append(
            f"| {name} | {theirs.size} | {decided.sum()} | {(caps != 0).sum()} | {(both & (pb == caps)).sum()} | "
            f"{(decided & (caps == 0)).sum()} | {(both & (pb != caps)).sum()} | "
            f"{np.median(below):.1f}, {np.percentile(below, 95):.1f} | {np.median(above):.1f}, {np.percentile(above, 95):.1f} | "
            f"{statistics.median(m.n_samples for _, m, _, _ in mine):.0f} |"
        )
        env_decided = caps_decided = same = contra = doubts = 0
        for _, move, scenario, model in mine:
            blocked, dec, doubt = capsule_decision(move, model)
            e_dec = bool(scenario.extra.get("decided"))
            env_decided += e_dec
            caps_decided += dec
            same += e_dec and dec and blocked == bool(scenario.blocked)
            contra += e_dec and dec and blocked != bool(scenario.blocked)
            doubts += doubt and not blocked
        episodes_lines.append(
            f"| {name} | {len(mine)} | {env_decided} | {caps_decided} | {same} | {contra} | {doubts} |"
        )
    return "\n".join(lines) + "\n\n" + "\n".join(episodes_lines)


# ------------------------------------------------------------ the proposed wiring
def capsule_classified(self, start, goal, obstacles, force: bool = False):
    """``ViaPointArmEnv._classified`` as proposed: the straight move judged by the capsules.

    The simulator is not touched for obstacles (no ``set_obstacles`` per
    draw: ``reset`` sets the chosen episode's once); endpoint
    contacts with obstacles come from the capsules, self and floor contacts
    at the endpoints from PyBullet as before (obstacle contacts ignored: the
    simulator still holds the previous episode's).
    """
    from robotraj_gym.envs._common import CLEARANCE_CAP
    from robotraj_gym.envs._via_task import Scenario
    from robotraj_gym.sim.kinematic import pose_contacts

    model = self._capsules
    shapes = Obstacles.from_shapes(obstacles)
    if not force:
        sim = self._world.sim
        touching = any(
            kind == "self" or (kind == "ground" and link not in self._resting)
            for q in (start, goal)
            for kind, link in pose_contacts(sim, q)
        )
        if touching or (len(shapes) and model.touches(np.stack([start, goal]), shapes).any()):
            return None
    target = self._tool(goal)
    end = self._goal_configuration(start, goal) if self.goal_kind == "position" else goal
    scenario = Scenario(start=start, goal=end, obstacles=obstacles, blocked=None, extra={"target": target})
    self._scenario = scenario
    trajectory = _planned(self, start, end)
    if trajectory is None:
        scenario.line_clearance, scenario.blocked, scenario.extra["decided"] = np.zeros(len(shapes)), False, False
        return scenario
    move = model.straight_move(start, end, shapes, **DECISION)
    scenario.line_clearance = np.minimum(move.clearance, CLEARANCE_CAP)
    # where on the move (a fraction of the trajectory's time) each minimum is
    t = np.linspace(0.0, trajectory.duration, 64)
    along = (trajectory.position(t) - start) @ (end - start) / max(float((end - start) @ (end - start)), 1e-12)
    scenario.line_fraction = np.interp(move.s_min, np.maximum.accumulate(along), t) / max(trajectory.duration, 1e-9)
    surely_in, surely_out = move.upper <= -MARGIN, move.lower >= MARGIN
    scenario.blocked = bool(surely_in.any() or ((move.clearance + move.upper) / 2.0 < 0.0).any())
    scenario.extra["decided"] = bool(np.all(surely_in | surely_out)) and (
        scenario.blocked or _nothing_else(move, model)
    )
    return scenario


def _nothing_else(move, model) -> bool:
    """No self-contact and no floor contact possible on the move (capsules that rest on the floor at home aside)."""
    floor = move.floor_lower[model.moving & (model.floor_at_home > 0.0)]
    return bool((move.self_lower > 0.0).all() and (floor > 0.0).all())


def capsule_witness(self, rng, scenario):
    """``ViaPointArmEnv._witness`` as proposed: each candidate detour checked by the capsules (20 ms samples)."""
    from robotraj_gym.envs import via_point_arm

    model = self._capsules
    shapes = Obstacles.from_shapes(scenario.obstacles)
    directions = rng.normal(size=(via_point_arm._WITNESS_TRIES, self.robot.n_joints))
    base = self.actions.straight_vias(scenario.start, scenario.goal)
    for direction in directions:
        offset = 0.5 * self.frame.via_range * self.frame.half_range * direction / np.linalg.norm(direction)
        action = self.encode(base + offset, scenario.start, scenario.goal)
        trajectory = self.plan(action, scenario.start, scenario.goal).trajectory
        if trajectory is None:
            continue
        t = np.linspace(0.0, trajectory.duration, max(2, int(np.ceil(trajectory.duration / 0.02)) + 1))
        path = model.path_clearance(trajectory.position(t), shapes)
        if (path.lower > 0.0).all() and _nothing_else(path, model):
            return action
    return None


def capsule_env(name: str):
    """The env with the proposed wiring: capsule ``_classified`` and ``_witness``.

    ``reset`` sets the chosen episode's obstacles in the simulator itself, once.
    """
    env = gym.make("RoboTraj/ViaPointArm-v0", robot=name, physics=False).unwrapped
    env._capsules = arm_capsules(env._world.sim.robot)
    env._classified = capsule_classified.__get__(env)
    env._witness = capsule_witness.__get__(env)
    return env


def reset_rows(name: str) -> list[Row]:
    """Episode draws (``reset``) per second: the env as it is, and with the proposed wiring."""
    base = gym.make("RoboTraj/ViaPointArm-v0", robot=name, physics=False).unwrapped
    patched = capsule_env(name)
    seeds_ours, seeds_peer = itertools.count(), itertools.count()
    row = compare(
        f"{name}: reset (episode draw)",
        lambda: patched.reset(seed=next(seeds_ours)),
        "reset as it is",
        lambda: base.reset(seed=next(seeds_peer)),
        TARGET,
        rounds=7,
    )
    base.close()
    patched.close()
    return [row]


def main() -> None:
    names = [a for a in sys.argv[1:] if a in ARMS] or list(ARMS)
    rows, cases = [], []
    for name in names:
        rows += rows_for(name, cases)
    for name in names:
        rows += reset_rows(name)
    print(markdown_table(rows))
    print()
    for row in rows:
        if "reset" in row.case:
            print(f"{row.case}: {1 / row.ours:.1f} episodes/s with the capsules, {1 / row.peer:.1f} as it is")
    print()
    print(decision_table(cases))


if __name__ == "__main__":
    main()
