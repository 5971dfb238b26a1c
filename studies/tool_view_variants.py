"""Tool views: which way of seeing the held tools matches the real robot's silhouettes?

The real stick's, rake's and hook's descriptors (section 4 of docs/reference.md) come from the
2016 iCub tool dataset's camera segmentations. Ours are renders from the left eye. This
script renders the published number of views (13) of each tool under each variant
below, at the paper's seed, and prints per tool the means of the five shape descriptors
with their distance in published sd, and the count within 1 sd (of 15 per variant):

- default: the tool views of ``view_plan.view_plan`` (held over the trials' tool
  region, or up toward the eye: ``TOOL_OVER_TABLE_SHARE``, ``TOOL_TOWARD_EYE_POSES``),
  alone in the mask, behind the robot's body (``silhouette.TOOL_OCCLUDED_BY_ROBOT``);
- closing N: the same mask closed by an N px disc;
- with hand, closing N: the fist in the silhouette (``TOOL_WITH_HAND``), closed by N px
  (``TOOL_CLOSING_PX``: the camera segmentation merging fist and shaft);
- lying: the tool lying flat on the table, at seeded places (hand region x -0.55..-0.35,
  y -0.30..-0.05, or the far table x -1.0..-0.6) and seeded yaws, the head gazing at it.

Then, for scale, the descriptors of a drawn triangle and trapezoid: the real stick's
silhouettes are wedges about 1:4 (squareness 0.54 +- 0.03, nu30 up to 0.3).
Run: ``python studies/tool_view_variants.py`` (about 30 s; no arguments). Findings:
docs/calibration/.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from icub_aff_sim.analysis.fidelity import SHAPE_DESCRIPTORS, published_descriptors  # noqa: E402
from icub_aff_sim.models import eye  # noqa: E402
from icub_aff_sim.models.postures import ARM_HOME_DEG  # noqa: E402
from icub_aff_sim.sim.scene import ROBOT, TABLE_Z  # noqa: E402
from icub_aff_sim.vision import features, silhouette  # noqa: E402
from icub_aff_sim.vision.view_plan import View, published_view_count, view_plan  # noqa: E402

TOOLS = ("stick", "rake", "hook")
SEED = 2017  # experiments/paper.toml
PUBLISHED = published_descriptors()


class LyingTool(silhouette.Imaginer):
    """The tool lying flat on the table (its bar or tip in the table plane), the arm at
    the imagination pose, the head gazing at the tool's middle (``Imaginer.pose``)."""

    region = (-0.55, -0.35, -0.30, -0.05)

    def pose(self, view):
        sc = self.scene
        m, d = sc.model, sc.data
        sc.set_posture(arm_deg=ARM_HOME_DEG, neck_deg=eye.LOGGED_NECK_DEG)
        mujoco.mj_forward(m, d)
        body = m.body(f"{ROBOT}{self.shape}/tool").id
        parent = m.body_parentid[body]
        rng = np.random.default_rng([SEED, view.index])
        x, y = rng.uniform(*self.region[:2]), rng.uniform(*self.region[2:])
        yaw = rng.uniform(0.0, 2 * np.pi)
        c, s = np.cos(yaw), np.sin(yaw)
        z_axis = -np.array([c, s, 0.0])  # the shaft runs along the tool frame's -z
        y_axis = np.array([0.0, 0.0, 1.0])
        rot = np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
        grip = np.array([x, y, TABLE_Z + 0.012]) - 0.13 * np.array([c, s, 0.0])
        rp, pp = d.xmat[parent].reshape(3, 3), d.xpos[parent]
        m.body_pos[body] = rp.T @ (grip - pp)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (rp.T @ rot).reshape(-1))
        m.body_quat[body] = quat
        # then the imagination's own pose: the arm at view.arm_deg (the home pose, as here),
        # the head gazing at the middle of the tool's geoms, the eye tilted with it
        return super().pose(view)


def describe_views(shape: str, closing: int = 0, with_hand: bool = False, lying=None) -> list[dict]:
    silhouette.TOOL_WITH_HAND = with_hand
    silhouette.TOOL_OCCLUDED_BY_ROBOT = lying is None
    if lying is None:
        imaginer = silhouette.Imaginer(shape)
        plan = view_plan(shape, "published", SEED)
    else:
        LyingTool.region = lying
        imaginer = LyingTool(shape)
        plan = [View(index=i, label="lying") for i in range(published_view_count(shape))]
    imaginer.closing = closing
    try:
        return [rv.descriptors for rv in imaginer.views(plan) if rv.error is None]
    finally:
        imaginer.close()


def line(shape: str, rows: list[dict]) -> tuple[int, str]:
    within, parts = 0, []
    for d in SHAPE_DESCRIPTORS:
        p = PUBLISHED[(shape, d)]
        mean = float(np.mean([r[d] for r in rows]))
        z = (mean - p.mean) / p.sd
        within += abs(z) <= 1.0
        parts.append(f"{d[:4]} {mean:.3f} ({z:+.1f})")
    return within, f"  {shape:<6} {within}/5  " + "  ".join(parts)


def polygon(points) -> np.ndarray:
    mask = np.zeros((240, 320), np.uint8)
    cv2.fillPoly(mask, [np.array(points, np.int32)], 1)
    return mask > 0


def main() -> None:
    argparse.ArgumentParser(description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    defaults = (silhouette.TOOL_WITH_HAND, silhouette.TOOL_OCCLUDED_BY_ROBOT)
    variants = [("default (tool alone, behind the robot's body)", {}),
                ("tool alone, closing 15 px", {"closing": 15}),
                ("tool alone, closing 31 px", {"closing": 31}),
                ("with hand, no closing", {"with_hand": True}),
                ("with hand, closing 15 px", {"with_hand": True, "closing": 15}),
                ("with hand, closing 31 px", {"with_hand": True, "closing": 31}),
                ("with hand, closing 61 px", {"with_hand": True, "closing": 61}),
                ("with hand, closing 121 px", {"with_hand": True, "closing": 121}),
                ("lying on the table, hand region", {"lying": (-0.55, -0.35, -0.30, -0.05)}),
                ("lying on the table, far table", {"lying": (-1.0, -0.6, -0.30, 0.0)})]
    try:
        for name, kw in variants:
            total, lines = 0, []
            for shape in TOOLS:
                n, text = line(shape, describe_views(shape, **kw))
                total += n
                lines.append(text)
            print(f"{name}: {total} of 15 tool means within 1 published sd")
            print("\n".join(lines), flush=True)
    finally:
        silhouette.TOOL_WITH_HAND, silhouette.TOOL_OCCLUDED_BY_ROBOT = defaults
    print("drawn shapes (120 px long, centred), for scale:")
    for name, pts in [("triangle 1:4", [(100, 105), (100, 135), (220, 120)]),
                      ("trapezoid 100 px, ends 30 and 4 px", [(110, 105), (110, 135), (210, 122), (210, 118)])]:
        d = features.describe(polygon(pts))
        print(f"  {name}: " + "  ".join(f"{k[:4]} {d[k]:.3f}" for k in (*SHAPE_DESCRIPTORS, "nu30")))
    print("  real stick means: " + "  ".join(f"{d[:4]} {PUBLISHED[('stick', d)].mean:.3f}"
                                             for d in SHAPE_DESCRIPTORS))


if __name__ == "__main__":
    main()
