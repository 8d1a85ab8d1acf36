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
        action = env.straight_action() if not env._scenario.blocked else env._scenario.witness
        action = env.straight_action() if action is None else action
        log = env.step(action)[4]["log"]
        sim = env._world.sim
        samples = setpoints(env.plan(action, env._scenario.start, env._scenario.goal)[0], sim.servo_dt, sim.n_joints)
        name = env_id.split("/")[1]

        def ours(env=env, action=action):
            env.step(action)

        trajectory = env.plan(action, env._scenario.start, env._scenario.goal)[0]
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


def main() -> None:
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


if __name__ == "__main__":
    main()
