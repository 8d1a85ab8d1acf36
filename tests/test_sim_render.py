"""Headless pictures of the simulator, the demo command and the simulated Fig. 7.10."""

import numpy as np
import pytest

from robotraj_gym.apps.sim_demo import DEMOS, figure_7_10_runs
from robotraj_gym.cli import _DEMOS, _SLIDE_DEMOS, main
from robotraj_gym.planning import lspb
from robotraj_gym.sim import Camera, Simulator
from robotraj_gym.sim.render import project


@pytest.fixture(scope="module")
def planar():
    with Simulator("planar2r") as sim:
        yield sim


def test_render_gives_an_rgb_image_headless(planar):
    image = planar.render(64, 48)
    assert image.shape == (48, 64, 3) and image.dtype == np.uint8
    assert image.std() > 5  # not a blank frame
    wide = planar.render(camera={"distance": 9.0})
    assert wide.shape == (240, 320, 3)
    with pytest.raises(ValueError, match="width and height"):
        planar.render(0, 10)
    with pytest.raises(ValueError, match="renderer"):
        from robotraj_gym.sim.render import render

        render(planar, 32, 24, renderer="opengl")


def test_projection_puts_the_camera_target_in_the_middle():
    cam = Camera(target=(0.3, -0.2, 0.1), distance=3.0, yaw=30.0, pitch=-40.0)
    pixel = project(np.array([[0.3, -0.2, 0.1]]), cam, 320, 240)[0]
    np.testing.assert_allclose(pixel, [160.0, 120.0], atol=1e-6)


def test_record_writes_a_gif_of_the_run_with_the_path_drawn(tmp_path, planar):
    iio = pytest.importorskip("imageio.v3")  # in the "all" extra

    program = lspb([0.0, 1.0], [1.2, 0.4], tf=0.5, acc=20.0)
    path = tmp_path / "run.gif"
    log = planar.record(program, path, fps=20, width=160, height=120)
    frames = iio.imread(path, index=None)
    assert frames.shape == (11, 120, 160, 3)  # 0.5 s at 20 frames/s, both ends
    assert log.same_motion(planar.execute(program))  # rendering does not disturb the physics
    plain = tmp_path / "plain.gif"
    planar.record(program, plain, fps=20, width=160, height=120, show_path=False)
    green = np.array([40, 170, 60])
    with_path, without = frames[-1], iio.imread(plain, index=None)[-1]
    near = lambda img: (np.abs(img.astype(int) - green).sum(axis=-1) < 60).sum()  # noqa: E731
    assert near(with_path) > near(without) + 10
    with pytest.raises(ValueError, match="gif"):
        planar.record(program, tmp_path / "run.txt")


def test_the_demo_command_plans_runs_and_draws_example_7_1(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "example-7.1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "tb = 0.347 s, vmax = 69.4 deg/s" in text and "tb = 0.128 s, vmax = 25.5 deg/s" in text
    assert "tracking error RMS" in text
    assert out.stat().st_size > 10_000


def test_the_demo_command_refuses_the_gui_without_a_display(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["demo", "example-7.1", "--gui", "--out", str(tmp_path / "x.png")]) == 2
    assert "mode='direct'" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()  # refused before any work


def test_the_cli_knows_every_demo_without_importing_the_simulator():
    from robotraj_gym.apps.slides import SLIDES

    # the agent demo is apps.agent_demo (it needs a trained model); the slide GIFs are apps.slides
    assert set(_DEMOS) == set(DEMOS) | {"agent"} | set(SLIDES)
    assert set(_SLIDE_DEMOS) == set(SLIDES)


def test_figure_7_10_runs_collide_straight_and_clear_with_via_points():
    runs = figure_7_10_runs()
    assert runs.straight.collided and runs.straight.first_contact_time > 0.5
    assert not runs.via.collided
    assert min(runs.via.clearance.values()) > 0.2
    assert np.all(runs.via.rms_error < np.radians(0.2))
