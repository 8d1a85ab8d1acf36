"""The figures draw headless from the planners' data, and the CLI writes them."""

import numpy as np
import pytest
from PIL import Image

from robotraj_gym.apps.figures import figure, list_figures
from robotraj_gym.chapter import EXAMPLE_7_1, FIG_7_6
from robotraj_gym.cli import main
from robotraj_gym.planning import cubic, lspb
from robotraj_gym.plotting import plot_trajectory

LSPB_FIGURES = ["7.6", "7.7", "7.8", "example-7.1"]


def test_every_registered_figure_draws(tmp_path):
    names = [name for name, _ in list_figures()]
    assert set(LSPB_FIGURES) <= set(names)
    for name in names:
        fig = figure(name)
        assert fig.axes, name
        path = tmp_path / f"{name}.png"
        fig.savefig(path)
        assert Image.open(path).size[0] > 300


def test_example_7_1_figure_plots_the_planned_joint_angles():
    fig = figure("example-7.1")
    traj = lspb(EXAMPLE_7_1["q0"], EXAMPLE_7_1["qf"], tf=EXAMPLE_7_1["tf"], acc=EXAMPLE_7_1["acc"])
    lines = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("θ")]
    assert len(lines) == 2
    for j, line in enumerate(lines):
        t, q = line.get_xdata(), line.get_ydata()
        np.testing.assert_allclose(q, traj.position(t)[:, j], atol=1e-9)
        assert f"t_b = {traj.tb[j]:.3f}" in line.get_label()
        assert f"{traj.v_max[j]:.1f}" in line.get_label()


def test_figure_7_6_has_two_accelerations_for_the_same_move():
    ax = figure("7.6").axes[0]
    curves = [line for line in ax.get_lines() if "acc" in line.get_label()]
    assert len(curves) == 2
    for line in curves:
        q = line.get_ydata()
        assert q[0] == pytest.approx(FIG_7_6["q0"]) and q[-1] == pytest.approx(FIG_7_6["qf"])
        assert line.get_xdata()[-1] == pytest.approx(FIG_7_6["tf"])
    assert not np.allclose(curves[0].get_ydata(), curves[1].get_ydata())


def test_plot_trajectory_stacks_three_quantities_and_shades_blends():
    traj = lspb([0.0, 1.0], [1.0, 3.0], tf=2.0, acc=[2.0, 4.0])
    fig = plot_trajectory(traj, unit="rad")
    assert [ax.get_ylabel() for ax in fig.axes] == ["position (rad)", "velocity (rad/s)", "acceleration (rad/s²)"]
    assert len(fig.axes[0].patches) == 4  # two blends per joint
    np.testing.assert_allclose(fig.axes[2].get_lines()[1].get_ydata().max(), 4.0)
    assert not plot_trajectory(cubic(0.0, 1.0, 1.0)).axes[0].patches
    with pytest.raises(ValueError, match="labels"):
        plot_trajectory(traj, labels=["only one"])


def test_cli_writes_a_figure_and_lists_them(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["figure", "example-7.1", "--out", str(out)]) == 0
    assert out.exists() and Image.open(out).format == "PNG"
    assert main(["figure", "--list"]) == 0
    listing = capsys.readouterr().out
    for name in LSPB_FIGURES:
        assert name in listing


def test_cli_unknown_figure_is_a_clear_error(capsys):
    assert main(["figure", "7.99"]) == 2
    err = capsys.readouterr().err
    assert "no figure named '7.99'" in err and "example-7.1" in err


def test_help_of_every_subcommand_renders(capsys):
    from robotraj_gym.cli import build_parser

    parser = build_parser()
    for args in [["--help"]] + [[name, "--help"] for name in parser._subparsers._group_actions[0].choices]:
        with pytest.raises(SystemExit) as exit_info:
            main(args)
        assert exit_info.value.code == 0, args
    assert "evaluate" in capsys.readouterr().out


def test_scurve_figure_draws_both_planners_on_the_same_move(tmp_path):
    from robotraj_gym.apps.figures import SCURVE_MOVE as m
    from robotraj_gym.planning import scurve
    from robotraj_gym.plotting import acceleration_jumps

    fig = figure("scurve")
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "position (rad)",
        "velocity (rad/s)",
        "acceleration (rad/s²)",
        "jerk (rad/s³)",
    ]
    trapezoid = lspb(m["q0"], m["qf"], acc=m["acc"], v_max=m["v_max"])
    s_curve = scurve(m["q0"], m["qf"], v_max=m["v_max"], acc=m["acc"], jerk=m["jerk"])
    for order, ax in enumerate(fig.axes):
        drawn = {line.get_label().split(" (")[0]: line for line in ax.get_lines() if " s)" in line.get_label()}
        for name, traj in (("LSPB", trapezoid), ("S-curve", s_curve)):
            t, y = drawn[name].get_xdata(), drawn[name].get_ydata()
            assert t[-1] == pytest.approx(traj.duration)
            np.testing.assert_allclose(y, traj.evaluate(t, order)[:, 0], atol=1e-9)
    # the S-curve's jerk stays within its limit; LSPB's four acceleration jumps are marked as impulses
    jerk_line = next(line for line in fig.axes[3].get_lines() if line.get_label().startswith("S-curve ("))
    assert np.abs(jerk_line.get_ydata()).max() == pytest.approx(m["jerk"])
    times, jumps = acceleration_jumps(trapezoid)
    np.testing.assert_allclose(times, [0.0, trapezoid.tb[0], trapezoid.tf - trapezoid.tb[0], trapezoid.tf])
    np.testing.assert_allclose(jumps, [m["acc"], -m["acc"], -m["acc"], m["acc"]])
    assert sum(text.get_text().startswith(" Δa") for text in fig.axes[3].texts) == 4
    assert acceleration_jumps(s_curve)[0].size == 0  # continuous acceleration: no impulse
    assert main(["figure", "scurve", "--out", str(tmp_path / "s.png")]) == 0
    assert Image.open(tmp_path / "s.png").size[0] > 300
