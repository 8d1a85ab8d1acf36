"""The servo loop on simulated arms: tracking, limits, contacts, determinism, bad input.

Tracking bounds (documented here and in ``robotraj_gym.sim._servo``): a
slow LSPB, well inside the effort and velocity limits, is tracked with an
RMS error below 0.05 degree on every joint of every arm in the default
position control, and below 0.05 degree in computed-torque control
(measured: 0.028 / 0.009 degree on the 2R for Example 7.1, at most 0.005
degree on the URDF arms).
"""

import math

import numpy as np
import pytest

from robotraj_gym import rad
from robotraj_gym.chapter import EXAMPLE_7_1
from robotraj_gym.planning import Samples, Trajectory, cubic, lspb
from robotraj_gym.robots import Planar2R
from robotraj_gym.sim import CLEARANCE_EVERY, NEAR_CLEARANCE, ExecutionLog, Simulator

TRACKING_RMS_BOUND = math.radians(0.05)
TRACKING_MAX_BOUND = math.radians(0.1)


@pytest.fixture(scope="module")
def planar():
    with Simulator("planar2r") as sim:
        yield sim


def example_7_1() -> Trajectory:
    return lspb(rad(EXAMPLE_7_1["q0"]), rad(EXAMPLE_7_1["qf"]), tf=EXAMPLE_7_1["tf"], acc=rad(EXAMPLE_7_1["acc"]))


def slow_move(sim: Simulator, tf: float = 1.5) -> Trajectory:
    home = np.asarray(sim.robot.home, dtype=float)
    return lspb(home, home + np.linspace(0.3, -0.3, sim.n_joints), tf=tf, acc=1.8 / tf**2)  # 1.5 x the least


# --------------------------------------------------------------------- tracking
@pytest.mark.parametrize("robot", ["planar2r", "kuka_iiwa", "panda", "xarm6"])
def test_a_slow_lspb_is_tracked_within_the_documented_bound(robot):
    with Simulator(robot) as sim:
        program = example_7_1() if robot == "planar2r" else slow_move(sim)
        log = sim.execute(program)
    assert isinstance(log, ExecutionLog)
    assert log.ticks == round(program.duration / 0.005)
    assert np.all(log.rms_error < TRACKING_RMS_BOUND), np.degrees(log.rms_error)
    assert np.all(log.max_error < TRACKING_MAX_BOUND), np.degrees(log.max_error)
    assert not log.collided and not log.limit_violations
    np.testing.assert_allclose(log.q[-1], program.position(program.duration), atol=TRACKING_MAX_BOUND)


@pytest.mark.parametrize("robot", ["planar2r", "kuka_iiwa"])
def test_computed_torque_tracks_too(robot):
    with Simulator(robot, control="computed_torque") as sim:
        log = sim.execute(example_7_1() if robot == "planar2r" else slow_move(sim))
    assert log.control == "computed_torque"
    assert np.all(log.rms_error < TRACKING_RMS_BOUND), np.degrees(log.rms_error)
    assert np.all(np.abs(log.torque) <= log.effort_limits + 1e-9)


def test_the_log_pairs_setpoints_and_measurements_of_the_same_instant(planar):
    program = example_7_1()
    log = planar.execute(program)
    s = program.sample(0.005)
    np.testing.assert_allclose(log.t, s.t, atol=1e-12)
    np.testing.assert_array_equal(log.q_des, s.q)
    np.testing.assert_array_equal(log.qd_des, s.qd)
    np.testing.assert_array_equal(log.q[0], s.q[0])  # row 0: the state the run started from
    assert log.torque.shape == log.q.shape and np.all(log.torque[0] == 0.0)
    assert log.wall_time > 0 and log.realtime_factor > 1


def test_an_over_aggressive_move_is_not_clamped_away(planar):
    slow = planar.execute(example_7_1())
    # the same move in 0.4 s needs about 52 rad/s^2 on joint 1, over 130 N m of the 20 it has
    fast = planar.execute(lspb(rad(EXAMPLE_7_1["q0"]), rad(EXAMPLE_7_1["qf"]), tf=0.4, acc=rad(3000.0)))
    assert fast.rms_error[0] > 100 * slow.rms_error[0]
    assert fast.max_error[0] > math.radians(10.0)
    assert fast.saturation[0] > 0.5  # the motor sat at its effort limit most of the move
    assert np.all(np.abs(fast.torque) <= fast.effort_limits * (1 + 1e-9))
    # the planned velocity beyond the 3 rad/s limit is reported, not hidden
    assert any(
        v.source == "desired" and v.quantity == "velocity" and v.joint == "joint1" for v in fast.limit_violations
    )


def test_the_urdf_velocity_limit_is_enforced_by_the_motors():
    arm = Planar2R(velocity_limits=1.0)
    with Simulator(arm) as sim:
        # joint 1 asked for 2 rad/s: the motor's maxVelocity holds it near 1 rad/s
        log = sim.execute(lspb([0.0, 0.5], [3.0, 0.5], tf=2.0, v_max=2.0))
    assert np.abs(log.qd[:, 0]).max() < 1.0 + 0.02
    assert any(v.source == "desired" and v.quantity == "velocity" for v in log.limit_violations)


def test_joint_limits_of_the_setpoints_are_reported():
    arm = Planar2R(joint_limits=[(-1.0, 1.0), (-2.0, 2.0)])
    with Simulator(arm) as sim:
        log = sim.execute(lspb([0.0, 0.0], [1.3, 0.0], tf=1.0, acc=8.0))
    desired = [v for v in log.limit_violations if v.source == "desired" and v.quantity == "position"]
    assert desired and desired[0].joint == "joint1" and desired[0].limit == 1.0
    assert desired[0].worst == pytest.approx(1.3)
    assert np.abs(log.q[:, 0]).max() < 1.0 + 0.01  # PyBullet's joint limit held the arm


# ------------------------------------------------------------------- programs
def test_a_list_of_segments_runs_back_to_back(planar):
    a = lspb([0.0, 0.5], [0.6, 0.9], tf=0.8, acc=6.0)
    b = lspb([0.6, 0.9], [0.1, 0.2], tf=0.7, acc=8.0)
    listed = planar.execute([a, b])
    chained = planar.execute(a.then(b))
    assert listed.same_motion(chained)
    assert listed.duration == pytest.approx(1.5)


def test_a_cartesian_plan_executes_its_joint_trajectory(planar):
    from robotraj_gym.planning import cartesian_line

    plan = cartesian_line(planar.robot, (1.2, 0.4), (0.6, 1.2), tf=1.0, acc=6.0)
    log = planar.execute(plan)
    np.testing.assert_allclose(log.q_des, plan.trajectory.sample(0.005).q[: log.t.size], atol=1e-12)
    assert np.all(log.rms_error < TRACKING_RMS_BOUND * 4)


def test_samples_on_the_servo_grid_are_a_program(planar):
    s = example_7_1().sample(0.005)
    assert planar.execute(s).same_motion(planar.execute(example_7_1()))
    with pytest.raises(ValueError, match="servo grid"):
        planar.execute(Samples(s.t * 1.5, s.q, s.qd, s.qdd))


def test_a_duration_off_the_grid_gets_one_more_tick_at_rest(planar):
    log = planar.execute(cubic([0.0, 1.0], [0.3, 1.2], 0.0123))
    assert log.ticks == 3 and log.t[-1] == pytest.approx(0.015)
    assert np.all(log.qd_des[-1] == 0.0)


# ------------------------------------------------------------------ bad input
@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_bad_programs_raise_before_the_simulation_changes(planar):
    planar.reset([0.3, 0.7])
    before = planar.joint_state()
    overflow = Trajectory([0.0, 10.0], np.array([[[0.0, 0.0], [0.0, 0.0], [1e307, 0.0]]]))
    for bad, match in [
        (lspb([0.0, 0.0, 0.0], [1.0, 1.0, 1.0], tf=1.0, acc=10.0), "3 joints but the robot has 2"),
        (overflow, "non-finite desired position"),
        (
            Samples(np.array([0.0, 0.005]), np.array([[0.0, np.nan], [0.0, 0.0]]), np.zeros((2, 2)), np.zeros((2, 2))),
            "finite",
        ),
        ([], "empty"),
    ]:
        with pytest.raises(ValueError, match=match):
            planar.execute(bad)
        after = planar.joint_state()
        np.testing.assert_array_equal(after[0], before[0])
        np.testing.assert_array_equal(after[1], before[1])
    with pytest.raises(TypeError):
        planar.execute("not a program")
    with pytest.raises(ValueError, match="control"):
        planar.execute(example_7_1(), control="torque")


@pytest.mark.parametrize("servo_dt", [-0.005, 0.0, float("nan"), float("inf"), "fast"])
def test_a_bad_servo_period_is_refused(servo_dt):
    with pytest.raises(ValueError, match="servo_dt"):
        Simulator("planar2r", servo_dt=servo_dt)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"robot": "ur5"}, "unknown robot"),
        ({"mode": "headless"}, "mode"),
        ({"physics_substeps": 0}, "physics_substeps"),
        ({"position_gain": 2.0}, "position_gain"),
        ({"control": "velocity"}, "control"),
    ],
)
def test_bad_simulator_options_are_refused(options, match):
    with pytest.raises(ValueError, match=match):
        Simulator(**options)


def test_a_gui_without_display_says_to_use_direct(monkeypatch):
    from robotraj_gym.sim import GuiUnavailableError

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(GuiUnavailableError, match="mode='direct'"):
        Simulator("planar2r", mode="gui")


# -------------------------------------------------------------- determinism
def test_the_same_program_twice_gives_bit_identical_logs(planar):
    program = example_7_1()
    first = planar.execute(program)
    planar.execute(lspb([2.0, -1.0], [0.0, 0.0], tf=0.5, acc=40.0))  # something else in between
    second = planar.execute(program)
    assert first.same_motion(second)
    assert np.array_equal(first.q, second.q) and np.array_equal(first.torque, second.torque)


def test_runs_with_contacts_are_deterministic_too():
    with Simulator("planar2r") as sim:
        sim.add_sphere([1.06, 1.06, 0.1], 0.15)
        program = lspb(rad([-10.0, 20.0]), rad([130.0, -60.0]), tf=2.5, acc=rad(180.0))
        first, second = sim.execute(program), sim.execute(program)
    assert first.collided and first.same_motion(second)


def test_two_simulators_in_one_process_do_not_interfere():
    program = example_7_1()
    with Simulator("planar2r") as a:
        alone = a.execute(program)
        with Simulator("planar2r") as b, Simulator("kuka_iiwa") as c:
            b.add_box([0.5, 0.5, 0.1], [0.1, 0.1, 0.1])  # b's world differs from a's
            b.execute(lspb([0.0, 0.0], [1.0, 1.0], tf=1.0, acc=8.0))
            again = a.execute(program)
            c.execute(slow_move(c, tf=0.3))
            b.execute(program)
            third = a.execute(program)
    assert alone.same_motion(again) and alone.same_motion(third)


def test_reset_restores_rest_with_zero_velocities(planar):
    s = example_7_1().sample(0.005)
    planar.execute(Samples(*(a[:150] for a in s)))  # stops mid-move, at speed
    assert np.abs(planar.joint_state()[1]).max() > 0.5
    planar.reset()
    q, qd = planar.joint_state()
    np.testing.assert_allclose(q, planar.robot.home, atol=1e-12)
    assert np.all(qd == 0.0)
    planar.reset([0.1, 0.2])
    q, qd = planar.joint_state()
    np.testing.assert_allclose(q, [0.1, 0.2], atol=1e-12)
    assert np.all(qd == 0.0)


def test_execute_without_reset_goes_on_from_the_current_state(planar):
    first = lspb([0.0, 1.0], [0.5, 1.2], tf=0.6, acc=8.0)
    second = lspb([0.5, 1.2], [0.2, 0.4], tf=0.6, acc=10.0)
    planar.execute(first)
    end = planar.joint_state()[0]
    log = planar.execute(second, reset=False)
    np.testing.assert_array_equal(log.q[0], end)


# ----------------------------------------------------------------- contacts
def test_driving_into_an_obstacle_reports_the_contact_and_its_time():
    with Simulator("planar2r") as sim:
        # link 2 sweeps counter-clockwise from +x; the sphere sits at 1.5 m on +y
        ball = sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        program = lspb([0.0, 0.0], [math.pi, 0.0], tf=3.0, acc=2.0)
        log = sim.execute(program)
    assert log.collided and log.contact_time(ball) is not None
    contact = log.contacts_of("obstacle")[0]
    assert contact.body == ball and contact.link in ("link1", "link2")
    # planned: the arm's edge (2 cm half width) meets the sphere at angle 90 - asin(0.12 / 1.5)
    planned = program.sample(0.005)
    angle = math.pi / 2 - math.asin(0.12 / 1.5)
    expected = planned.t[np.argmax(planned.q[:, 0] >= angle)]
    assert log.contact_time(ball) == pytest.approx(expected, abs=0.05)
    assert log.clearance[ball] <= 0.0
    assert log.max_error[0] > math.radians(5)  # the sphere stopped the arm


def test_clearance_is_positive_and_right_when_the_arm_passes_by():
    with Simulator("planar2r") as sim:
        ball = sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        # folded elbow: the tool turns on a circle of radius 2 cos(60 deg) = 1.0 m
        log = sim.execute(lspb([0.0, rad(120.0)], [math.pi, rad(120.0)], tf=3.0, acc=2.0))
    assert not log.collided and log.contact_time(ball) is None
    # nearest approach: link 1's tip passes 0.5 m below the centre, minus radius and half width
    assert log.clearance[ball] == pytest.approx(1.5 - 1.0 - 0.1 - 0.02, abs=0.01)


def _every_tick_clearance(sim, q, obstacle) -> np.ndarray:
    """Brute force: pose the arm at every logged state and ask PyBullet for the distance."""
    distances = []
    for row in q:
        sim.reset(row)
        points = sim.client.getClosestPoints(sim.body, obstacle, 5.0)
        distances.append(min(p[8] for p in points))
    return np.array(distances)


@pytest.mark.parametrize("robot", ["planar2r", "kuka_iiwa"])
def test_the_scheduled_clearance_is_the_minimum_over_every_tick(robot):
    # The monitor skips queries while no point of the arm can have come closer:
    # its minimum must still be the one measured tick by tick.
    with Simulator(robot) as sim:
        if robot == "planar2r":
            near = sim.add_sphere([0.0, 1.25, 0.1], 0.1)  # about 5 cm from the path
            far = sim.add_sphere([-1.2, -1.2, 0.1], 0.15)
            program = lspb([0.0, rad(120.0)], [math.pi, rad(100.0)], tf=2.0, acc=4.0)
        else:
            home = np.asarray(sim.robot.home, dtype=float)
            near = sim.add_sphere([0.45, 0.25, 0.55], 0.08)
            far = sim.add_box([-0.6, -0.5, 0.3], [0.1, 0.1, 0.3])
            program = lspb(home, home + np.array([1.2, 0.5, 0.0, -0.6, 0.0, 0.5, 0.0]), tf=1.5, acc=6.0)
        log = sim.execute(program)
        for ob in (near, far):
            exact = _every_tick_clearance(sim, log.q, ob)[1:]  # tick 0 is the start, not run
            tick = int(np.argmin(np.abs(log.t - log.clearance_time[ob])))
            assert log.clearance[ob] == pytest.approx(exact[tick - 1], abs=1e-6)  # measured, at the tick it says
            if exact.min() < NEAR_CLEARANCE:  # near: exact to the tick
                assert log.clearance[ob] == pytest.approx(exact.min(), abs=1e-6)
            else:  # far: sampled at least every CLEARANCE_EVERY ticks, so within that many ticks' motion
                step = np.abs(np.diff(exact)).max()
                assert exact.min() <= log.clearance[ob] <= exact.min() + CLEARANCE_EVERY * step
        assert min(log.clearance.values()) < NEAR_CLEARANCE, "the test wants one obstacle near the path"


def test_contacts_read_only_when_reachable_are_those_read_every_tick():
    # Only obstacles can touch the 2R, so the monitor reads contacts only once the
    # travel bound says one can have been reached; reading every tick must agree.
    program = lspb([0.0, 0.3], [math.pi, 0.0], tf=3.0, acc=2.0)
    logs = []
    for every_tick in (False, True):
        with Simulator("planar2r") as sim:
            sim.add_sphere([0.0, 1.5, 0.1], 0.1)
            sim.add_sphere([-1.0, 1.0, 0.1], 0.1)
            sim.arm.can_touch_floor = every_tick  # a floor in reach forces reading every tick
            logs.append(sim.execute(program))
    scheduled, every = logs
    assert scheduled.collided and scheduled.contacts == every.contacts
    assert scheduled.clearance == every.clearance
    np.testing.assert_array_equal(scheduled.q, every.q)


def test_folding_the_iiwa_wrist_into_its_forearm_is_a_self_collision():
    with Simulator("kuka_iiwa") as sim:
        folded = np.array([0.02, 0.71, 1.29, -1.76, 0.24, 2.08, -0.33])  # link 7 inside link 5
        log = sim.execute(lspb(np.asarray(sim.robot.home), folded, tf=1.0, acc=8.0))
    selfs = log.contacts_of("self")
    assert selfs and {selfs[0].link, selfs[0].other_link} == {"lbr_iiwa_link_5", "lbr_iiwa_link_7"}
    assert log.first_contact_time == selfs[0].t_first > 0.3
    assert log.collided


def test_the_planar_arm_cannot_touch_itself_so_nothing_is_watched():
    with Simulator("planar2r") as sim:
        assert not sim.arm.can_self_collide  # its two links are neighbours
        log = sim.execute(lspb([0.0, 0.0], [0.0, rad(178.0)], tf=1.5, acc=8.0))
    assert log.contacts == () and log.clearance == {}


def test_obstacles_are_added_moved_and_removed():
    with Simulator("planar2r") as sim:
        ball = sim.add_sphere([0.0, 1.5, 0.1], 0.1)
        box = sim.add_box([1.0, -1.0, 0.1], [0.1, 0.2, 0.1])
        assert sim.obstacles == (ball, box)
        sim.move_obstacle(ball, [0.0, 5.0, 0.1])
        sweep = lspb([0.0, 0.0], [math.pi, 0.0], tf=3.0, acc=2.0)
        assert not sim.execute(sweep).collided
        sim.remove_obstacle(box)
        assert sim.obstacles == (ball,)
        with pytest.raises(ValueError, match="not an obstacle"):
            sim.remove_obstacle(box)
        with pytest.raises(ValueError, match="radius"):
            sim.add_sphere([0, 0, 0], -1.0)
        sim.clear_obstacles()
        assert sim.obstacles == () and sim.execute(sweep).clearance == {}


def test_the_floor_under_a_fixed_base_is_no_contact():
    with Simulator("xarm6") as sim:
        log = sim.execute(slow_move(sim, tf=0.3))
    assert log.contacts == ()


def test_realtime_pacing_follows_the_wall_clock():
    with Simulator("planar2r", realtime=True) as sim:
        log = sim.execute(lspb([0.0, 0.5], [0.2, 0.6], tf=0.2, acc=40.0))
    assert log.wall_time >= 0.19


def test_execution_logs_pickle_with_their_clearance(planar):
    import pickle

    ball = planar.add_sphere([0.0, 1.5, 0.1], 0.1)
    try:
        log = planar.execute(lspb([0.0, rad(120.0)], [math.pi, rad(120.0)], tf=3.0, acc=2.0))
    finally:
        planar.remove_obstacle(ball)
    back = pickle.loads(pickle.dumps(log))
    assert dict(back.clearance) == dict(log.clearance) and back.contacts == log.contacts
    np.testing.assert_array_equal(back.q, log.q)
    assert not back.q.flags.writeable
    with pytest.raises(TypeError):
        back.clearance[ball] = 0.0  # still read-only


def test_connecting_prints_nothing_on_stdout():
    """PyBullet echoes ``argv[0]=`` on C's stdout when BulletClient connects (it passes options="");
    in a notebook that lands in the cell's output. The package's clients connect without it."""
    import subprocess
    import sys

    def stdout_of(code: str) -> str:
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout

    control = "import pybullet\nfrom pybullet_utils.bullet_client import BulletClient\nBulletClient(pybullet.DIRECT)"
    assert "argv[0]=" in stdout_of(control)  # the chatter is there to be seen when it happens
    ours = (
        "from robotraj_gym.sim import Simulator\nfrom robotraj_gym.robots import load_arm\n"
        "sim = Simulator('planar2r')\narm = load_arm('kuka_iiwa')\nprint('ok')"
    )
    assert stdout_of(ours) == "ok\n"
