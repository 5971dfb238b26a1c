"""The silhouettes: offscreen EGL renders of one shape from the left eye, masked, cut and closed.

Every view is what the iCub's left eye camera (``scene.EYE_CAMERA``: iKin's eye chain on
the head, the left camera's intrinsics at 320x240, :mod:`icub_aff_sim.models.eye`) sees,
posed as :mod:`icub_aff_sim.vision.view_plan` says, the head gazing at tools and objects
(:mod:`icub_aff_sim.vision.gaze`). Each view is a binary segmentation mask of the
manipulator (palm and fingers, or the tool where the robot's body does not hide it) or the
object, every other geom hidden. Hands are rendered with an imagination-only thumb
(:data:`IMAGINATION_FINGERS_DEG`), the palm from :data:`HAND_WRIST_CUT_M` past the wrist
(:data:`HAND_WRIST_CUT_BODY`), and with a morphological closing and opening per posture
(:data:`HAND_CLOSING_PX`, :data:`HAND_OPENING_PX`): the mk3 hand's separated, serrated
fingers stand in for the classic hand's smooth CAD fingers (docs/calibration/hands.md).
The acting hand, and the objects and tools of the trials, are not touched.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from ..config import IMAGE_PX
from ..core.errors import ConfigError, FeatureError, RenderError
from ..core.names import MANIPULATORS, OBJECTS, POSTURES
from ..models import eye
from ..models.catalog import ToolCatalog
from ..models.postures import ARM_JOINTS
from ..sim.scene import EYE_CAMERA, ROBOT, TABLE_Z, Scene, build_scene
from . import features
from .gaze import Gaze, gaze_at
from .view_plan import OBJECTS_LYING, View

#: Imagination-only finger joints of the mk3 hand [deg], replacing the acting posture's
#: thumb: opposition 25 and no rotation lay the thumb along the index, as the classic
#: hand's thumb lies in its CAD imagination; the finger adduction stays closed. Chosen
#: against the published hand means; the trials never use these (docs/calibration/hands.md).
IMAGINATION_FINGERS_DEG: dict[str, float] = {
    "l_hand_thumb_rotation_joint": 0.0,
    "l_hand_metacarpus_joint": 25.0,
    "l_hand_index_adduction_joint": 0.0,
}
#: The hand silhouette starts this far from the wrist [m] along the fingers (x of the
#: ``l_hand`` frame, per pixel from a depth render of the same view), on
#: :data:`HAND_WRIST_CUT_BODY` only: it leaves out the mk3 palm's wrist block, which the
#: classic hand's CAD imagination does not show; 0 keeps the whole palm. 30 mm rather than
#: 25 keeps the bent hand's eccentricity off the 0.05 tolerance (docs/calibration/hands.md).
HAND_WRIST_CUT_M = 0.030
#: The body the wrist cut applies to: the palm, which carries the wrist block. The thumb,
#: whose metacarpus lies over the palm's lower part, stays whole: cut with the palm, it
#: leaves a notch in the straight views (docs/calibration/hands.md).
HAND_WRIST_CUT_BODY = "l_hand_palm_link"
#: Diameters of the elliptic closing, then opening, of each posture's hand masks at 240 px
#: image height [px] (scaled with the height): the closing merges the mk3 fingers' gaps
#: into the classic hand's smooth outline. Per posture, as the straight hand's gaps are wide
#: and the bent L and arched claw are real concavities: of the closings that keep the
#: posture's published means within 0.05, the one nearest the real hand views in all 12
#: descriptors; no opening (docs/calibration/hands.md).
HAND_CLOSING_PX: dict[str, int] = {"straight": 21, "arched": 9, "bent": 7}
HAND_OPENING_PX: dict[str, int] = {"straight": 0, "arched": 0, "bent": 0}
#: A tool's silhouette is the tool alone. True adds the fist that holds it: more tool means
#: within one published sd, but the hand-trained network's draw selection then strays from
#: the measured success and its accuracy falls below the action-only baseline
#: (docs/calibration/tools.md).
TOOL_WITH_HAND = False
#: With TOOL_WITH_HAND, the closing of the fist-and-tool mask [px at 240 px height]: a
#: camera segmentation merging fist and shaft into one blob (docs/calibration/tools.md).
TOOL_CLOSING_PX = 0
#: The robot's body (the fist over the handle, the arm) hides the parts of a held tool
#: behind it, as in the eye's camera image the tool was segmented from
#: (docs/calibration/tools.md).
TOOL_OCCLUDED_BY_ROBOT = True
#: Whether the tool's handle (models/props.py GRIP_RADIUS, which the fist closes around)
#: is in its silhouette: "none" (the shaft and head alone), "occluded" (the handle where
#: the fist does not hide it) or "whole" (the handle with the fingers over it, as a
#: brightness segmentation keeps a cream handle and the fingers around it; measured in
#: docs/calibration/tools.md).
TOOL_HANDLE_IN_MASK = "none"
TOOL_HANDLE_CHOICES = ("none", "occluded", "whole")


@dataclass
class RenderedView:
    """One rendered view: its mask and descriptors, or why it could not be described."""

    shape: str
    view: int
    mask: np.ndarray | None
    descriptors: dict[str, float] | None
    error: str | None
    label: str = ""


def _pixels_of(seg: np.ndarray, geoms: np.ndarray) -> np.ndarray:
    """The pixels of a segmentation render that show one of ``geoms``."""
    return np.isin(seg[..., 0], geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))


class Imaginer:
    """Renders the silhouettes of one shape from the left eye. Makes its own EGL context."""

    def __init__(self, shape: str, width: int = 320, height: int = 240,
                 catalog: ToolCatalog | None = None):
        catalog = catalog or ToolCatalog.builtin()
        catalog.check_shape(shape)
        lo, hi = IMAGE_PX
        if not (lo <= width <= hi and lo <= height <= hi):
            raise ConfigError(f"image size must be within {lo}..{hi} px, got {width}x{height}")
        self.shape = shape
        self.is_object = shape in OBJECTS
        self.is_hand = shape in POSTURES
        self.scene: Scene = build_scene(
            MANIPULATORS["straight"].name if self.is_object else shape,
            shape if self.is_object else None,
            table=self.is_object,
            image_size=(width, height),
            catalog=catalog,
        )
        m = self.scene.model
        self.camera = m.camera(EYE_CAMERA).id
        # the eye's vertical field of view at this image height (fy scales with height)
        m.cam_fovy[self.camera] = eye.fovy_deg(height)
        scale = height / eye.EYE_IMAGE_SIZE[1]
        self.closing = round(HAND_CLOSING_PX[shape] * scale) if self.is_hand else 0
        self.opening = round(HAND_OPENING_PX[shape] * scale) if self.is_hand else 0
        if not (self.is_hand or self.is_object) and TOOL_WITH_HAND:
            self.closing = round(TOOL_CLOSING_PX * scale)
        self._cam_pos0 = m.cam_pos[self.camera].copy()
        self._cam_rot0 = np.zeros(9)
        mujoco.mju_quat2Mat(self._cam_rot0, m.cam_quat[self.camera])
        self._cam_rot0 = self._cam_rot0.reshape(3, 3)
        if self.is_object:
            self.geoms = self.scene.object_silhouette_geoms
        elif self.is_hand or not TOOL_WITH_HAND:
            self.geoms = self.scene.manipulator_geoms
        else:
            self.geoms = np.concatenate([self.scene.tool_geoms, self.scene.hand_geoms])
        # the tool's handle (group 3, in no scene's geoms) when the silhouette keeps it
        handle = [g for g in range(m.ngeom) if m.geom(g).name.endswith("/handle")
                  and m.geom_bodyid[g] in set(m.geom_bodyid[self.scene.tool_geoms])]
        self.handle = np.array(handle if not (self.is_hand or self.is_object)
                               and TOOL_HANDLE_IN_MASK != "none" else [], dtype=int)
        # the eye gazes at the tool as without its handle: the handle changes what the
        # silhouette keeps, not where the head looks
        self._gaze_geoms = self.geoms
        if len(self.handle):
            self.geoms = np.concatenate([self.geoms, self.handle])
        hidden = np.ones(m.ngeom, bool)
        hidden[self.geoms] = False
        if not (self.is_hand or self.is_object) and TOOL_OCCLUDED_BY_ROBOT:
            # the robot's own visual geoms stay drawn, in front of the tool where they are
            # (the fist over the handle), but are not part of the silhouette
            hidden[(m.geom_group == 2) & np.isin(m.geom_bodyid, self._robot_bodies())] = False
        m.geom_rgba[hidden, 3] = 0.0  # MuJoCo draws no geom whose alpha is 0
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as exc:
            raise RenderError(
                f"cannot open an offscreen renderer ({exc}); set MUJOCO_GL=egl and install "
                "Mesa's EGL (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri)"
            ) from None
        self.renderer.enable_segmentation_rendering()
        self._options = mujoco.MjvOption()
        if len(self.handle):
            self._options.geomgroup[3] = 1  # the handle's group; every other geom of it is hidden
        self._robot_visual = np.flatnonzero(~hidden & ~np.isin(np.arange(m.ngeom), self.geoms))
        self._controller = None

    def _robot_bodies(self) -> np.ndarray:
        m = self.scene.model
        return np.array([b for b in range(m.nbody) if m.body(b).name.startswith(ROBOT)])

    def arm_deg(self, view: View) -> tuple[float, ...]:
        """The arm joints of ``view`` [deg]: its own, or for a held tool the trials' IK
        solution that brings the tool's working point to ``view.effector_xyz``."""
        if view.effector_xyz is None:
            return view.arm_deg
        from ..sim.control import CartesianController
        from ..sim.frames import tool_rotation

        sc = self.scene
        sc.set_posture()
        if self._controller is None:
            self._controller = CartesianController(sc, rotation=tool_rotation())
        self._controller.reset()
        self._controller.settle(view.effector_xyz, iterations=60)
        q = self._controller.reference_angles()
        return tuple(float(np.degrees(q[j])) for j in ARM_JOINTS)

    def _centre(self) -> np.ndarray:
        d, m = self.scene.data, self.scene.model
        w = m.geom_rbound[self._gaze_geoms] + 1e-9
        return (d.geom_xpos[self._gaze_geoms] * w[:, None]).sum(0) / w.sum()

    def _set_eye_tilt(self, tilt_deg: float) -> None:
        """Turn the eye camera on the head by the eyes' tilt (iKin's eye chain)."""
        m = self.scene.model
        flip = np.diag([1.0, -1.0, -1.0])  # iKin eye frame <-> MuJoCo camera frame
        e0 = eye.left_eye_pose(eyes_deg=(0.0, 0.0, 0.0))
        e1 = eye.left_eye_pose(eyes_deg=(tilt_deg, 0.0, 0.0))
        delta = np.linalg.inv(e0) @ e1  # the eye's motion, in its own frame
        rot = self._cam_rot0 @ flip @ delta[:3, :3] @ flip
        m.cam_pos[self.camera] = self._cam_pos0 + self._cam_rot0 @ flip @ delta[:3, 3]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.reshape(-1))
        m.cam_quat[self.camera] = quat

    def pose(self, view: View) -> Gaze:
        """Put the scene at ``view``, the head at the logged joints (hands) or gazing at
        the shape (tools, objects); returns the head joints used."""
        sc = self.scene
        arm = self.arm_deg(view)
        sc.set_posture(arm_deg=arm, neck_deg=eye.LOGGED_NECK_DEG)
        if self.is_object:
            self._place_object(view)
        gaze = Gaze(eye.LOGGED_NECK_DEG) if self.is_hand else gaze_at(self._centre())
        self._set_eye_tilt(gaze.tilt_deg)
        sc.set_posture(arm_deg=arm, neck_deg=gaze.neck_deg)
        if self.is_hand:
            sc.set_joint_targets({j: np.radians(v) for j, v in IMAGINATION_FINGERS_DEG.items()})
        if self.is_object:
            self._place_object(view)
        else:
            mujoco.mj_forward(sc.model, sc.data)
        return gaze

    def _place_object(self, view: View) -> None:
        """The object on the table at the view's place and yaw; lying on its side when
        :data:`OBJECTS_LYING` says so (its axis horizontal, its widest section on the table)."""
        sc = self.scene
        sc.place_object(*view.object_xy, view.object_yaw)
        if self.shape not in OBJECTS_LYING:
            return
        adr = sc.object_qpos_adr()
        yaw = np.array([np.cos(view.object_yaw / 2), 0.0, 0.0, np.sin(view.object_yaw / 2)])
        side = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0])  # 90 deg about x
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, yaw, side)
        sc.data.qpos[adr + 2] = TABLE_Z + OBJECTS_LYING[self.shape]
        sc.data.qpos[adr + 3 : adr + 7] = quat
        mujoco.mj_forward(sc.model, sc.data)

    def render(self, view: View) -> np.ndarray:
        """The binary mask of one view, as the left eye sees it."""
        self.pose(view)
        seg = self._segmentation()
        mask = _pixels_of(seg, self.geoms)
        if len(self.handle) and TOOL_HANDLE_IN_MASK == "whole":
            mask |= _pixels_of(self._segmentation(robot=False), self.handle)  # the fingers over it kept
        if self.is_hand and HAND_WRIST_CUT_M > 0 and mask.any():
            palm = mask & np.isin(seg[..., 0], self._cut_geoms())
            mask &= ~(palm & (self._hand_x() < HAND_WRIST_CUT_M))
        return self.smooth(mask)

    def _segmentation(self, robot: bool = True) -> np.ndarray:
        """A segmentation render of the current pose; without ``robot``, the robot's body
        is not drawn in front of the silhouette's geoms."""
        m = self.scene.model
        alpha = m.geom_rgba[self._robot_visual, 3].copy()
        if not robot:
            m.geom_rgba[self._robot_visual, 3] = 0.0
        try:
            self.renderer.update_scene(self.scene.data, camera=self.camera,
                                       scene_option=self._options)
            seg = self.renderer.render()
        finally:
            m.geom_rgba[self._robot_visual, 3] = alpha
        return seg

    def _cut_geoms(self) -> np.ndarray:
        """The silhouette's geoms the wrist cut applies to (:data:`HAND_WRIST_CUT_BODY`)."""
        m = self.scene.model
        body = m.body(f"{ROBOT}{HAND_WRIST_CUT_BODY}").id
        return self.geoms[m.geom_bodyid[self.geoms] == body]

    def _hand_x(self) -> np.ndarray:
        """Per pixel, how far along the fingers from the wrist its surface point is [m]
        (x in the ``l_hand`` frame), from a depth render of the current view."""
        r, m, d = self.renderer, self.scene.model, self.scene.data
        r.disable_segmentation_rendering()
        r.enable_depth_rendering()
        try:
            r.update_scene(d, camera=self.camera)
            depth = r.render()
        finally:
            r.disable_depth_rendering()
            r.enable_segmentation_rendering()
        h, w = depth.shape
        f = h / 2.0 / np.tan(np.radians(m.cam_fovy[self.camera]) / 2.0)
        u = (np.arange(w) + 0.5 - w / 2.0) / f
        v = -(np.arange(h) + 0.5 - h / 2.0) / f
        # the camera frame (MuJoCo: looking along -z, +y up) to the root frame, then l_hand
        cam = np.stack([u[None, :] * depth, v[:, None] * depth, -depth], axis=-1)
        world = cam @ d.cam_xmat[self.camera].reshape(3, 3).T + d.cam_xpos[self.camera]
        hand = m.body(f"{ROBOT}l_hand").id
        return (world - d.xpos[hand]) @ d.xmat[hand].reshape(3, 3)[:, 0]

    def smooth(self, mask: np.ndarray) -> np.ndarray:
        """The posture's closing and opening (:data:`HAND_CLOSING_PX`, :data:`HAND_OPENING_PX`), a
        fist-held tool's closing (:data:`TOOL_CLOSING_PX`); other shapes as they are."""
        if not mask.any():
            return mask
        pad = max(self.closing, self.opening)
        # padded, so that the closing's erosion does not take the image border for the
        # silhouette (OpenCV's default border would glue a near-border hand to the edge)
        out = cv2.copyMakeBorder(mask.astype(np.uint8), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0)
        for size, op in ((self.closing, cv2.MORPH_CLOSE), (self.opening, cv2.MORPH_OPEN)):
            if size > 1:
                out = cv2.morphologyEx(out, op, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
        return out[pad:pad + mask.shape[0], pad:pad + mask.shape[1]] > 0

    def views(self, plan: list[View]) -> Iterator[RenderedView]:
        for view in plan:
            mask = self.render(view)
            try:
                if not mask.any():
                    raise FeatureError("empty silhouette (the shape is out of view)")
                if features.touches_border(mask):
                    raise FeatureError("silhouette clipped by the image border")
                yield RenderedView(self.shape, view.index, mask, features.describe(mask), None, view.label)
            except FeatureError as exc:
                yield RenderedView(self.shape, view.index, mask, None, str(exc), view.label)

    def close(self) -> None:
        self.renderer.close()



__all__ = [
    "IMAGINATION_FINGERS_DEG", "HAND_WRIST_CUT_M", "HAND_WRIST_CUT_BODY", "HAND_CLOSING_PX",
    "HAND_OPENING_PX", "TOOL_WITH_HAND", "TOOL_CLOSING_PX", "TOOL_OCCLUDED_BY_ROBOT", "TOOL_HANDLE_IN_MASK", "TOOL_HANDLE_CHOICES",
    "RenderedView",
    "Imaginer",
]
