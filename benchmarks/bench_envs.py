"""Environment speed: simulated seconds per wall second against a bare PyBullet loop, and kinematic steps per second.

Run: ``python benchmarks/bench_envs.py`` (about a minute). Prints markdown tables.

1. **Physics** (``physics=True``): one ``env.step`` of ``ViaPoint2R-v0`` and
   ``ViaPointArm-v0`` (plan, 5 ms servo loop with contact and clearance
   monitoring, outcome, reward) against the bare loop on the *same*
   simulator client, bodies, obstacles and setpoints (set the motors, five
   1 ms physics steps, read the joints: nothing else). Both run the same
   simulated time, so the ratio of their wall times is the env's share of
   the bare loop's speed (target: at least 0.9). A second bare loop also
   reads the contacts every tick, the least an env must do to see
   collisions. The env against :meth:`Simulator.execute` of the same
   trajectory shows what the env adds (planning, outcome, observation) to
   what the simulator costs (its contact and clearance monitor).
   ``PandaReachJoints-v3`` of panda-gym is measured beside them
   when it installs and runs here.
2. **Kinematic** (``physics=False``): env steps per second, and episodes
   (reset + step) per second.
3. **ViaPointArm episodes** for each arm (iiwa, Panda, xArm6), with and
   without physics: the median ``reset`` (the episode draw, its
   classification and witness search) in ms, and episodes per second
   (reset + one step with a random action), beside panda-gym's
   ``PandaReach-v3`` steps per second measured in the same run (its
   episodes are 50 steps of 40 ms of physics each: not the same task, the
   nearest Gymnasium arm env). ``python benchmarks/bench_envs.py arm``
   runs this part alone.
4. **Many actions per context**: ``evaluate_actions`` of K = 64 random
   actions against 64 ``step`` calls, each from the same saved state
   (``restore_state``), with ``physics=False``, for ``ViaPoint2R-v0`` and
   ``ViaPointArm-v0`` (iiwa); actions per second of both.
   ``python benchmarks/bench_envs.py evaluate`` runs this part alone.

Timings are interleaved medians (``_timing``): a burst of load on this
shared machine hits both sides of a comparison.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pybullet

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gymnasium as gym
from _timing import compare, markdown_table

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.sim import setpoints


def _bare_loop(sim, samples, *, read_contacts: bool):
    """The servo loop without the simulator: motors, physics substeps, joint read (and contacts)."""
    cid, body, joints = sim.client._client, sim.body, sim.arm.joints
    forces = sim.arm.effort
    n = len(joints)
    kp, kd = [sim.gains["position_gain"]] * n, [sim.gains["velocity_gain"]] * n
    q, qd = samples.q.tolist(), samples.qd.tolist()
    substeps = range(sim.physics_substeps)
    set_motors, step, read, contacts = (
        pybullet.setJointMotorControlArray,
        pybullet.stepSimulation,
        pybullet.getJointStates,
        pybullet.getContactPoints,
    )
    mode = pybullet.POSITION_CONTROL

    def run():
        sim.reset(samples.q[0])
        for k in range(1, len(q)):
            set_motors(body, joints, mode, q[k], qd[k], forces, kp, kd, cid)
            for _ in substeps:
                step(cid)
            read(body, joints, cid)
            if read_contacts:
                contacts(body, -1, -2, -2, cid)

    return run


def physics_rows():
    rows, rates = [], []
    for env_id, kwargs in (("RoboTraj/ViaPoint2R-v0", {}), ("RoboTraj/ViaPointArm-v0", {})):
        env = gym.make(env_id, return_log=True, **kwargs).unwrapped
        env.reset(seed=3)
        scenario = env.scenario
        action = env.straight_action() if not scenario.blocked else scenario.witness
        action = env.straight_action() if action is None else action
        log = env.step(action)[4]["log"]
        sim = env.world.sim
        samples = setpoints(env.plan(action, scenario.start, scenario.goal)[0], sim.servo_dt, sim.n_joints)
        name = env_id.split("/")[1]

        def ours(env=env, action=action):
            env.step(action)

        trajectory = env.plan(action, scenario.start, scenario.goal)[0]
        peers = (
            ("Simulator.execute", lambda sim=sim, trajectory=trajectory: sim.execute(trajectory)),
            ("bare loop", _bare_loop(sim, samples, read_contacts=False)),
            ("bare loop + contacts", _bare_loop(sim, samples, read_contacts=True)),
        )
        for label, peer in peers:
            row = compare(f"{name} step ({log.duration:.2f} s simulated)", ours, label, peer, 0.9)
            rows.append(row)
            rates.append((row.case, label, log.duration / row.ours, log.duration / row.peer))
        env.close()
    return rows, rates


def panda_gym_rate():
    """Simulated s per wall s of panda-gym's PandaReachJoints-v3, or the reason it cannot be measured."""
    try:
        import panda_gym

        env = gym.make("PandaReachJoints-v3")
        env.reset(seed=0)
        dt = float(env.unwrapped.sim.dt)
        action = env.action_space.sample()
        rounds = []
        for _ in range(7):
            start = time.perf_counter()
            for _ in range(50):
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            rounds.append(50 * dt / (time.perf_counter() - start))
        env.close()
        return statistics.median(rounds), f"panda-gym {panda_gym.__version__}, dt {dt:g} s per step"
    except Exception as exc:
        return None, f"not measured: {type(exc).__name__}: {str(exc)[:120]}"


def kinematic_rows():
    lines = ["| env (physics=False) | steps/s | episodes/s (reset + step) |", "|---|---:|---:|"]
    for env_id, kwargs in (
        ("RoboTraj/ViaPoint2R-v0", {}),
        ("RoboTraj/SequentialVia2R-v0", {}),
        ("RoboTraj/ViaPointArm-v0", {}),
        ("RoboTraj/LSPBTuning-v0", {}),
    ):
        env = gym.make(env_id, physics=False, **kwargs).unwrapped
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape, dtype=np.float32)
        step_rates, episode_rates = [], []
        for r in range(5):
            env.reset(seed=r)
            n, spent = 0, 0.0
            while spent < 0.3:  # only the steps on the clock; episodes that end are reset off it
                start = time.perf_counter()
                _, _, terminated, truncated, _ = env.step(action)
                spent += time.perf_counter() - start
                n += 1
                if terminated or truncated:
                    env.reset(seed=r)
            step_rates.append(n / spent)
            n, start = 0, time.perf_counter()
            while time.perf_counter() - start < 0.3:
                env.reset(seed=r * 1000 + n)
                env.step(action)
                n += 1
            episode_rates.append(n / (time.perf_counter() - start))
        lines.append(f"| {env_id} | {statistics.median(step_rates):,.0f} | {statistics.median(episode_rates):,.0f} |")
        env.close()
    return "\n".join(lines)


ARM_ROBOTS = ("kuka_iiwa", "panda", "xarm6")


def arm_rows(seconds: float = 4.0) -> str:
    """ViaPointArm reset median (ms) and episodes/s (random actions) per arm, physics on and off."""
    lines = [
        "| ViaPointArm-v0 | physics | reset median (ms) | episodes/s (reset + random step) |",
        "|---|---|---:|---:|",
    ]
    for robot in ARM_ROBOTS:
        for physics in (False, True):
            env = gym.make("RoboTraj/ViaPointArm-v0", robot=robot, physics=physics).unwrapped
            env.action_space.seed(0)
            env.reset(seed=10_000)
            resets, n, start = [], 0, time.perf_counter()
            while time.perf_counter() - start < seconds:
                t0 = time.perf_counter()
                env.reset(seed=n)
                resets.append(time.perf_counter() - t0)
                env.step(env.action_space.sample())
                n += 1
            rate = n / (time.perf_counter() - start)
            lines.append(f"| {robot} | {physics} | {1e3 * statistics.median(resets):.1f} | {rate:.1f} |")
            env.close()
    return "\n".join(lines)


def panda_reach_rate(seconds: float = 3.0) -> str:
    """panda-gym's PandaReach-v3 steps per second (random actions), or why it could not run."""
    try:
        import panda_gym

        env = gym.make("PandaReach-v3")
        env.reset(seed=0)
        env.action_space.seed(0)
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            n += 1
            if terminated or truncated:
                env.reset()
        rate = n / (time.perf_counter() - start)
        env.close()
        return f"| PandaReach-v3 (panda-gym {panda_gym.__version__}) | {rate:,.0f} steps/s |"
    except Exception as exc:
        return f"| PandaReach-v3 | not measured: {type(exc).__name__}: {str(exc)[:120]} |"


def evaluate_rows(k: int = 64) -> list:
    """``evaluate_actions`` of K random actions against K separate steps from a saved state (physics=False)."""
    rows = []
    for env_id, kwargs in (("RoboTraj/ViaPoint2R-v0", {}), ("RoboTraj/ViaPointArm-v0", {"robot": "kuka_iiwa"})):
        env = gym.make(env_id, physics=False, **kwargs).unwrapped
        env.reset(seed=1)
        rng = np.random.default_rng(0)
        actions = rng.uniform(-1.0, 1.0, size=(k, env.action_space.shape[0])).astype(np.float32)
        state = env.save_state()

        def batched(env=env, actions=actions):
            env.evaluate_actions(actions)

        def one_by_one(env=env, actions=actions, state=state):
            for action in actions:
                env.restore_state(state)
                env.step(action)

        name = env_id.split("/")[1]
        rows.append(
            compare(f"{name}: {k} actions judged", batched, f"{k} steps from a saved state", one_by_one, 1.0, 5)
        )
        env.close()
    return rows


def main() -> None:
    if sys.argv[1:] == ["evaluate"]:
        rows = evaluate_rows()
        print(markdown_table(rows))
        for row in rows:
            print(f"| {row.case} | {64 / row.ours:,.0f} actions/s | {64 / row.peer:,.0f} actions/s |")
        return
    if sys.argv[1:] == ["arm"]:
        print(arm_rows())
        print()
        print("| peer | speed |\n|---|---:|")
        print(panda_reach_rate())
        return
    rows, rates = physics_rows()
    print(
        "Physics: env step against the bare PyBullet loop (same client, bodies and setpoints; ratio = env speed / loop speed)\n"
    )
    print(markdown_table(rows))
    print("\n| case | reference | env (sim s / wall s) | reference (sim s / wall s) |\n|---|---|---:|---:|")
    for case, label, ours, peer in rates:
        print(f"| {case} | {label} | {ours:,.0f} | {peer:,.0f} |")
    rate, note = panda_gym_rate()
    print(f"| PandaReachJoints-v3 | {note} | {'-' if rate is None else f'{rate:,.0f}'} | |")
    print("\nKinematic mode (ideal tracking):\n")
    print(kinematic_rows())
    print("\nMany actions per context (physics=False, K = 64 random actions):\n")
    evaluated = evaluate_rows()
    print(markdown_table(evaluated))
    for row in evaluated:
        print(f"| {row.case} | {64 / row.ours:,.0f} actions/s | {64 / row.peer:,.0f} actions/s |")
    print("\nViaPointArm episodes:\n")
    print(arm_rows())
    print()
    print("| peer | speed |\n|---|---:|")
    print(panda_reach_rate())


if __name__ == "__main__":
    main()
