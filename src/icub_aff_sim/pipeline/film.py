"""Filming a trial: an observer that renders its frames offscreen, the cameras, and videos.

Frames are RGB, rendered offscreen (EGL) at up to the control rate. Videos: ``.mp4``
(H.264) through imageio with imageio-ffmpeg, which ships its own ffmpeg binary (no
system ffmpeg needed); ``.gif`` through Pillow alone (one shared palette), the format a
Markdown report shows inline.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import mujoco
import numpy as np

from ..core.errors import ConfigError, RenderError
from ..sim.scene import ROBOT, TABLE_Z, Scene

#: The control rate at which a trial's observer is called [Hz]: the highest frame rate.
CONTROL_RATE = 25.0
#: The default camera: a fixed view from the robot's left front, above the table, that
#: frames the left arm, the hand or tool and the object regions of hands and tools.
SIDE_CAMERA = {"lookat": (-0.38, -0.18, -0.08), "distance": 0.88, "azimuth": 130.0,
               "elevation": -30.0}
VIDEO_SUFFIXES = (".mp4", ".gif")
#: Colours of a GIF's (shared) palette.
GIF_COLOURS = 48
#: Colour of the object's path drawn into the scene (RGBA).
PATH_RGBA = (1.0, 0.85, 0.1, 1.0)


def eye_camera() -> str:
    """The camera ``--camera eye`` names: the robot's left eye when the scene has one
    (``scene.EYE_CAMERA``), else the head camera that tracks the hand."""
    from ..sim import scene

    name = getattr(scene, "EYE_CAMERA", None)
    return name if isinstance(name, str) else ROBOT + "hand_view"


def camera_names(model: mujoco.MjModel) -> list[str]:
    return [model.camera(i).name for i in range(model.ncam)]


def resolve_camera(model: mujoco.MjModel, name: str | None):
    """A MjvCamera for ``name``: None or "side" (SIDE_CAMERA), "eye", or a camera of the model."""
    if name in (None, "side"):
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = SIDE_CAMERA["lookat"]
        cam.distance = SIDE_CAMERA["distance"]
        cam.azimuth = SIDE_CAMERA["azimuth"]
        cam.elevation = SIDE_CAMERA["elevation"]
        return cam
    names = camera_names(model)
    wanted = eye_camera() if name == "eye" else name
    for candidate in (wanted, ROBOT + wanted):
        if candidate in names:
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = model.camera(candidate).id
            return cam
    raise ConfigError(f"unknown camera {name!r}; known: side, eye, {', '.join(names)}")


# --- rendering ------------------------------------------------------------------------


def offscreen_renderer(model: mujoco.MjModel, size: tuple[int, int]) -> mujoco.Renderer:
    """A renderer of ``size`` (width, height) for ``model``, its offscreen buffer enlarged to
    fit (a visual setting: it changes no physics); RenderError in one line without EGL."""
    w, h = size
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, w)
    model.vis.global_.offheight = max(model.vis.global_.offheight, h)
    try:
        return mujoco.Renderer(model, h, w)
    except Exception as exc:  # EGL missing or broken: one line, not a traceback
        raise RenderError(f"cannot render offscreen ({type(exc).__name__}: {exc}); "
                          "is MUJOCO_GL=egl and Mesa's EGL installed?") from None


def _put_text(img: np.ndarray, lines: list[str]) -> None:
    import cv2

    h = img.shape[0]
    scale = max(0.3, h / 480.0)
    step = int(22 * scale) + 4
    for i, text in enumerate(lines):
        org = (4, step * (i + 1) - 2)
        cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                    cv2.LINE_AA)


class TrialFilm:
    """A trial observer (trial.Observer) that renders a frame every 1/fps s of simulated time.

    Frames are RGB uint8 (height, width, 3); with ``overlay`` they carry the trial id, the
    action's phase and the time, and the object's path so far is drawn on the table.
    """

    def __init__(self, size: tuple[int, int] = (320, 240), fps: float = CONTROL_RATE,
                 camera: str | None = None, overlay: bool = True, title: str = ""):
        if not 0 < fps <= CONTROL_RATE:
            raise ConfigError(f"--fps must be within (0, {CONTROL_RATE:g}] (the control rate), got {fps:g}")
        self.size, self.fps, self.camera_name = size, fps, camera
        self.overlay, self.title = overlay, title
        self.frames: list[np.ndarray] = []
        self.phases: list[str] = []
        self.path: list[np.ndarray] = []
        self._renderer: mujoco.Renderer | None = None
        self._camera = None
        self._next = 0.0

    def open(self, scene: Scene) -> None:
        m = scene.model
        m.vis.quality.offsamples = 0  # no multisampling: half the CPU time per frame
        self._camera = resolve_camera(m, self.camera_name)
        self._renderer = offscreen_renderer(m, self.size)

    def __call__(self, phase: str, scene: Scene) -> None:
        d = scene.data
        self.path.append(scene.object_position())
        if d.time + 1e-9 < self._next:
            return
        self._next += 1.0 / self.fps
        self.phases.append(phase)
        self.frames.append(self.render(scene, phase))

    def render(self, scene: Scene, phase: str = "") -> np.ndarray:
        if self._renderer is None:
            self.open(scene)
        r = self._renderer
        r.update_scene(scene.data, camera=self._camera)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False  # 3-4x faster on the CPU
        if self.overlay:
            self._draw_path(r.scene)
        img = r.render().copy()
        if self.overlay:
            _put_text(img, [t for t in (self.title, f"{phase} t={scene.data.time:.2f} s") if t])
        return img

    def _draw_path(self, scn: mujoco.MjvScene) -> None:
        if len(self.path) < 2:
            return
        pts = np.asarray(self.path[:: max(1, len(self.path) // 200)] + self.path[-1:])[:, :2]
        moved = np.flatnonzero(np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-4)
        z = TABLE_Z + 0.003
        rgba = np.array(PATH_RGBA, np.float32)
        for i in moved[: scn.maxgeom - scn.ngeom]:
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.zeros(9), rgba)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.003,
                                 np.array([*pts[i], z]), np.array([*pts[i + 1], z]))
            scn.ngeom += 1

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# --- videos ---------------------------------------------------------------------------


def check_video_path(path: Path) -> Path:
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ConfigError(f"--out must end in {' or '.join(VIDEO_SUFFIXES)}, got {path.name!r}")
    return path


def write_video(frames: list[np.ndarray], path: Path, fps: float) -> Path:
    """Write RGB frames as MP4 (imageio-ffmpeg's bundled ffmpeg) or GIF (Pillow), atomically.

    A GIF stores consecutive equal frames once, for their summed duration (Pillow).
    """
    from ..core.io import writing

    path = check_video_path(path)
    if not frames:
        raise RenderError(f"no frames to write to {path}")
    with writing(path):
        _write_video(frames, path, fps)
    return path


def _write_video(frames: list[np.ndarray], path: Path, fps: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        if path.suffix.lower() == ".gif":
            from PIL import Image

            # one palette for every frame, no dithering: the still background is then the
            # same bytes in every frame and Pillow stores only the box that changed. The
            # palette is cut from the distinct colours of a few frames, each counted once,
            # so a small object (a pear 20 px wide) keeps its colour beside the table
            picks = np.linspace(0, len(frames) - 1, 6).astype(int)
            colours = np.unique(np.vstack([frames[i].reshape(-1, 3) for i in picks]), axis=0)
            side = int(np.ceil(np.sqrt(len(colours))))
            swatch = np.resize(colours, (side * side, 3)).reshape(side, side, 3)
            palette = Image.fromarray(swatch).quantize(colors=GIF_COLOURS,
                                                       method=Image.Quantize.MEDIANCUT)
            images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE)
                      for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=round(1000 / fps), loop=0, optimize=True)
        else:
            try:
                import imageio.v2 as imageio
            except ImportError:
                raise ConfigError("MP4 needs imageio and imageio-ffmpeg (pip install imageio "
                                  "imageio-ffmpeg), or write a .gif") from None
            h, w = frames[0].shape[:2]
            if w % 2 or h % 2:
                raise ConfigError(f"MP4 (H.264) needs an even width and height, got {w}x{h}")
            with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264",
                                    quality=7, macro_block_size=2, ffmpeg_log_level="error",
                                    output_params=["-preset", "veryfast"]) as writer:
                for f in frames:
                    writer.append_data(f)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_video(path: Path) -> tuple[int, tuple[int, int]]:
    """(frame count, (width, height)) of a video, as its reader decodes it."""
    path = Path(path)
    if path.suffix.lower() == ".gif":
        from PIL import Image

        with Image.open(path) as im:
            return im.n_frames, im.size
    import imageio.v2 as imageio

    reader = imageio.get_reader(path, format="FFMPEG")
    try:
        n = 0
        size = (0, 0)
        for frame in reader:
            n += 1
            size = (frame.shape[1], frame.shape[0])
        return n, size
    finally:
        reader.close()



__all__ = ["CONTROL_RATE", "GIF_COLOURS", "PATH_RGBA", "SIDE_CAMERA", "VIDEO_SUFFIXES", "TrialFilm",
           "offscreen_renderer",
           "camera_names", "check_video_path", "eye_camera", "read_video", "resolve_camera",
           "write_video"]
