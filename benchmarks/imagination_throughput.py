"""Imagination throughput: silhouettes per second, against bare segmentation rendering.

Measures, side by side in one run and on the same scenes and viewpoints:

- bare: pose the scene (arm, object, the head's gaze, a held tool's IK), update the
  scene, render the segmentation from the left eye (hands: and the depth their wrist
  cut reads);
- full: the same plus mask extraction (and the hands' closing), the 13 descriptors,
  PNG encoding and the atomic write of the silhouette (what ``icub-aff-sim imagine``
  does per view).

Prints silhouettes/s for both, the share of the full time spent beyond rendering
(aim: under 25 %), and the wall time of ``imagine`` of the 10 shapes with the
published views (aim: under 60 s on 2 cores), scene building included.
Run: ``python benchmarks/imagination_throughput.py [--views published|N] [--repeats N]``.
About 1 min with the published views and 3 repeats on 2 cores; ``--views 1 --repeats 1``
checks it runs in about 20 s (the final ``imagine`` always renders the published views).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from icub_aff_sim.core.io import atomic_write_bytes  # noqa: E402
from icub_aff_sim.pipeline.imagine import imagine  # noqa: E402
from icub_aff_sim.vision import (
    features,  # noqa: E402
    silhouette,
)
from icub_aff_sim.vision.silhouette import Imaginer  # noqa: E402
from icub_aff_sim.vision.view_plan import view_plan  # noqa: E402

SHAPES = ["straight", "arched", "bent", "stick", "rake", "hook", "pear", "ylego", "lemon", "wball"]


def bare_render(im: Imaginer, view) -> None:
    """Pose (with the gaze and, for tools, the IK) + segmentation render from the eye,
    and for hands the depth render their wrist cut reads, nothing else
    (Imaginer.render without the mask, the cut's arithmetic and the closing)."""
    im.pose(view)
    im.renderer.update_scene(im.scene.data, camera=im.camera)
    im.renderer.render()
    if im.is_hand and silhouette.HAND_WRIST_CUT_M > 0:
        im.renderer.disable_segmentation_rendering()
        im.renderer.enable_depth_rendering()
        im.renderer.update_scene(im.scene.data, camera=im.camera)
        im.renderer.render()
        im.renderer.disable_depth_rendering()
        im.renderer.enable_segmentation_rendering()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--views", default="published")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    out = Path(tempfile.mkdtemp(prefix="imagine-bench-"))
    bare_t = full_t = 0.0
    n = 0
    for shape in SHAPES:
        im = Imaginer(shape)
        views = args.views if args.views == "published" else int(args.views)
        plan = view_plan(shape, views, seed=0)
        bare_render(im, plan[0])  # warm up the context
        for _ in range(args.repeats):
            t = time.perf_counter()
            for view in plan:
                bare_render(im, view)
            bare_t += time.perf_counter() - t
            t = time.perf_counter()
            for view in plan:
                mask = im.render(view)
                if mask.any() and not features.touches_border(mask):
                    features.describe(mask)
                _, png = cv2.imencode(".png", mask.astype(np.uint8) * 255)
                atomic_write_bytes(out / f"{shape}_{view.index:03d}.png", png.tobytes())
            full_t += time.perf_counter() - t
            n += len(plan)
        im.close()
    print(f"machine: {os.cpu_count()} CPUs, MUJOCO_GL={os.environ['MUJOCO_GL']}, 320x240 px")
    print(f"views measured:              {n} ({len(SHAPES)} shapes, {args.views} views, x {args.repeats})")
    print(f"bare segmentation rendering: {n / bare_t:8.1f} silhouettes/s")
    print(f"imagination (full):          {n / full_t:8.1f} silhouettes/s")
    print(f"beyond rendering (descriptors, mask, PNG, I/O): "
          f"{100 * (full_t - bare_t) / full_t:.1f} % of the full time (aim < 25 %)")
    t = time.perf_counter()
    result = imagine(SHAPES, "published", progress=False)
    print(f"imagine of the {len(SHAPES)} shapes, published views ({len(result.views)} views, "
          f"scenes included): {time.perf_counter() - t:.1f} s (aim < 60 s)")


if __name__ == "__main__":
    main()
