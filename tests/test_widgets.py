"""The lecture widgets, driven headless: set a control's value as a slider would, check what is drawn.

Each widget's ``result`` is the data its plot shows; the assertions are the
chapter's predictions (the bound of eq. 7.6, the collision of Fig. 7.10,
the tracking error against the servo period, the spike of Fig. 7.2), and
where a second source exists it is the oracle (PyBullet's clearance, the
polynomials' known peak velocities).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ipywidgets")

from hypothesis import given
from hypothesis import strategies as st

from robotraj_gym.chapter import EXAMPLE_7_1, FIG_7_2, FIG_7_10
from robotraj_gym.cli import main
from robotraj_gym.planning import InfeasibleTrajectoryError, lspb
from robotraj_gym.widgets import (
    SCURVE_AVAILABLE,
    cartesian_explorer,
    lspb_explorer,
    playback,
    servo_explorer,
    via_point_editor,
)
from robotraj_gym.widgets._view import nice_limits
from robotraj_gym.widgets.lspb import acceleration_bound
from robotraj_gym.widgets.servo import servo_model

# the middle of Fig. 7.10's straight joint-space move: a via point there keeps the arm on the obstacle
ON_THE_LINE = tuple((np.asarray(FIG_7_10["q0"]) + np.asarray(FIG_7_10["qf"])) / 2.0)


# ------------------------------------------------------------------ LSPB
def test_lspb_explorer_starts_with_example_7_1():
    e = lspb_explorer()
    r = e.result
    # the chapter's answers: tb = 0.347 s and 0.128 s, vmax = 69.4 and 25.5 deg/s
    np.testing.assert_allclose(r.tb, [0.347, 0.128], atol=1e-3)
    np.testing.assert_allclose(r.v_max, [69.4, 25.5], atol=0.1)
    assert r.bound == pytest.approx(4 * 80 / 1.5**2)
    assert r.error is None and e.view.last is not None


def test_acceleration_below_the_bound_shows_the_error_and_the_bound():
    e = lspb_explorer()
    before = e.view.image.value
    e.acc.value = 100.0
    r = e.result
    assert not r.feasible and r.samples is None
    assert "below the minimum" in r.error and "142.2" in r.error
    with pytest.raises(InfeasibleTrajectoryError) as planner:
        lspb(EXAMPLE_7_1["q0"], EXAMPLE_7_1["qf"], tf=1.5, acc=100.0)
    assert r.bound == pytest.approx(planner.value.bound)  # the bound drawn is the planner's
    assert "142.2" in e.bound_bar.value and "below the minimum" in e._view.numbers.value
    assert e.view.image.value != before
    e.acc.value = 150.0  # back above the bound: the plan returns
    assert e.result.feasible and e.result.error is None


def test_lowering_the_acceleration_lengthens_the_blends_and_raises_the_cruise():
    e = lspb_explorer()
    tbs, speeds = [], []
    for acc in (400.0, 300.0, 200.0, 150.0):
        e.acc.value = acc
        tbs.append(e.result.tb[0])
        speeds.append(abs(e.result.v_max[0]))
    assert np.all(np.diff(tbs) > 0) and np.all(np.diff(speeds) > 0)


def test_the_bound_button_makes_the_profile_triangular():
    e = lspb_explorer()
    e.to_bound.click()
    r = e.result
    assert r.acc == pytest.approx(r.bound)
    assert r.triangular[r.bound_joint]
    assert r.tb[r.bound_joint] == pytest.approx(r.tf / 2)
    assert abs(r.v_max[0]) == pytest.approx(2 * 80 / 1.5)  # the triangle's peak: 2 |D| / tf


def test_a_shorter_duration_raises_the_bound_as_one_over_tf_squared():
    e = lspb_explorer()
    b15 = e.result.bound
    e.controls["tf"].value = 1.0
    assert e.result.bound == pytest.approx(b15 * 1.5**2)
    assert not e.result.feasible  # 200 < 320 deg/s^2


def test_joint_count_and_editing_another_joint():
    e = lspb_explorer()
    e.joint_count.value = 3
    assert e.result.q0.size == 3
    e.joint.value = 2
    e.theta_f.value = 170.0  # joint 3 now moves 170 deg, the longest move: it sets the bound
    r = e.result
    assert r.qf[2] == 170.0 and r.bound_joint == 2
    assert r.bound == pytest.approx(acceleration_bound(r.q0, r.qf, r.tf)[0])
    assert r.bound == pytest.approx(4 * 170 / 1.5**2)
    e.joint_count.value = 1
    assert e.result.q0.size == 1 and e.joint.value == 0


def test_cubic_and_quintic_overlays_peak_where_the_polynomials_do():
    e = lspb_explorer()
    e.overlays.value = ("cubic", "quintic")
    r = e.result
    dist = np.abs(r.qf - r.q0)
    # rest-to-rest peak velocities: 1.5 D/tf for the cubic, 1.875 D/tf for the quintic
    np.testing.assert_allclose(np.abs(r.overlays["cubic"].qd).max(axis=0), 1.5 * dist / r.tf, rtol=1e-3)
    np.testing.assert_allclose(np.abs(r.overlays["quintic"].qd).max(axis=0), 1.875 * dist / r.tf, rtol=1e-3)
    e.acc.value = 100.0  # the LSPB is infeasible, the polynomials still are drawn
    assert not e.result.feasible and set(e.result.overlays) == {"cubic", "quintic"}


def test_the_scurve_toggle_follows_the_planner():
    e = lspb_explorer()
    e.overlays.value = ("scurve",)
    if not SCURVE_AVAILABLE:
        assert e.jerk.disabled
        assert "not available" in dict((v, k) for k, v in e.overlays.options)["scurve"]
        assert "scurve" not in e.result.overlays
        return
    result = e.result.overlays["scurve"]
    if isinstance(result, str):
        pytest.fail(f"the S-curve planner refused Example 7.1's move: {result}")
    np.testing.assert_allclose(result.q[-1], e.result.qf, atol=1e-6)


# ----------------------------------------------------- the picture's layers
# The views keep the drawn axes (background) and legends between updates and draw only the plotted
# artists over them; a widget moved through other settings must show exactly the picture a fresh one
# shows at the end setting (nothing stale left from the backgrounds, legends or lines reused).
def test_lspb_picture_after_a_drag_is_the_fresh_picture():
    moved, fresh = lspb_explorer(), lspb_explorer()
    for acc in (400.0, 900.0, 250.0, 160.0):  # the acceleration axis changes its limits on the way
        moved.acc.value = acc
    fresh.acc.value = 160.0
    assert moved.view.image.value != lspb_explorer().view.image.value
    np.testing.assert_array_equal(moved.frame(), fresh.frame())


def test_via_picture_after_moving_obstacle_and_via_is_the_fresh_picture():
    moved, fresh = via_point_editor(), via_point_editor()
    moved.controls["obstacle_x"].value = 0.3  # the region of contact is recomputed and drawn again
    moved.set_via(0, *ON_THE_LINE)  # collision: other legend entries, the red ticks in contact
    moved.controls["obstacle_x"].value = FIG_7_10["obstacle_center"][0]
    moved.set_via(0, *FIG_7_10["via"])
    np.testing.assert_array_equal(moved.frame(), fresh.frame())


def test_cartesian_picture_after_other_cases_is_the_fresh_picture():
    moved, fresh = cartesian_explorer("singularity"), cartesian_explorer("singularity")
    for hazard in ("workspace", "branch", "singularity"):
        moved.hazard.value = hazard
    np.testing.assert_array_equal(moved.frame(), fresh.frame())


@given(st.floats(-1e4, 1e4), st.floats(1e-2, 1e4))
def test_nice_limits_hold_the_data_with_room(low, span):
    lo, hi = nice_limits(low, low + span)
    assert lo < low and hi > low + span
    assert hi - lo <= 2.0 * span  # a step or two of room, not a blank axis


# ------------------------------------------------------------ via points
def test_fig_7_10_via_point_clears_the_obstacle():
    r = via_point_editor().result
    assert r.collided is False
    assert r.min_clearance == pytest.approx(0.28, abs=0.01)  # the chapter constant's "about 0.28 m"
    assert r.straight_clearance is not None and (r.straight_clearance < 0).any()  # the straight move hits it


def test_moving_the_via_point_off_the_obstacle_turns_the_collision_off():
    e = via_point_editor([ON_THE_LINE])
    assert e.result.collided is True
    first = e.view.image.value
    theta1, theta2 = e.via_sliders[0]
    theta1.value = FIG_7_10["via"][0]  # one slider at a time, as by hand
    theta2.value = FIG_7_10["via"][1]
    assert e.result.collided is False
    assert e.result.min_clearance > 0.2
    assert "clear of the obstacle" in e._view.verdict.value and e.view.image.value != first


def test_no_via_point_is_the_straight_move_and_moving_the_obstacle_away_frees_it():
    e = via_point_editor()
    e.n_vias.value = 0
    assert e.result.collided is True and e.via_sliders[0][0].disabled
    e.controls["obstacle_y"].value = -1.5
    assert e.result.collided is False


def test_a_via_point_the_blends_cannot_reach_shows_the_planner_error():
    e = via_point_editor()
    with e.changing():
        e.controls["acc"].value = 50.0
        e.controls["duration"].value = 1.0
    assert e.result.error is not None and e.result.collided is None
    assert "nothing to execute" in str(e.execute() or e.player_box.children[0].value)


def test_executing_in_the_simulator_agrees_with_the_live_clearance():
    e = via_point_editor()
    log = e.execute()
    assert log is not None and not log.collided
    # PyBullet's distance between the arm and the sphere, against the exact box-circle clearance drawn
    assert min(log.clearance.values()) == pytest.approx(e.result.min_clearance, abs=0.005)
    e.set_via(0, *ON_THE_LINE)
    hit = e.execute()
    assert e.result.collided and hit is not None and hit.collided


# ------------------------------------------------------------ servo loop
def test_a_20_ms_servo_period_tracks_worse_than_5_ms():
    e = servo_explorer()
    at_5 = e.result.rms_error[0]
    e.controls["period_ms"].value = 20
    assert e.result.log.servo_dt == pytest.approx(0.020)
    assert e.result.rms_error[0] > 2 * at_5
    assert set(next(iter(e.history.values()))) == {5.0, 20.0}


def test_computed_torque_switches_the_gain_controls():
    e = servo_explorer()
    e.controls["control"].value = "computed_torque"
    assert e.result.log.control == "computed_torque"
    assert e.controls["position_gain"].disabled and not e.controls["kp"].disabled
    stiff = e.result.rms_error[0]
    e.controls["kp"].value = 25.0
    e.controls["kd"].value = 10.0
    assert e.result.rms_error[0] > stiff  # softer gains follow less closely


def test_servo_model_rejects_a_period_that_is_no_whole_number_of_physics_steps():
    with pytest.raises(ValueError, match="period_ms"):
        servo_model(2.5)


# ------------------------------------------------------------- Cartesian
def test_a_line_toward_the_singularity_shows_the_joint_speed_spike():
    e = cartesian_explorer("singularity")
    (x0, _), (x1, _) = FIG_7_2["start"], FIG_7_2["goal"]
    peaks = []
    for y in (0.6, 0.3, 0.1, 0.05):
        e.set_line((x0, y), (x1, y))
        peaks.append(e.result.peak_speed)
    assert np.all(np.diff(peaks) > 0)
    assert peaks[0] < e.result.speed_limit and peaks[-1] > 5 * e.result.speed_limit
    assert "singularity" in e.result.hazards
    joint_space = e.result.comparison.joint.report.peak_speed
    assert joint_space < e.result.speed_limit  # the joint-space plan of the same ends stays calm


def test_the_cases_show_their_hazards():
    e = cartesian_explorer()
    for hazard in ("workspace", "branch", "singularity"):
        e.hazard.value = hazard
        assert hazard in e.result.hazards, (hazard, e.result.hazards)


def test_an_unreachable_end_shows_the_planner_error():
    e = cartesian_explorer()
    e.set_line((2.0, 0.5), (1.0, 0.1))
    assert e.result.comparison is None and "reach" in e.result.error.lower()
    assert e.result.error in e._view.caption.value.replace("&gt;", ">").replace("&lt;", "<")


# --------------------------------------------------------------- playback
def test_playback_shows_the_arm_at_the_frame_asked_for():
    e = via_point_editor()
    log = e.execute()
    assert log is not None
    player = playback(log, obstacles=[(FIG_7_10["obstacle_center"], FIG_7_10["obstacle_radius"])])
    assert player.ticks[0] == 0 and player.ticks[-1] == log.ticks == log.t.size - 1
    first = player.image.value
    player.frame.value = len(player.ticks) - 1
    assert player.image.value != first
    q, _ = player._sim.joint_state()
    np.testing.assert_allclose(q, log.q[-1], atol=1e-9)
    assert "t = 2.500 s" in player.caption.value
    player.close()
    assert player._sim is None


# ---------------------------------------------------------------- the CLI
def test_slide_demos_are_registered_and_refuse_the_gui(capsys):
    for name in ("via-points", "cartesian-hazards", "servo-period"):
        assert main(["demo", name, "--gui"]) == 2
        assert "no --gui" in capsys.readouterr().err


@pytest.mark.slow
def test_via_points_slide_writes_the_sweep(tmp_path):
    iio = pytest.importorskip("imageio.v3")
    from robotraj_gym.apps.slides import via_points

    result = via_points(tmp_path / "v.gif", tmp_path / "v.png", steps=3, echo=lambda _: None)
    frames = iio.imread(result.gif, index=None)
    assert result.steps == 3 and len(frames) >= 3
    assert result.figure is not None and result.figure.is_file()
    assert not np.array_equal(frames[0], frames[-1])  # the collision turned off between them
