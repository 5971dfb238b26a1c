"""Where the arm reaches with a held tool, by the tool's yaw: a map over the robot's tool region.

The actions hold a tool at ``frames.tool_rotation(yaw)`` (60 deg: the shaft forward
and 30 deg inward). The robot's own tool trials put the objects at x -0.69..-0.45 m and
y -0.25..+0.18 m (5th-95th percentiles of the published ``tool_exp.txt``), further out
and further right than the campaigns' ``tool_region``. For each yaw this prints a grid
over that region (rows: x; columns: y, from the robot's left to its right): ``#`` where
the IK settles the tool's working point onto a tap's three waypoints (above the approach,
the approach 5 cm to the object's right, the roll's end 7 cm to its left, at the stick's
plan height) from the home posture, ``.`` where it does not; then the share reached.

Run: ``PYTHONPATH=src MUJOCO_GL=egl python studies/tool_reach.py [--tool T] [--yaw DEG ...]``;
about 0.2 s a yaw. Findings: docs/calibration/contacts.md, "The robot's tool region".
"""

from __future__ import annotations

import argparse

import numpy as np

from _runs import run_study
from icub_aff_sim.core.names import TOOLS
from icub_aff_sim.sim.actions import TOOL_Z_SHIFT
from icub_aff_sim.sim.control import CartesianController
from icub_aff_sim.sim.frames import tool_rotation
from icub_aff_sim.sim.reach import first_unreachable
from icub_aff_sim.sim.scene import TABLE_Z, build_scene

#: The grid over the robot's tool region [m]: 5 x 9 points.
XS = np.linspace(-0.66, -0.46, 5)
YS = np.linspace(-0.24, 0.16, 9)
#: A tap from the right's waypoints relative to the object: above the approach point,
#: the approach point, the roll's end (docs/reference.md section 3) [m].
TAP = ((0.05, 0.09), (0.05, 0.04), (-0.07, 0.04))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tool", choices=sorted(TOOLS), default="stick")
    parser.add_argument("--yaw", type=float, nargs="+", default=[0, 15, 30, 45, 60, 75, 90],
                        metavar="DEG", help="tool yaws to map (default: 0 to 90 by 15)")
    args = parser.parse_args()
    if any(not -180 <= y <= 180 for y in args.yaw):
        parser.error("--yaw: each yaw is an angle in [-180, 180] deg")
    scene = build_scene(args.tool, "pear")
    z = TABLE_Z + TOOL_Z_SHIFT.get(args.tool, 0.0)
    print(f"{args.tool}: columns y {YS[0]:+.2f} .. {YS[-1]:+.2f} m, rows x {XS[0]:+.2f} .. {XS[-1]:+.2f} m")
    for yaw in args.yaw:
        ctl = CartesianController(scene, rotation=tool_rotation(yaw))
        reached = []
        for x in XS:
            row = []
            for y in YS:
                scene.set_posture()
                ctl.reset()
                row.append(not first_unreachable(ctl, [(x, y + dy, z + dz) for dy, dz in TAP]))
            reached += row
            print(f"  yaw {yaw:5.1f}  x {x:+.2f}  " + "".join("#" if r else "." for r in row))
        print(f"yaw {yaw:.1f} deg: {np.mean(reached):.2f} of the {len(reached)} points reached")


if __name__ == "__main__":
    run_study(main, "tool_reach.py")
