"""Headless pictures of a simulator: single frames and GIFs of a run.

Frames come from PyBullet's CPU TinyRenderer (``renderer="tiny"``, the
default) or from its EGL plugin (``renderer="egl"``, for machines with a
GPU). The EGL plugin is only loaded when asked for: on the 2-core machine
without GPU this was written on it loads (through Mesa's llvmpipe) but is
four to five times slower than TinyRenderer (120 ms against 22 ms for
320 x 240) and draws only the background; once loaded into a client it also
answers that client's TinyRenderer requests.

Neither renderer draws PyBullet's debug lines (only the GUI window does), so
:func:`record` draws the desired tool path on every frame itself: the 3-D
points are projected with the camera's own view and projection matrices and
drawn as a thin line over the image (green: desired path; magenta: where the
tool has been). It is an overlay, so the arm never hides it.
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pybullet

from ..validation import in_range

__all__ = ["RENDERERS", "Camera", "default_camera", "record", "record_frames", "render", "write_frames"]

RENDERERS = ("tiny", "egl")

_DESIRED_COLOR = (40, 170, 60)
_TRAIL_COLOR = (200, 30, 160)


@dataclass(frozen=True)
class Camera:
    """Where the camera looks from: PyBullet's yaw/pitch/distance about a target (m, deg)."""

    target: tuple = (0.0, 0.0, 0.0)
    distance: float = 2.0
    yaw: float = 45.0
    pitch: float = -30.0
    fov: float = 60.0
    near: float = 0.02
    far: float = 30.0

    def matrices(self, width: int, height: int) -> tuple[tuple, tuple]:
        """PyBullet's (view, projection) matrices for an image of this size."""
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            list(self.target), self.distance, self.yaw, self.pitch, 0.0, 2
        )
        projection = pybullet.computeProjectionMatrixFOV(self.fov, width / height, self.near, self.far)
        return view, projection


def default_camera(sim) -> Camera:
    """A view that frames the arm's workspace: from above for the planar 2R, three-quarter for the others."""
    if getattr(sim.robot, "task", "") == "planar":
        reach = float(getattr(sim.robot, "outer_radius", 2.0))
        return Camera(target=(0.0, 0.0, sim.arm.base_position[2]), distance=2.6 * reach, yaw=0.0, pitch=-89.0, fov=50.0)
    reach = float(getattr(sim.robot, "reach", 1.0))
    return Camera(target=(0.0, 0.0, 0.45 * reach), distance=2.2 * reach, yaw=50.0, pitch=-25.0)


def _camera(sim, camera) -> Camera:
    if camera is None:
        return default_camera(sim)
    if isinstance(camera, Camera):
        return camera
    if isinstance(camera, dict):
        return replace(default_camera(sim), **camera)
    raise TypeError(f"camera must be a Camera, a dict of its fields or None, got {type(camera).__name__}")


def _size(width, height) -> tuple[int, int]:
    w, h = int(width), int(height)
    if w != width or h != height or not (1 <= w <= 4096 and 1 <= h <= 4096):
        raise ValueError(f"width and height must be whole numbers of pixels in 1..4096, got {width!r} x {height!r}")
    return w, h


def _renderer_flag(sim, renderer: str) -> int:
    if renderer not in RENDERERS:
        raise ValueError(f"renderer must be one of {', '.join(RENDERERS)}, got {renderer!r}")
    if renderer == "tiny":
        return pybullet.ER_TINY_RENDERER
    if getattr(sim, "_egl_plugin", None) is None:
        spec = importlib.util.find_spec("eglRenderer")
        plugin = -1 if spec is None else sim.client.loadPlugin(spec.origin, "_eglRendererPlugin")
        if plugin < 0:
            raise RuntimeError("PyBullet's EGL renderer plugin did not load here: use renderer='tiny'")
        sim._egl_plugin = plugin
    return pybullet.ER_BULLET_HARDWARE_OPENGL


def render(sim, width: int = 320, height: int = 240, camera=None, *, renderer: str = "tiny") -> np.ndarray:
    """RGB image ``(height, width, 3)`` uint8 of the simulator's scene (works headless)."""
    w, h = _size(width, height)
    cam = _camera(sim, camera)
    view, projection = cam.matrices(w, h)
    flag = _renderer_flag(sim, renderer)
    _, _, rgba, _, _ = sim.client.getCameraImage(w, h, view, projection, renderer=flag)
    return np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[..., :3])


def project(points: np.ndarray, camera: Camera, width: int, height: int) -> np.ndarray:
    """Pixel coordinates ``(N, 2)`` of world points ``(N, 3)`` (NaN behind the camera)."""
    view, projection = camera.matrices(width, height)
    # PyBullet's matrices are OpenGL's: column-major 4 x 4.
    transform = np.asarray(projection).reshape(4, 4).T @ np.asarray(view).reshape(4, 4).T
    homogeneous = np.column_stack([points, np.ones(len(points))]) @ transform.T
    w = homogeneous[:, 3:4]
    ndc = np.where(w > 1e-9, homogeneous[:, :2] / np.where(w > 1e-9, w, 1.0), np.nan)
    return np.column_stack([(ndc[:, 0] + 1.0) * 0.5 * width, (1.0 - ndc[:, 1]) * 0.5 * height])


def _draw_polyline(image: np.ndarray, pixels: np.ndarray, color, width: int = 2) -> np.ndarray:
    from PIL import Image, ImageDraw  # lazy: Pillow is no declared dependency (it comes with matplotlib)

    keep = np.isfinite(pixels).all(axis=1)
    if keep.sum() < 2:
        return image
    picture = Image.fromarray(image)
    ImageDraw.Draw(picture).line([tuple(p) for p in pixels[keep].tolist()], fill=tuple(color), width=width)
    return np.asarray(picture)


def _writer_options(path: Path, fps: float) -> dict:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return {"duration": 1000.0 / fps, "loop": 0}  # pillow's GIF writer takes ms per frame
    if suffix in (".mp4", ".webm", ".mkv", ".avi", ".mov"):
        return {"fps": fps}
    raise ValueError(f"record writes .gif (or a video such as .mp4 where a writer is installed), got {path.name!r}")


def write_frames(path, frames: list[np.ndarray], fps: float) -> None:
    """Write RGB frames ``(H, W, 3)`` as a GIF (or MP4 when a writer is installed) at ``fps``."""
    path = Path(path)
    try:
        import imageio.v3 as iio  # lazy: imageio is optional (the all extra)
    except ImportError as exc:
        raise ImportError("record() needs imageio: pip install imageio (or robotraj-gym[all])") from exc
    options = _writer_options(path, fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        iio.imwrite(path, np.stack(frames), **options)
    except (ImportError, OSError, ValueError) as exc:
        if path.suffix.lower() == ".gif":
            raise
        raise RuntimeError(f"no video writer for {path.suffix} is installed ({exc}); write a .gif instead") from exc


def record(sim, program, path, **options):
    """Execute ``program`` on ``sim`` and write a GIF (or MP4) of the arm following it.

    A frame is rendered every ``1 / fps`` seconds of simulated time (the
    physics is not slowed down in between), with the desired tool path and
    the tool's trail drawn over it when ``show_path``. ``options`` are those
    of :func:`record_frames` (``fps``, ``width``, ``height``, ``camera``,
    ``renderer``, ``control``, ``show_path``). Returns the run's
    :class:`~robotraj_gym.sim.ExecutionLog` (its wall time includes the
    rendering).
    """
    started = time.perf_counter()
    path = Path(path)
    _writer_options(path, _fps(options.get("fps", 20.0)))  # a bad suffix fails before the run
    log, frames, frame_rate = record_frames(sim, program, started=started, **options)
    write_frames(path, frames, frame_rate)
    return log


def record_frames(
    sim,
    program,
    *,
    fps: float = 20.0,
    width: int = 320,
    height: int = 240,
    camera=None,
    renderer: str = "tiny",
    control: str | None = None,
    show_path: bool = True,
    started: float | None = None,
):
    """:func:`record` without the file: ``(log, frames, frames per second)``, to join several runs in one GIF."""
    started = time.perf_counter() if started is None else started
    w, h = _size(width, height)
    cam = _camera(sim, camera)
    prepared = sim.prepare(program, control=control)
    sim.reset(prepared.samples.q[0])
    desired = project(sim.arm.tool_path(prepared.samples.q), cam, w, h) if show_path else None
    every = max(1, round(1.0 / (_fps(fps) * sim.servo_dt)))
    run = sim.start(prepared)
    frames, trail = [], []
    for stop in range(1, run.n_ticks + every, every):
        run.advance(stop)
        frame = render(sim, w, h, cam, renderer=renderer)
        if desired is not None:  # show_path
            trail.append(sim.arm.tool_position())
            frame = _draw_polyline(frame, desired, _DESIRED_COLOR, 1)
            frame = _draw_polyline(frame, project(np.array(trail), cam, w, h), _TRAIL_COLOR, 2)
        frames.append(frame)
    log = sim.finish(run, started)
    return log, frames, 1.0 / (every * sim.servo_dt)


def _fps(fps) -> float:
    return in_range("fps", fps, 0.0, 1000.0, low_open=True)
