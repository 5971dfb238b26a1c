"""A synthetic dataset in the published plain-text format (the real one is not shipped
with the tests): write_synthetic_published(), used by the learning, storage and CLI tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

HAND_VIEWS = {"straight": 15, "arched": 15, "bent": 13}
TOOL_VIEWS = {"stick": 13, "hook": 13, "rake": 13}
OBJECT_VIEWS = {"pear": 12, "ylego": 12}
IDS = {"straight": 1, "arched": 2, "bent": 3, "pear": 4, "lemon": 5, "wball": 6, "ylego": 7,
       "hook": 8, "stick": 9, "rake": 10}
ACTIONS = ("tapFromRight", "tapFromLeft", "draw", "push")
# The 12 descriptors per shape: the first five near the published means (docs/reference.md
# section 4); tools placed on the hand that resembles them: the stick beside the straight
# hand, the rake beside the arched hand, the hook in between, so knowledge transfers.
PROTOTYPES = {
    "straight": (0.86, 0.40, 0.53, 0.34, 0.67, 0.20, 0.000, 0.05, 0.000, 0.010, 0.000, 0.000),
    "arched": (0.75, 0.75, 0.51, 0.53, 0.65, 0.12, 0.010, 0.08, 0.010, 0.000, 0.010, 0.000),
    "bent": (0.73, 0.71, 0.49, 0.51, 0.64, 0.13, 0.015, 0.08, 0.012, 0.002, 0.008, 0.001),
    "stick": (0.87, 0.36, 0.52, 0.32, 0.67, 0.21, 0.000, 0.05, 0.000, 0.011, 0.000, 0.000),
    "hook": (0.80, 0.55, 0.51, 0.42, 0.66, 0.16, 0.006, 0.06, 0.005, 0.005, 0.004, 0.000),
    "rake": (0.74, 0.74, 0.50, 0.52, 0.65, 0.12, 0.012, 0.08, 0.011, 0.001, 0.009, 0.000),
    "pear": (0.92, 0.70, 0.80, 0.63, 0.74, 0.09, 0.002, 0.07, 0.003, 0.001, 0.002, 0.000),
    "ylego": (0.92, 0.79, 0.75, 0.63, 0.84, 0.08, 0.000, 0.08, 0.000, 0.000, 0.000, 0.000),
}
SPREAD = np.array([0.02, 0.03, 0.02, 0.02, 0.02, 0.01, 0.002, 0.008, 0.002, 0.002, 0.002, 0.0005])
# (mean dx, sd dx, mean dy, sd dy) [m] per manipulator and action: the real robot's pear
# cells of docs/reference.md section 8. Draw moves the object toward the robot only with the
# arched and bent hands and the rake.
EFFECTS = {
    ("straight", "draw"): (-0.003, 0.008, 0.005, 0.012),
    ("straight", "push"): (-0.080, 0.035, -0.010, 0.037),
    ("straight", "tapFromLeft"): (-0.009, 0.043, 0.123, 0.018),
    ("straight", "tapFromRight"): (-0.038, 0.078, -0.129, 0.023),
    ("arched", "draw"): (0.038, 0.019, 0.022, 0.021),
    ("arched", "push"): (-0.128, 0.031, 0.027, 0.040),
    ("arched", "tapFromLeft"): (0.024, 0.018, 0.086, 0.022),
    ("arched", "tapFromRight"): (0.003, 0.069, -0.096, 0.024),
    ("bent", "draw"): (0.042, 0.048, 0.046, 0.037),
    ("bent", "push"): (-0.095, 0.064, 0.063, 0.052),
    ("bent", "tapFromLeft"): (0.028, 0.022, 0.082, 0.018),
    ("bent", "tapFromRight"): (0.001, 0.034, -0.108, 0.020),
    ("stick", "draw"): (-0.006, 0.012, 0.001, 0.011),
    ("stick", "push"): (-0.116, 0.099, -0.033, 0.060),
    ("stick", "tapFromLeft"): (-0.011, 0.061, 0.084, 0.060),
    ("stick", "tapFromRight"): (0.004, 0.062, -0.131, 0.044),
    ("hook", "draw"): (0.032, 0.176, -0.053, 0.101),
    ("hook", "push"): (-0.104, 0.063, -0.039, 0.071),
    ("hook", "tapFromLeft"): (-0.022, 0.058, 0.078, 0.040),
    ("hook", "tapFromRight"): (0.007, 0.102, -0.137, 0.075),
    ("rake", "draw"): (0.104, 0.027, 0.054, 0.032),
    ("rake", "push"): (-0.072, 0.110, -0.056, 0.146),
    ("rake", "tapFromLeft"): (-0.006, 0.074, 0.073, 0.067),
    ("rake", "tapFromRight"): (0.028, 0.148, -0.126, 0.070),
}


def _desc_lines(rng, views: dict[str, int], trailing: str = "") -> list[str]:
    lines = []
    for shape, n in views.items():
        base = np.asarray(PROTOTYPES[shape])
        for _ in range(n):
            d = base + rng.normal(size=12) * SPREAD
            lines.append(" ".join([str(IDS[shape]), *(f"{v:.6f}" for v in d)]) + trailing)
    return lines


def _eff_lines(rng, manipulators, reps: int) -> list[str]:
    lines = []
    for m in manipulators:
        for o in OBJECT_VIEWS:
            for a in ACTIONS:
                mx, sx, my, sy = EFFECTS[(m, a)]
                for _ in range(reps):
                    x0, y0 = rng.uniform(-0.51, -0.26), rng.uniform(-0.30, -0.02)
                    x1, y1 = x0 + rng.normal(mx, sx), y0 + rng.normal(my, sy)
                    u0, v0 = rng.uniform(100, 220, size=2)
                    lines.append(f"{IDS[m]} {IDS[o]} {a} {x0:.6f} {y0:.6f} {u0:.0f} {v0:.0f} "
                                 f"{x1:.6f} {y1:.6f} {u0 + 3:.0f} {v0 + 2:.0f}")
    return lines


def write_synthetic_published(folder: Path, seed: int = 0, reps: int = 5, tools: bool = True,
                              same_object_views: bool = False) -> Path:
    """A plausible published-format folder: 3 hand postures (15/15/13 views), 2 objects
    (12 views each), 4 actions, ``reps`` trials per cell; with ``tools`` also the tool
    files (3 tools, 13 views; objects re-observed, so with other views unless
    ``same_object_views``; lines ending in a space, as in the published tool file)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    hand_objects = _desc_lines(np.random.default_rng(seed + 100), OBJECT_VIEWS)
    (folder / "cont_desc_noheader.txt").write_text(
        "\n".join(_desc_lines(rng, HAND_VIEWS) + hand_objects) + "\n")
    (folder / "cont_eff_noheader.txt").write_text("\n".join(_eff_lines(rng, HAND_VIEWS, reps)) + "\n")
    if tools:
        tool_objects = (hand_objects if same_object_views
                        else _desc_lines(np.random.default_rng(seed + 200), OBJECT_VIEWS))
        (folder / "tool_cont_desc_noheader.txt").write_text(
            "\n".join(line + " " for line in _desc_lines(rng, TOOL_VIEWS) + tool_objects) + "\n")
        (folder / "tool_cont_eff_noheader.txt").write_text(
            "\n".join(_eff_lines(rng, TOOL_VIEWS, reps)) + "\n")
    return folder
