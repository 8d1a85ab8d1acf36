"""The Gymnasium environments: API checkers, geometry of the 2R task, rewards and info."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs import ENV_IDS
from robotraj_gym.envs._planar import link_clearance
from robotraj_gym.sim import ExecutionLog

# Every id with the option combinations the issue lists.
CASES = [
    ("RoboTraj/ViaPoint2R-v0", {}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "collision_check": "pybullet"}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "planner": "cubic_via", "via_frame": "absolute"}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "planner": "quintic_via", "n_vias": 1, "duration_action": True}),
    ("RoboTraj/ViaPoint2R-v0", {"physics": False, "planner": "scurve", "duration_action": True}),
    ("RoboTraj/SequentialVia2R-v0", {}),
    ("RoboTraj/SequentialVia2R-v0", {"physics": False, "planner": "quintic_via", "duration_action": True}),
    ("RoboTraj/ViaPointArm-v0", {"physics": False}),
    ("RoboTraj/ViaPointArm-v0", {}),
    ("RoboTraj/ViaPointArm-v0", {"physics": False, "robot": "panda", "goal": "position"}),
    ("RoboTraj/ViaPointArm-v0", {"physics": False, "robot": "xarm6"}),
    ("RoboTraj/LSPBTuning-v0", {}),
    ("RoboTraj/LSPBTuning-v0", {"physics": False, "n_vias": 1}),
    ("RoboTraj/LSPBTuning-v0", {"physics": False, "robot": "kuka_iiwa"}),
]


def _ids(case):
    env_id, kwargs = case
    return env_id.split("/")[1] + "".join(f"-{k}={v}" for k, v in kwargs.items())


@pytest.mark.parametrize("case", CASES, ids=[_ids(c) for c in CASES])
def test_checkers_pass(case):
    env_id, kwargs = case
    env = gym.make(env_id, **kwargs)
    with warnings.catch_warnings():
        # only the headless fallback of render_mode="human" may warn
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message="render_mode='human' without a window")
        check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()
    env.close()


def test_every_id_is_registered_and_makes_by_module_prefix():
    for env_id in ENV_IDS:
        assert env_id in gym.registry
    env = gym.make("robotraj_gym:RoboTraj/ViaPoint2R-v0", physics=False)
    assert env.reset(seed=0)[0] in env.observation_space
    env.close()


def test_action_boxes_are_symmetric_unit_boxes():
    for env_id, kwargs in CASES[:2] + CASES[5:6] + CASES[7:8] + CASES[11:12]:
        env = gym.make(env_id, **kwargs)
        space = env.action_space
        assert space.dtype == np.float32 and np.all(space.low == -1) and np.all(space.high == 1)
        assert np.isfinite(env.observation_space.low).all() and np.isfinite(env.observation_space.high).all()
        env.close()


# -------------------------------------------------------------- 2R geometry
def _capsule_clearance(q, centers, radii, half_width=0.02):
    """An independent check: link centre lines as segments, distance minus half the link width.

    It differs from the box links by at most the half width (2 cm) near
    the link ends, less than the generator's 3 cm decision margin.
    """
    q = np.atleast_2d(q)
    elbow = np.column_stack([np.cos(q[:, 0]), np.sin(q[:, 0])])
    tool = elbow + np.column_stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1])])
    best = np.full(len(radii), np.inf)
    for a, b in ((np.zeros_like(elbow), elbow), (elbow, tool)):
        for m, (c, r) in enumerate(zip(centers, radii, strict=True)):
            ab = b - a
            s = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            d = np.linalg.norm(a + s[:, None] * ab - c, axis=1) - half_width - r
            best[m] = min(best[m], d.min())
    return best


def _segment(start, goal, n=2000):
    return start + np.linspace(0, 1, n)[:, None] * (goal - start)


@pytest.mark.parametrize(
    "kwargs",
    [{"physics": False}, {"physics": False, "collision_check": "pybullet"}, {"physics": False, "planner": "cubic_via"}],
)
def test_straight_action_collides_exactly_when_geometry_says(kwargs):
    env = gym.make("RoboTraj/ViaPoint2R-v0", **kwargs).unwrapped
    seeds = range(120 if kwargs.get("collision_check") != "pybullet" else 40)
    undecided = 0
    for seed in seeds:
        _, info = env.reset(seed=seed)
        s = env.scenario
        geometry = _capsule_clearance(_segment(s.start, s.goal), s.extra["centers"], s.extra["radii"])
        _, _, _, _, step = env.step(env.straight_action())
        assert step["collision"] == info["blocked"] == s.blocked
        if np.abs(geometry).min() <= 0.021:
            undecided += 1  # within the capsule model's own uncertainty: no verdict from it
            continue
        assert step["collision"] == bool((geometry < 0).any()), seed
    assert undecided <= len(seeds) // 10
    env.close()


def test_straight_action_collides_with_physics_too():
    env = gym.make("RoboTraj/ViaPoint2R-v0").unwrapped
    for seed in range(12):
        _, info = env.reset(seed=seed)
        _, _, _, _, step = env.step(env.straight_action())
        assert step["collision"] == info["blocked"]
    env.close()


def test_collision_share_is_the_blocked_fraction():
    for share, lo, hi in ((0.5, 0.38, 0.62), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)):
        env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, collision_share=share).unwrapped
        blocked = [env.reset(seed=seed)[1]["blocked"] for seed in range(1000, 1000 + 160)]
        assert lo <= np.mean(blocked) <= hi, (share, np.mean(blocked))
        env.close()


def test_analytic_clearance_matches_pybullet():
    analytic = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    bullet = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, collision_check="pybullet").unwrapped
    for seed in range(15):
        for env in (analytic, bullet):
            env.reset(seed=seed)
        action = analytic.np_random.uniform(-0.6, 0.6, 4).astype(np.float32)
        a, b = analytic.step(action)[4], bullet.step(action)[4]
        assert a["collision"] == b["collision"]
        np.testing.assert_array_equal(a["clearances"] < 0, b["clearances"] < 0)
        # distances agree where the monitor is exact (within 10 cm); farther away it samples, so it
        # can only report more; penetration depths are each model's own
        near = (a["clearances"] >= 0) & (a["clearances"] < 0.1)
        np.testing.assert_allclose(a["clearances"][near], b["clearances"][near], atol=1e-3)
        far = (a["clearances"] >= 0.1) & (a["clearances"] < 2.0)
        assert np.all(b["clearances"][far] >= a["clearances"][far] - 1e-3)
        assert np.all(b["clearances"][far] <= a["clearances"][far] + 0.05)
    analytic.close()
    bullet.close()


def test_physics_env_clearance_from_geometry_matches_the_simulators_queries():
    # with physics the 2R env skips PyBullet's distance queries and measures the clearance on the
    # measured joints exactly; the simulator's own (queried) clearance of the same run must agree
    env = gym.make("RoboTraj/ViaPoint2R-v0", return_log=True).unwrapped
    compared = 0
    for seed in range(8):
        env.reset(seed=seed)
        action = env.scenario.witness if env.scenario.witness is not None else env.straight_action()
        info = env.step(action)[4]
        queried = env.world.sim.execute(env.plan(action, env.scenario.start, env.scenario.goal)[0])
        assert info["log"].contacts == queried.contacts
        for slot, body in enumerate(env.world.obstacle_ids()):
            if 0 <= info["clearances"][slot] < 0.1:  # where the simulator's queries are exact
                assert info["clearances"][slot] == pytest.approx(queried.clearance[body], abs=1e-3)
                compared += 1
            elif info["clearances"][slot] < 2.0:  # farther, the simulator samples: never below the exact value
                assert queried.clearance[body] >= info["clearances"][slot] - 1e-3
    assert compared >= 4
    env.close()


def test_link_clearance_is_the_box_distance():
    # link 1 along x: a circle above its middle, one beyond its end, one on it
    q = np.array([[0.0, 0.0]])
    centers = np.array([[0.5, 0.5], [2.3, 0.0], [0.5, 0.0]])
    d = link_clearance(q, centers, np.array([0.1, 0.1, 0.1]), 1.0, 1.0)[0]
    np.testing.assert_allclose(d[0, 0], 0.5 - 0.02 - 0.1)
    np.testing.assert_allclose(d[1, 1], 0.3 - 0.1)
    np.testing.assert_allclose(d[2, 0], -0.02 - 0.1)  # centre inside the box: minus (depth + radius)


def test_the_way_out_points_where_the_clearance_grows():
    # observation slots 6-8: unit gradient of the straight segment's worst clearance, and the step that clears it
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    task = env.task
    checked = 0
    for seed in range(20):
        obs, _info = env.reset(seed=seed, options={"blocked": True})
        s = env.scenario
        slots = obs[10:].reshape(env.max_obstacles, 9)
        segment = task.segment(s.start, s.goal)
        for i, (centre, radius) in enumerate(zip(s.extra["centers"], s.extra["radii"], strict=True)):
            direction, step = slots[i, 6:8].astype(float), float(slots[i, 8])
            assert np.linalg.norm(direction) == pytest.approx(1.0, abs=1e-5)
            per_pose = [task.clearances(q[None], centre[None], radius[None])[0] for q in segment]
            closest = segment[int(np.argmin(per_pose))]
            before = task.clearances(closest[None], centre[None], radius[None])[0]
            after = task.clearances((closest + 1e-3 * direction)[None], centre[None], radius[None])[0]
            sideways = task.clearances(
                (closest + 1e-3 * np.array([-direction[1], direction[0]]))[None], centre[None], radius[None]
            )[0]
            assert after > before and after - before >= sideways - before - 1e-9  # uphill, and steepest
            if before < 0:  # a penetration: the linearised step along the way out clears most of it
                assert step > 0
                moved = task.clearances((closest + step * direction)[None], centre[None], radius[None])[0]
                assert moved > before / 2
                checked += 1
    assert checked >= 15
    env.close()


def test_every_generated_2r_episode_has_a_witness_that_succeeds():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    for seed in range(60):
        env.reset(seed=seed)
        assert env.scenario.witness is not None
        assert env.step(env.scenario.witness)[4]["success"], seed
    env.close()


# ------------------------------------------------------------ steps, info
def test_info_and_reward_terms_of_a_step():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, return_log=True).unwrapped
    env.reset(seed=5)
    _obs, reward, terminated, truncated, info = env.step(env.scenario.witness)
    for key in (
        "success",
        "collision",
        "min_clearance",
        "duration",
        "tracking_rms",
        "via_error",
        "infeasible",
        "invalid_action",
    ):
        assert key in info
    assert terminated is True and truncated is False
    assert isinstance(info["log"], ExecutionLog)
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    assert info["success"] and info["reward_terms"]["success"] == 1.0
    assert info["duration"] == pytest.approx(info["log"].duration)
    env.close()


def test_the_shortest_duration_of_a_zigzag_is_feasible():
    # before issue K the entry -1 asked for half the nominal timing, which LSPB could not hold for this
    # zig-zag; now it asks for the path's minimum time, which it can (a planner's refusal would still end
    # the episode with its message: LSPBTuning's too-small accelerations show that path)
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, duration_action=True).unwrapped
    action = np.array([0.9, -0.9, -0.9, 0.9, -1.0], dtype=np.float32)  # zig-zag, the shortest duration
    for seed in range(40):
        env.reset(seed=seed)
        _, reward, terminated, _, info = env.step(action)
        assert terminated and not info["infeasible"] and info["message"] == "", (seed, info["message"])
        assert info["duration"] == pytest.approx(info["minimum_duration"], abs=0.006)
        assert info["reward_terms"]["infeasible"] == 0.0 and np.isfinite(reward)
    env.close()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_flagged_and_penalised(bad):
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    env.reset(seed=1)
    obs, reward, terminated, _, info = env.step(np.array([0.0, bad, 0.0, 0.0]))
    assert info["invalid_action"] and terminated and reward == -2.0
    assert obs in env.observation_space
    env.close()


def test_out_of_range_action_is_clipped_executed_and_penalised():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    env.reset(seed=1)
    _, _, _, _, inside = env.step(np.array([0.0, 1.0, 0.0, 0.0], dtype=np.float32))
    env.reset(seed=1)
    _, _reward, _, _, outside = env.step(np.array([0.0, 7.0, 0.0, 0.0]))
    assert outside["invalid_action"] and "clipped" in outside["invalid_reason"]
    np.testing.assert_array_equal(outside["vias"], inside["vias"])
    assert outside["reward_terms"]["invalid"] == -2.0
    env.close()


def test_reset_options_fix_the_episode():
    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False).unwrapped
    options = {"start": [0.1, 0.5], "goal": [1.5, -0.5], "obstacles": [[1.2, 1.2, 0.15]]}
    obs, info = env.reset(seed=3, options=options)
    np.testing.assert_allclose(obs[:2], options["start"], atol=1e-6)
    np.testing.assert_allclose(obs[4:6], options["goal"], atol=1e-6)
    np.testing.assert_allclose(obs[10:14], [1.2, 1.2, 0.15, 1.0], atol=1e-6)
    obs, info = env.reset(seed=3, options={"blocked": True})
    assert info["blocked"] is True
    env.close()


def test_sequential_env_reaches_the_goal_by_walking_straight_when_free():
    env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False).unwrapped
    _obs, _info = env.reset(seed=0, options={"blocked": False})
    steps = 0
    while True:
        _obs, _reward, terminated, truncated, step = env.step(np.zeros(2, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert step["success"] and step["reached_goal"] and steps >= 2
    env.close()


def test_sequential_segments_join_with_continuous_velocity():
    env = gym.make("RoboTraj/SequentialVia2R-v0", physics=False, return_log=True).unwrapped
    env.reset(seed=2, options={"blocked": False})
    first = env.step(np.array([0.3, -0.2], dtype=np.float32))[4]["log"]
    second = env.step(np.array([0.0, 0.0], dtype=np.float32))[4]["log"]
    np.testing.assert_allclose(first.q_des[-1], second.q_des[0], atol=1e-9)
    np.testing.assert_allclose(first.qd_des[-1], second.qd_des[0], atol=1e-9)
    env.close()


def test_sequential_truncates_after_max_segments():
    env = gym.make(
        "RoboTraj/SequentialVia2R-v0", physics=False, max_segments=2, max_step=0.05, snap_radius=0.01
    ).unwrapped
    env.reset(seed=4, options={"blocked": False})
    assert env.step(np.zeros(2, dtype=np.float32))[3] is False
    _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
    assert truncated and not terminated
    env.close()


def test_arm_position_goal_succeeds_at_the_target():
    env = gym.make("RoboTraj/ViaPointArm-v0", physics=False, goal="position").unwrapped
    env.reset(seed=0, options={"blocked": False})
    info = env.step(env.straight_action())[4]
    assert info["success"] and info["final_error"] <= 0.02
    env.close()


def test_lspb_tuning_trades_duration_against_saturation():
    env = gym.make("RoboTraj/LSPBTuning-v0", physics=False).unwrapped
    env.reset(seed=0)
    fast = env.step(np.array([1.0, 1.0, -1.0], dtype=np.float32))[4]
    env.reset(seed=0)
    gentle = env.step(np.array([-0.5, -0.5, 0.0], dtype=np.float32))[4]
    assert fast["duration"] < gentle["duration"]
    assert fast["peak_torque_ratio"] > gentle["peak_torque_ratio"]
    env.reset(seed=0)
    too_slow = env.step(np.array([-1.0, -1.0, -1.0], dtype=np.float32))[4]  # 10 % of the limit in the minimum time
    assert too_slow["infeasible"] and too_slow["message"]
    env.close()


def test_rgb_array_frames():
    for env_id, kwargs in (CASES[1], CASES[7], CASES[11]):
        env = gym.make(env_id, render_mode="rgb_array", **kwargs)
        env.reset(seed=0)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.shape == (240, 320, 3) and frame.std() > 5
        assert env.metadata["render_fps"] > 0
        env.close()


@pytest.mark.parametrize("duration_action", [False, True])
def test_scurve_planner_stops_on_the_via_points_with_bounded_jerk(duration_action):
    """planner="scurve": rest-to-rest S-curves through the via points, jerk within acc / SCURVE_JERK_TIME."""
    from robotraj_gym.envs._common import SCURVE_JERK_TIME

    env = gym.make("RoboTraj/ViaPoint2R-v0", physics=False, planner="scurve", duration_action=duration_action).unwrapped
    env.reset(seed=4)
    action = np.full(env.action_space.shape, 0.3)
    planned = env.actions.plan(action, env.scenario.start, env.scenario.goal)
    tr = planned.trajectory
    assert tr is not None, planned.message
    np.testing.assert_allclose(tr.position(tr.via_times[1:-1]), planned.vias, atol=1e-12)
    np.testing.assert_allclose(tr.velocity(tr.via_times), 0.0, atol=1e-12)
    t = np.linspace(0.0, tr.duration, 2001)
    jerk_limit = np.asarray(env.actions.acc) / SCURVE_JERK_TIME
    assert np.all(np.abs(tr.jerk(t)) <= jerk_limit * (1 + 1e-9))
    _, _, _, _, info = env.step(action)
    assert info["via_error"] == 0.0 and info["duration"] == pytest.approx(tr.duration, abs=0.005)
