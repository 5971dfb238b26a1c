"""The arm poses of the tool views held toward the eye (``view_plan.TOOL_TOWARD_EYE_POSES``).

A seeded search in the arm's joint space: left arm joints drawn uniformly within the
model's ranges, the head at the logged joints, kept when the held stick's shaft points
within ``view_plan.TOOL_TOWARD_EYE_DEG`` of the left eye
(``view_plan.tool_line_of_sight``), no part of it nearer the eye than
``view_plan.TOOL_EYE_CLEARANCE_M``, and each of stick, rake and hook then rendered
whole (in the image, not clipped by its border) with the head gazing at it; with
``--left-or-below``, only poses whose working end is seen left of the fist or below it;
with ``--clear-of-body``, only poses where no tool reaches into the robot's body
(``view_plan.tool_in_robot``) and each tool, also where the body hides it, lies whole
in the image (the constant: ``--left-or-below --clear-of-body --count 12``, seeds 2017
then 2018; without ``--clear-of-body`` 20 of 24 poses held the tool through the chest);
with ``--min-visible F``, only poses that leave at least F
of each tool's silhouette visible behind the robot's body (not used for the constant: at
0.7 the search ran over 30 min without finishing). The poses
are chosen by these geometric criteria only, never by their descriptors. Prints the
poses as the constant's Python source, and the search's yield.

    python tools/tool_view_poses.py [--count N] [--seed S] [--left-or-below] [--clear-of-body]
                                         [--min-visible F]

(about 2 min; 16 min with --left-or-below; with both, 23-27 min per 12 poses)
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from icub_aff_sim.models.postures import ARM_JOINTS  # noqa: E402
from icub_aff_sim.sim.scene import ROBOT  # noqa: E402
from icub_aff_sim.vision import features, silhouette  # noqa: E402
from icub_aff_sim.vision.view_plan import (  # noqa: E402
    TOOL_EYE_CLEARANCE_M,
    TOOL_TOWARD_EYE_DEG,
    TOOL_TOWARD_EYE_POSES_FILE,
    View,
    tool_in_robot,
    tool_line_of_sight,
)

TOOLS = ("stick", "rake", "hook")


def left_or_below(imaginer: silhouette.Imaginer) -> bool:
    """Whether, in the view just rendered, the tool's working end is seen left of its
    fist end (shaft across the image) or below it (shaft up and down)."""
    sc = imaginer.scene
    m, d = sc.model, sc.data
    rot, pos = d.cam_xmat[imaginer.camera].reshape(3, 3), d.cam_xpos[imaginer.camera]

    def image(p):  # MuJoCo camera: looking along -z, +x right, +y up
        c = rot.T @ (p - pos)
        return c[:2] / -c[2]

    dx, dy = image(d.site(sc.effector_site).xpos) - image(d.xpos[m.body(f"{ROBOT}stick/tool").id])
    return dx < 0 if abs(dx) > abs(dy) else dy < 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=24)
    ap.add_argument("--seed", type=int, default=2017)
    ap.add_argument("--min-visible", type=float, default=0.0,
                    help="least share of each tool's silhouette the robot's body must leave visible")
    ap.add_argument("--clear-of-body", action="store_true",
                    help="keep only poses where no tool reaches into the robot's body "
                         "(view_plan.tool_in_robot) and each tool is whole in the image even where the body hides it")
    ap.add_argument("--left-or-below", action="store_true",
                    help="keep only poses whose working end is seen left of the fist when the shaft runs "
                         "across the image, below it when it runs up and down")
    args = ap.parse_args()
    imaginers = {t: silhouette.Imaginer(t) for t in TOOLS}
    silhouette.TOOL_OCCLUDED_BY_ROBOT = False
    bare = {t: silhouette.Imaginer(t) for t in TOOLS}  # the whole tool, for the share the body hides
    silhouette.TOOL_OCCLUDED_BY_ROBOT = True
    stick = imaginers["stick"].scene
    m = stick.model
    ids = [m.joint(ROBOT + j).id for j in ARM_JOINTS]
    lo, hi = np.degrees(m.jnt_range[ids, 0]), np.degrees(m.jnt_range[ids, 1])
    rng = np.random.default_rng(args.seed)
    kept, drawn, aimed, start = [], 0, 0, time.perf_counter()
    try:
        while len(kept) < args.count:
            q = tuple(float(round(v, 1)) for v in rng.uniform(lo, hi))
            drawn += 1
            angle, near = tool_line_of_sight(stick, q)
            if angle > TOOL_TOWARD_EYE_DEG or near < TOOL_EYE_CLEARANCE_M:
                continue
            aimed += 1
            view = View(index=0, arm_deg=q, label="toward the eye")
            seen = []
            for t in TOOLS:  # the stick first: most poses fail on it already
                rv = next(imaginers[t].views([view]))
                if rv.error is not None or (t == "stick" and args.left_or_below
                                            and not left_or_below(imaginers["stick"])):
                    break
                if args.clear_of_body and (tool_in_robot(imaginers[t].scene) > 0
                                           or features.touches_border(bare[t].render(view))):
                    break
                if args.min_visible > 0:
                    seen.append(rv.mask.sum() / max(1, bare[t].render(view).sum()))
                    if seen[-1] < args.min_visible:
                        break
            else:
                kept.append((q, angle, near, min(seen, default=float("nan"))))
                print(f"# kept {len(kept)} after {drawn} drawn, {aimed} aimed, "
                      f"{time.perf_counter() - start:.0f} s: ({', '.join(f'{v:g}' for v in q)}),  "
                      f"# {angle:.1f} deg, {near:.2f} m", flush=True)
    finally:
        for imaginer in (*imaginers.values(), *bare.values()):
            imaginer.close()
    print(f"# {drawn} poses drawn, {aimed} aimed at the eye, {len(kept)} kept "
          f"({time.perf_counter() - start:.0f} s)")
    print(f"# the rows of src/icub_aff_sim/data/{TOOL_TOWARD_EYE_POSES_FILE} "
          "(view_plan.TOOL_TOWARD_EYE_POSES):")
    print(",".join(ARM_JOINTS) + ",shaft_to_eye_deg,nearest_m")
    for q, angle, near, visible in kept:
        seen = "" if np.isnan(visible) else f"  # {visible:.2f} seen"
        print(",".join(f"{v:g}" for v in q) + f",{angle:.1f},{near:.2f}{seen}")


if __name__ == "__main__":
    main()
