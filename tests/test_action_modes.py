"""The via-point envs' action frames and reward options (issue L item 1).

Frames: ``line`` (zero = straight), ``absolute``, ``residual`` (zero = the
heuristic's plan) and ``two_mode`` (a discrete side, a continuous size);
reward options: the dense clearance-margin term and the duration relative to
the straight move.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robotraj_gym.envs  # noqa: F401 - registers the ids
from robotraj_gym.envs._common import CLEARANCE_MARGIN, clearance_shortfall
from robotraj_gym.envs._via_actions import MissingAnchorError, ViaActions, ViaFrame
from robotraj_gym.rl.baselines import heuristic_action

LIMITS = np.array([[-np.pi, np.pi], [-2.6, 2.6]])


def planar(**kwargs):
    return gym.make("RoboTraj/ViaPoint2R-v0", physics=False, **kwargs).unwrapped


def actions_of(frame: str, via_range: float = 0.5, n_vias: int = 2, anchor=None) -> ViaActions:
    lower, upper = LIMITS.T
    v = np.full(2, 3.0)
    return ViaActions(ViaFrame(frame, lower, upper, via_range), n_vias, "lspb_via", 0.5 * v, v, np.full(2, 4.0)).bind(
        anchor
    )


joint_pairs = st.tuples(st.floats(-2.0, 2.0), st.floats(-1.5, 1.5))


@settings(max_examples=150, deadline=None)
@given(
    frame=st.sampled_from(["line", "absolute", "residual", "two_mode"]),
    start=joint_pairs,
    goal=joint_pairs,
    raw=st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
    anchor_shift=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
)
def test_every_frame_decodes_and_round_trips(frame, start, goal, raw, anchor_shift):
    """decode(encode(vias)) gives the same via points for any vias a frame can reach (and the same action back).

    Values are kept where no via point is clipped by the joint limits, the
    one place where two actions mean the same vias.
    """
    start, goal = np.array(start), np.array(goal)
    straight = start + np.arange(1, 3)[:, None] / 3 * (goal - start)
    actions = actions_of(frame, anchor=straight + np.array(anchor_shift))
    action = np.array(raw[: actions.size], dtype=float)
    vias, _ = actions.decode(action, start, goal)
    clipped = np.isclose(vias, LIMITS[:, 0]) | np.isclose(vias, LIMITS[:, 1])
    assert vias.shape == (2, 2) and np.all(np.isfinite(vias))
    again = actions.encode(vias, start, goal)
    assert np.allclose(actions.decode(again, start, goal)[0], vias, atol=1e-5)
    if not clipped.any() and frame != "two_mode":  # two_mode: several actions share the vias
        assert np.allclose(again, action, atol=1e-5)


def test_two_mode_size_zero_is_the_straight_move_on_either_side_and_the_sides_mirror():
    start, goal = np.array([-1.0, 0.5]), np.array([1.0, -0.2])
    two = actions_of("two_mode")
    straight = two.straight_vias(start, goal)
    for side in (-1.0, -0.01, 0.0, 0.7):
        assert np.allclose(two.decode(np.array([side, -1.0, 0, 0, 0, 0]), start, goal)[0], straight)
    left = two.decode(np.array([0.5, 0.0, 0, 0, 0, 0]), start, goal)[0] - straight
    right = two.decode(np.array([-0.5, 0.0, 0, 0, 0, 0]), start, goal)[0] - straight
    assert np.allclose(left, -right) and np.linalg.norm(left) > 0.1
    unit = two.frame.unit
    # the shift is perpendicular to the line in the scaled joint plane, and left of it
    along = (goal - start) / unit
    shift = left[0] / unit
    assert abs(float(shift @ along)) < 1e-9
    assert along[0] * shift[1] - along[1] * shift[0] > 0.0


def test_two_mode_needs_a_two_joint_arm():
    lower, upper = np.full(7, -2.0), np.full(7, 2.0)
    with pytest.raises(ValueError, match=r"via_frame='two_mode' needs a 2-joint arm.*7 joints"):
        ViaFrame("two_mode", lower, upper, 0.5)


def test_the_residual_frame_needs_a_bound_anchor():
    with pytest.raises(MissingAnchorError, match="reset first"):
        actions_of("residual").decode(np.zeros(4), np.zeros(2), np.ones(2))


@pytest.mark.parametrize("via_range", [1.0, 0.3])
def test_the_residual_zero_action_is_the_heuristics_plan(via_range):
    """Same seeds, same episodes: the residual env's zero action plans exactly the line env's heuristic action."""
    line, residual = planar(), planar(via_frame="residual", via_range=via_range)
    blocked = 0
    for seed in range(30):
        _, info = line.reset(seed=seed)
        residual.reset(seed=seed)
        blocked += info["blocked"]
        s = line.scenario
        h = heuristic_action(line)
        zero = np.zeros(residual.action_space.shape, np.float32)
        expected = line.plan(h, s.start, s.goal).trajectory
        got = residual.plan(zero, s.start, s.goal).trajectory
        assert np.allclose(got.sample(0.005).q, expected.sample(0.005).q, atol=1e-6)
        assert np.array_equal(heuristic_action(residual), zero)
        _, r_line, *_, i_line = line.step(h)
        _, r_res, *_, i_res = residual.step(zero)
        assert (i_line["success"], i_line["duration"]) == (i_res["success"], i_res["duration"])
        assert r_line == pytest.approx(r_res, abs=1e-4)  # the line action is float32: vias 1e-7 rad apart
    assert 5 <= blocked <= 25  # both kinds of episode were compared


def test_the_residual_frame_on_the_arm_without_a_rule_is_the_line_frame():
    line = gym.make("RoboTraj/ViaPointArm-v0", physics=False).unwrapped
    residual = gym.make("RoboTraj/ViaPointArm-v0", physics=False, via_frame="residual").unwrapped
    line.reset(seed=3)
    residual.reset(seed=3)
    action = np.random.default_rng(0).uniform(-1, 1, line.action_space.shape)
    s = line.scenario
    assert np.allclose(line.decode(action, s.start, s.goal)[0], residual.decode(action, s.start, s.goal)[0])


def test_the_clearance_term_is_dense_below_the_margin():
    assert clearance_shortfall(np.inf) == 0.0
    assert clearance_shortfall(CLEARANCE_MARGIN) == 0.0 and clearance_shortfall(2.0) == 0.0
    assert clearance_shortfall(0.0) == 1.0 and clearance_shortfall(-0.05) == 1.0
    values = [clearance_shortfall(c) for c in np.linspace(CLEARANCE_MARGIN, 0.0, 7)]
    assert np.all(np.diff(values) > 0)
    env = planar(reward_weights={"clearance": 0.5})
    default = planar()
    charged = 0
    for seed in range(12):
        env.reset(seed=seed)
        default.reset(seed=seed)
        action = env.straight_action()
        _, reward, *_, info = env.step(action)
        _, reward0, *_, info0 = default.step(action)
        expected = -0.5 * clearance_shortfall(info["min_clearance"])
        assert info["reward_terms"]["clearance"] == pytest.approx(expected)
        assert info0["reward_terms"]["clearance"] == 0.0
        assert reward == pytest.approx(reward0 + expected)
        charged += expected < 0
    assert charged >= 3


def test_duration_relative_to_the_straight_move():
    env = planar(duration_reference="straight", reward_weights={"duration": 0.5})
    plain = planar()
    for seed in range(8):
        env.reset(seed=seed)
        plain.reset(seed=seed)
        _, _, *_, straight = env.step(env.straight_action())
        assert straight["reward_terms"]["duration"] == pytest.approx(0.0, abs=1e-12)
        env.reset(seed=seed)
        action = heuristic_action(env)
        _, _, *_, info = env.step(action)
        _, _, *_, base = plain.step(action)
        expected = -0.5 * (info["duration"] / straight["duration"] - 1.0)
        assert info["reward_terms"]["duration"] == pytest.approx(expected)
        assert base["reward_terms"]["duration"] == pytest.approx(-0.1 * base["duration"])
    with pytest.raises(ValueError, match="duration_reference"):
        planar(duration_reference="straigth")
