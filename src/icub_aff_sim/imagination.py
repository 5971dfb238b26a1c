"""The imagination: offscreen EGL renders of a manipulator or object from many viewpoints.

Hands and tools follow the arm perturbation scheme of REFERENCE section 2: the arm at
the imagination pose (shoulder -50/60/0, elbow 40, wrist 0/0/0, head pitch -30), one
view per perturbation of one arm joint, seen by a fixed camera above the hand (for a
hand, from the robot's eye; for a tool, from above the plane of its shaft and head).
Objects stand on the table and are seen from above at varied yaws, offsets and camera
tilts. Each view is a binary segmentation mask holding the manipulator (palm and
fingers, or the tool alone) or the object, with every other geom hidden.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from . import features  # noqa: E402
from .errors import ConfigError, FeatureError, RenderError  # noqa: E402
from .postures import ARM_HOME_DEG, ARM_JOINTS  # noqa: E402
from .scene import Scene, build_scene  # noqa: E402
from .vocabulary import MANIPULATORS, OBJECTS, check_shape, manipulator  # noqa: E402

#: Single-joint perturbations of the imagination pose [deg] (REFERENCE section 2).
PERTURBED_VALUES_DEG: dict[str, tuple[float, ...]] = {
    "l_wrist_prosup": (-20, -10, 0, 10, 20),
    "l_wrist_pitch": (-40, -30, -20, -10, 0, 10, 20, 30, 40),
    "l_wrist_yaw": (-15, -10, -5, 0, 5, 10),
    "l_elbow": (30, 40, 50),
    "l_shoulder_pitch": (-60, -50),
}
#: Where the object stands for its views, root frame [m].
OBJECT_VIEW_XY = (-0.35, -0.15)
#: Fraction of the image height the manipulator's bounding sphere spans at the home pose.
FILL = 0.55
#: Tools are seen from behind the grip, above the plane of shaft and head, at this angle
#: to the shaft [deg]: as the robot's eye sees a tool that points away from it over the
#: table, the shaft foreshortened. The real tool silhouettes (REFERENCE section 4:
#: stick eccentricity 0.20, compactness 0.31) are that squat (at 15 deg: 0.17 and 0.40);
#: seen square-on, a 31 cm stick would be 15 times longer than wide, and the tools'
#: moments would fall far outside the hands' range, where a network trained on hands
#: cannot place them.
TOOL_VIEW_ANGLE = 15.0
#: Hands are framed tighter: the bounding spheres of their mesh geoms over-estimate them.
HAND_FILL = 0.85


@dataclass(frozen=True)
class View:
    """One viewpoint: the arm pose [deg] for manipulators, object and camera pose for objects."""

    index: int
    arm_deg: tuple[float, ...] = ARM_HOME_DEG
    object_yaw: float = 0.0  # [rad]
    object_offset: tuple[float, float] = (0.0, 0.0)  # [m]
    camera_tilt: float = 0.0  # [deg] away from straight down
    camera_azimuth: float = 0.0  # [deg]


def _single_joint_views() -> list[tuple[float, ...]]:
    """The distinct arm poses that perturb one joint of the home pose, home first."""
    home = tuple(float(v) for v in ARM_HOME_DEG)
    poses = [home]
    for joint, values in PERTURBED_VALUES_DEG.items():
        i = ARM_JOINTS.index(joint)
        for v in values:
            pose = list(home)
            pose[i] = float(v)
            if tuple(pose) not in poses:
                poses.append(tuple(pose))
    return poses


def view_plan(shape: str, n_views: int, seed: int) -> list[View]:
    """The ``n_views`` viewpoints of ``shape``, a pure function of (shape, n_views, seed).

    Manipulators: view 0 is the home pose, then the 20 single-joint perturbations in a
    seeded order; beyond those, poses that draw every perturbed joint at once.
    Objects: seeded yaw in [0, 2 pi), offset within 2 cm, camera tilt up to 20 deg.
    """
    if n_views < 1:
        raise ConfigError(f"--views must be at least 1, got {n_views}")
    rng = np.random.default_rng([seed, sum(map(ord, shape)), len(shape)])
    if shape in OBJECTS:
        return [
            View(
                index=i,
                object_yaw=float(rng.uniform(0, 2 * np.pi)),
                object_offset=(float(rng.uniform(-0.02, 0.02)), float(rng.uniform(-0.02, 0.02))),
                camera_tilt=0.0 if i == 0 else float(rng.uniform(0, 20)),
                camera_azimuth=float(rng.uniform(0, 360)),
            )
            for i in range(n_views)
        ]
    poses = _single_joint_views()
    ordered = [poses[0]] + [poses[1 + k] for k in rng.permutation(len(poses) - 1)]
    while len(ordered) < n_views:
        pose = list(ARM_HOME_DEG)
        for joint, values in PERTURBED_VALUES_DEG.items():
            pose[ARM_JOINTS.index(joint)] = float(rng.uniform(min(values), max(values)))
        ordered.append(tuple(pose))
    return [View(index=i, arm_deg=pose) for i, pose in enumerate(ordered[:n_views])]


@dataclass
class RenderedView:
    shape: str
    view: int
    mask: np.ndarray | None
    descriptors: dict[str, float] | None
    error: str | None


def _free_camera(position: np.ndarray, target: np.ndarray) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    v = np.asarray(target) - np.asarray(position)
    dist = float(np.linalg.norm(v))
    cam.lookat[:] = target
    cam.distance = dist
    cam.azimuth = float(np.degrees(np.arctan2(v[1], v[0])))
    cam.elevation = float(np.degrees(np.arcsin(np.clip(v[2] / dist, -1, 1))))
    return cam


class Imaginer:
    """Renders the silhouettes of one shape. Makes its own EGL context (one per process)."""

    def __init__(self, shape: str, width: int = 320, height: int = 240):
        check_shape(shape)
        if width < 16 or height < 16 or width > 4096 or height > 4096:
            raise ConfigError(f"image size must be within 16..4096 px, got {width}x{height}")
        self.shape = shape
        self.is_object = shape in OBJECTS
        self.scene: Scene = build_scene(
            MANIPULATORS["straight"].name if self.is_object else shape,
            shape if self.is_object else None,
            object_xy=OBJECT_VIEW_XY,
            table=self.is_object,
            image_size=(width, height),
        )
        m = self.scene.model
        self.geoms = self.scene.object_geoms if self.is_object else self.scene.manipulator_geoms
        hidden = np.ones(m.ngeom, bool)
        hidden[self.geoms] = False
        m.geom_rgba[hidden, 3] = 0.0  # MuJoCo draws no geom whose alpha is 0
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as exc:
            raise RenderError(
                f"cannot open an offscreen renderer ({exc}); set MUJOCO_GL=egl and install "
                "Mesa's EGL (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
            ) from None
        self.renderer.enable_segmentation_rendering()
        self.fovy = float(m.vis.global_.fovy)
        self._home_camera = self._camera_at_home()

    def _geom_sphere(self) -> tuple[np.ndarray, float]:
        d, m = self.scene.data, self.scene.model
        centres = d.geom_xpos[self.geoms]
        radius = np.max(np.linalg.norm(centres - centres.mean(0), axis=1) + m.geom_rbound[self.geoms])
        return centres.mean(0), float(radius)

    def _camera_at_home(self) -> tuple[np.ndarray, np.ndarray]:
        """Camera position and target fixed at the home pose; the arm moves under it."""
        self.scene.set_posture()
        centre, radius = self._geom_sphere()
        if self.is_object:
            return centre, centre
        d = self.scene.data
        if manipulator(self.scene.manipulator).is_tool:
            # tool frame: y = normal of the plane of shaft and head, -z = along the shaft
            frame = d.site(self.scene.effector_site).xmat.reshape(3, 3)
            normal = frame[:, 1] if frame[2, 1] > 0 else -frame[:, 1]
            back = frame[:, 2]  # from the tip toward the grip
            a = np.radians(TOOL_VIEW_ANGLE)
            axis = np.sin(a) * normal + np.cos(a) * back
            axis /= np.linalg.norm(axis)
        else:
            # from the robot's eye, which looks down at the hand (neck pitch -30 deg)
            eye = d.body("icub/head").xpos + np.array([-0.06, -0.034, 0.05])
            axis = (eye - centre) / np.linalg.norm(eye - centre)
        fill = FILL if manipulator(self.scene.manipulator).is_tool else HAND_FILL
        dist = radius / np.tan(np.radians(self.fovy) / 2) / fill
        return centre + axis * dist, centre

    def render(self, view: View) -> np.ndarray:
        """The binary mask of one view."""
        sc = self.scene
        if self.is_object:
            x = OBJECT_VIEW_XY[0] + view.object_offset[0]
            y = OBJECT_VIEW_XY[1] + view.object_offset[1]
            sc.place_object(x, y, view.object_yaw)
            centre, radius = self._geom_sphere()
            dist = radius / np.tan(np.radians(self.fovy) / 2) / (FILL * 1.4)
            tilt, az = np.radians(view.camera_tilt), np.radians(view.camera_azimuth)
            offset = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
            cam = _free_camera(centre + offset * dist, centre)
            if view.camera_tilt < 1e-6:
                cam.elevation = -90.0
                cam.azimuth = 180.0  # image up = forward (-x), as from the robot
        else:
            sc.set_posture(arm_deg=view.arm_deg)
            cam = _free_camera(*self._home_camera)
        self.renderer.update_scene(sc.data, camera=cam)
        seg = self.renderer.render()
        return np.isin(seg[..., 0], self.geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))

    def views(self, plan: list[View]) -> Iterator[RenderedView]:
        for view in plan:
            mask = self.render(view)
            try:
                if not mask.any():
                    raise FeatureError("empty silhouette (the shape is out of view)")
                if features.touches_border(mask):
                    raise FeatureError("silhouette clipped by the image border")
                yield RenderedView(self.shape, view.index, mask, features.describe(mask), None)
            except FeatureError as exc:
                yield RenderedView(self.shape, view.index, mask, None, str(exc))

    def close(self) -> None:
        self.renderer.close()


@dataclass
class ImaginationSummary:
    """What :func:`imagine` wrote: good rows, failed views (shape, view, reason), paths."""

    rows: list[dict]
    failures: list[tuple[str, int, str]]
    out_dir: object
    seconds: float


def imagine(
    shapes: list[str],
    n_views: int,
    out_dir,
    size: tuple[int, int] = (320, 240),
    seed: int = 0,
    progress: bool = True,
) -> ImaginationSummary:
    """Render ``n_views`` silhouettes of every shape into ``out_dir``.

    Writes ``<shape>/NNN.png`` (binary masks, 0/255), ``views.parquet`` and ``views.csv``
    (one row per good view), ``view_errors.csv`` when a view failed, and
    ``contact_sheet.png``. Names and sizes are checked before anything renders.
    """
    import time
    from pathlib import Path

    import cv2
    from tqdm import tqdm

    from .dataset import atomic_write_bytes, views_table, write_views
    from .report import contact_sheet

    for shape in shapes:
        check_shape(shape)
    if n_views < 1:
        raise ConfigError(f"--views must be at least 1, got {n_views}")
    out = Path(out_dir)
    start = time.perf_counter()
    rows: list[dict] = []
    failures: list[tuple[str, int, str]] = []
    sheet: dict[str, list] = {}
    bar = tqdm(total=len(shapes) * n_views, unit="view", disable=not progress, desc="imagine")
    for shape in dict.fromkeys(shapes):
        imaginer = Imaginer(shape, *size)
        sheet[shape] = []
        (out / shape).mkdir(parents=True, exist_ok=True)
        for rv in imaginer.views(view_plan(shape, n_views, seed)):
            ok, png = cv2.imencode(".png", rv.mask.astype(np.uint8) * 255)
            atomic_write_bytes(out / shape / f"{rv.view:03d}.png", png.tobytes())
            if rv.error:
                failures.append((shape, rv.view, rv.error))
                sheet[shape].append(None)
            else:
                rows.append({"shape": shape, "view": rv.view, **rv.descriptors})
                sheet[shape].append(rv.mask)
            bar.update(1)
            bar.set_postfix(shape=shape, failed=len(failures))
        imaginer.close()
    bar.close()
    write_views(views_table(rows), out)
    errors_csv = out / "view_errors.csv"
    if failures:
        text = "shape,view,reason\n" + "".join(f"{s},{v},{r}\n" for s, v, r in failures)
        atomic_write_bytes(errors_csv, text.encode())
    else:
        errors_csv.unlink(missing_ok=True)
    contact_sheet(sheet, out / "contact_sheet.png")
    return ImaginationSummary(rows, failures, out, time.perf_counter() - start)
