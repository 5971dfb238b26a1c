"""A run's tool family: tools the robot never saw, generated from ``[tool_family]``.

The generator draws each candidate's parameters (head kind, shaft length, head length,
head angle, rake blade drop, radius) from a ``numpy.random.Generator`` seeded with the
family's seed, always in the same order, so the same config gives the same tools and
byte-identical MJCF. A candidate whose head would hit the hand at the grasp, or that
cannot be used over the table (the hand would meet the table where the tool skims it,
or the plans would need the effector below the safety floor), is rejected with the
reason; the first ``count`` accepted candidates are the family, named ``<prefix>-NNN``.

Where tools live: ``RUN/assets/tools/<name>.xml`` and the parameter table
``RUN/assets/tools/family.csv`` (every candidate, accepted or rejected, with its reason),
written by :func:`write_family`, never into the repository. The run's
models/catalog.ToolCatalog reads them back: scenes load the models from the run, and the
action plans take each tool's own height and draw clearance.

Geometry. A tool's frame is the hand's ``tool_mount`` (props.py). During the actions
the controller holds the tool at ``frames.tool_rotation()``: tool x -> world
(-0.5, -0.87, 0), tool y -> world down, tool z -> world (0.87, -0.5, 0). The hand is
a set of oriented boxes in the tool frame (the bounding boxes of its collision geoms
from the forearm on, at the grasp posture), measured once per process from the model.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import numpy as np

from ..config import ToolFamilyConfig
from ..core.errors import ConfigError, ToolGeometryError
from ..models.catalog import COLUMNS, PARAMETERS, ToolCatalog
from ..models.props import ToolSpec, angled_tip, tool_xml
from ..storage.rundir import ToolsDir, as_run
from .frames import tool_rotation

#: The table of a family's candidates, in its folder (rundir.ToolsDir.table).
FAMILY_FILE = ToolsDir(Path()).table.name
#: Candidates drawn at most, per tool wanted, before the generator gives up.
MAX_CANDIDATES_PER_TOOL = 20
#: Clearance between a head and the hand's boxes [m].
HAND_MARGIN = 0.005
#: How far the hand's boxes may reach below the table top where the tool skims it [m].
#: The boxes are loose (a mesh's bounding box), and the hand already brushes the table
#: in the built-in tools' draws: by the boxes the stick's hand reaches 2.1 cm below it,
#: the rake's 0.6 cm. A tool that would put the hand lower is refused.
HAND_BELOW_TABLE = 0.025
#: Density of a generated tool [kg/m^3] (the built-in stick: 0.08 kg, about 800).
DENSITY = 800.0
#: Height of the effector above the table at the draw approach, less the tool's depth
#: below it (actions.py: the draw approach is 3 cm above the object's reference point
#: plus the tool's z shift; the built-in tools' shifts make this 5 mm).
_APPROACH_HEIGHT = 0.03
_SKIM = 0.005
#: The tools' safety floor above the table [m] (actions.TOOL_SAFETY.z_min - TABLE_Z).
_SAFETY_FLOOR = 0.01
_COLOURS = ("0.75 0.35 0.35 1", "0.35 0.6 0.75 1", "0.6 0.5 0.25 1", "0.45 0.65 0.4 1",
            "0.6 0.4 0.7 1", "0.8 0.55 0.3 1")


@dataclass(frozen=True)
class FamilyTool:
    """One candidate: its spec, the plan offsets it needs [m], and why it was rejected
    ("" when accepted; then ``name`` is ``<prefix>-NNN``)."""

    candidate: int
    name: str
    spec: ToolSpec
    z_shift: float = 0.0
    draw_clearance: float = 0.0
    reason: str = ""

    @property
    def accepted(self) -> bool:
        return not self.reason

    def parameters(self) -> dict:
        s = self.spec
        return {"head": s.head, "shaft_length": s.shaft_length, "head_length": s.head_length,
                "head_angle": s.head_angle, "blade_drop": s.head_drop, "radius": s.radius,
                "mass": s.mass}


@dataclass(frozen=True)
class ToolFamily:
    config: ToolFamilyConfig
    candidates: tuple[FamilyTool, ...]

    @property
    def tools(self) -> tuple[FamilyTool, ...]:
        return tuple(t for t in self.candidates if t.accepted)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tools)

    @property
    def rejected(self) -> tuple[FamilyTool, ...]:
        return tuple(t for t in self.candidates if not t.accepted)

    def xml(self, tool: FamilyTool) -> str:
        c = self.config
        return tool_xml(tool.spec, origin=f"icub_aff_sim.sim.tool_family from [tool_family] seed {c.seed}, "
                        f"candidate {tool.candidate}")


# --- geometry ------------------------------------------------------------------------


def _capsule(a, b, r) -> tuple[np.ndarray, float]:
    """Points along a capsule's axis (every 2 mm) and its radius."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / 0.002)) + 1)
    return a + np.linspace(0.0, 1.0, n)[:, None] * (b - a), float(r)


def _box_points(centre, half) -> np.ndarray:
    """A box (axes of the tool frame) as a grid of points, every 2 mm or less."""
    axes = [np.linspace(c - h, c + h, max(2, int(np.ceil(2 * h / 0.002)) + 1))
            for c, h in zip(centre, half, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def head_parts(spec: ToolSpec) -> list[tuple[np.ndarray, float]]:
    """The head as (points, radius) pieces in the tool frame [m] (the shaft left out)."""
    length = spec.shaft_length
    end = np.array([0.0, 0.0, -length])
    if spec.head == "hook":
        return [_capsule(end, end + (-spec.head_length, 0, 0), spec.radius)]
    if spec.head == "angled":
        return [_capsule(*angled_tip(spec), spec.radius)]
    if spec.head == "rake":
        w, drop = spec.head_length, spec.head_drop
        return [(_box_points(end, (w / 2, 0.008, 0.008)), 0.0),
                (_box_points(end + (0, drop / 2, 0), (w / 2, drop / 2, 0.003)), 0.0)]
    return []


def tool_parts(spec: ToolSpec) -> list[tuple[np.ndarray, float]]:
    """Every piece of the tool, the shaft (with the handle) included."""
    shaft = _capsule((0, 0, spec.handle_back), (0, 0, -spec.shaft_length), spec.radius)
    return [shaft, *head_parts(spec)]


@cache
def hand_boxes(forearm: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hand's collision geoms (with ``forearm``, the wrist's and forearm's too, at
    the home wrist angles) at the grasp posture, as oriented boxes in the tool frame:
    centres (n, 3), rotations tool <- box (n, 3, 3), half sizes (n, 3) [m]. Measured on
    the model with a tool in the hand (MuJoCo's geom bounding boxes), rounded to 0.1 mm."""
    from .scene import build_scene

    scene = build_scene("stick")
    m, d = scene.model, scene.data
    site = m.site("icub/tool_mount").id
    pm, rm = d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()
    centres, rotations, halves = [], [], []
    parts = ("l_forearm", "l_wrist", "l_hand") if forearm else ("l_hand",)
    for g in range(m.ngeom):
        body = m.body(m.geom_bodyid[g]).name
        if m.geom_contype[g] == 0 or not any(k in body for k in parts):
            continue
        rg = d.geom_xmat[g].reshape(3, 3)
        centres.append(rm.T @ (d.geom_xpos[g] + rg @ m.geom_aabb[g, :3] - pm))
        rotations.append(rm.T @ rg)
        halves.append(m.geom_aabb[g, 3:].copy())
    return (np.round(np.array(centres), 4), np.array(rotations), np.round(np.array(halves), 4))


def _hand_clearance(points: np.ndarray, radius: float) -> float:
    """Smallest signed distance [m] from the pieces' surface to any hand box (< 0: inside)."""
    centres, rotations, halves = hand_boxes()
    best = np.inf
    for c, r, h in zip(centres, rotations, halves, strict=True):
        local = (points - c) @ r  # coordinates in the box's axes
        outside = np.abs(local) - h
        dist = np.linalg.norm(np.maximum(outside, 0.0), axis=1) + np.minimum(outside.max(1), 0.0)
        best = min(best, float(dist.min()) - radius)
    return best


def check_tool(spec: ToolSpec) -> tuple[float, float]:
    """The tool's plan offsets (z shift, draw clearance) [m], or ToolGeometryError saying
    why it cannot be used: its head hits the hand at the grasp, or over the table the
    hand would meet the table, or the plans would go below the safety floor.

    z shift: the plans put the tool's lowest point 5 mm above the table (the built-in
    stick and rake: -0.015 and 0). Draw clearance: how far the head reaches toward the
    robot from the working point, plus 1 cm, so the draw starts with the head beyond
    the object (the built-in rake: 0.035)."""
    for points, radius in head_parts(spec):
        gap = _hand_clearance(points, radius)
        if gap < HAND_MARGIN:
            raise ToolGeometryError(
                f"{spec.name}: its {spec.head} head hits the hand at the grasp (it comes "
                f"{gap * 100:.1f} cm from the hand's collision geometry, margin "
                f"{HAND_MARGIN * 100:.1f} cm)")
    rot = tool_rotation()
    effector = np.array([0.0, 0.0, -spec.shaft_length])
    world = [((pts - effector) @ rot.T, r) for pts, r in tool_parts(spec)]
    below = max(float(-(w[:, 2] - r).min()) for w, r in world)
    z_shift = round(below - (_APPROACH_HEIGHT - _SKIM), 4)
    height = _APPROACH_HEIGHT + z_shift  # of the effector above the table, at the draw approach
    if height < _SAFETY_FLOOR:
        raise ToolGeometryError(
            f"{spec.name}: too thin to skim the table: its plans would put the working point "
            f"{height * 100:.1f} cm above the table, below the safety floor "
            f"({_SAFETY_FLOOR * 100:.0f} cm)")
    centres, rotations, halves = hand_boxes(forearm=False)  # the wrist turns during the actions
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    hand = np.concatenate([c + (corners * h) @ r.T for c, r, h in zip(centres, rotations, halves,
                                                                    strict=True)])
    hand_low = height + float(((hand - effector) @ rot.T)[:, 2].min())
    if hand_low < -HAND_BELOW_TABLE:
        raise ToolGeometryError(
            f"{spec.name}: the hand would hit the table: where the tool skims it, the hand's "
            f"boxes reach {-hand_low * 100:.1f} cm below the table top (at most "
            f"{HAND_BELOW_TABLE * 100:.1f} cm)")
    heads = head_parts(spec)
    reach = max((float(((pts - effector) @ rot.T)[:, 0].max()) + r for pts, r in heads),
                default=0.0)
    clearance = round(max(0.0, reach) + 0.01, 4) if heads else 0.0
    return z_shift, clearance


def _mass(spec: ToolSpec) -> float:
    r = spec.radius
    volume = np.pi * r**2 * (spec.shaft_length + spec.handle_back)
    if spec.head in ("hook", "angled"):
        volume += np.pi * r**2 * spec.head_length
    elif spec.head == "rake":
        volume += spec.head_length * (0.016 * 0.016 + spec.head_drop * 0.006)
    return round(float(DENSITY * volume), 4)


def _draw(rng: np.random.Generator, cfg: ToolFamilyConfig, candidate: int) -> ToolSpec:
    """One candidate's spec; every parameter is drawn, whatever the head, so the draws
    of one candidate never depend on another's head."""
    if cfg.head_weights is None:
        head = cfg.heads[int(rng.integers(len(cfg.heads)))]
    else:  # one uniform draw, as many as the unweighted pick takes
        cum = np.cumsum(cfg.head_weights) / sum(cfg.head_weights)
        head = cfg.heads[min(int(np.searchsorted(cum, rng.random(), side="right")), len(cfg.heads) - 1)]
    shaft = round(float(rng.uniform(*cfg.shaft_length)), 4)
    head_length = round(float(rng.uniform(*cfg.head_length)), 4)
    angle = round(float(rng.uniform(*cfg.head_angle)), 1)
    drop = round(float(rng.uniform(*cfg.blade_drop)), 4)
    radius = round(float(rng.uniform(*cfg.radius)), 4)
    spec = ToolSpec(
        name=f"candidate-{candidate:03d}", shaft_length=shaft, handle_back=0.05, radius=radius,
        mass=0.0, head=head,
        head_length=head_length if head != "none" else 0.0,
        head_drop=drop if head == "rake" else 0.0,
        head_angle=angle if head == "angled" else 90.0,
        rgba=_COLOURS[candidate % len(_COLOURS)],
    )
    return replace(spec, mass=_mass(spec))


@cache
def generate_family(cfg: ToolFamilyConfig) -> ToolFamily:
    """The family of ``cfg``: candidates drawn until ``count`` pass check_tool. Refuses
    (ConfigError, one line) ranges from which too few candidates pass."""
    rng = np.random.default_rng(cfg.seed)
    candidates: list[FamilyTool] = []
    accepted = 0
    limit = MAX_CANDIDATES_PER_TOOL * cfg.count
    for k in range(limit):
        spec = _draw(rng, cfg, k)
        try:
            z_shift, clearance = check_tool(spec)
        except ToolGeometryError as exc:
            candidates.append(FamilyTool(k, "", spec, reason=str(exc).split(": ", 1)[1]))
            continue
        name = f"{cfg.prefix}-{accepted:03d}"
        candidates.append(FamilyTool(k, name, replace(spec, name=name), z_shift, clearance))
        accepted += 1
        if accepted == cfg.count:
            return ToolFamily(cfg, tuple(candidates))
    first = next(t for t in candidates if not t.accepted)
    raise ConfigError(
        f"[tool_family]: only {accepted} of {cfg.count} tools pass in {limit} candidates; "
        f"e.g. candidate {first.candidate} ({first.spec.head} head): {first.reason}")


def family_table(family: ToolFamily) -> bytes:
    """family.csv: one row per candidate, accepted or rejected (with the reason)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(COLUMNS)
    for t in family.candidates:
        p = t.parameters()
        w.writerow([t.candidate, t.name, "accepted" if t.accepted else "rejected", t.reason,
                    p["head"], *(f"{p[k]:.6g}" for k in PARAMETERS[1:]),
                    f"{t.z_shift:.6g}", f"{t.draw_clearance:.6g}"])
    return out.getvalue().encode()


def write_family(family: ToolFamily, run_dir: Path) -> Path:
    """RUN/assets/tools/<name>.xml for every tool, and family.csv; returns the folder."""
    from ..core.io import atomic_write_bytes, make_dirs

    tools = as_run(run_dir).tools
    make_dirs(tools.root)
    for t in family.tools:
        atomic_write_bytes(tools.model(t.name), family.xml(t).encode())
    atomic_write_bytes(tools.table, family_table(family))
    return tools.root


def prepare_family(cfg: ToolFamilyConfig | None, run_dir: Path) -> ToolCatalog:
    """Generate the family of ``cfg`` into the run (unless it holds these very files);
    returns the run's catalog. None: the built-in manipulators only."""
    if cfg is None:
        return ToolCatalog.builtin()
    family = generate_family(cfg)
    tools = as_run(run_dir).tools
    table = family_table(family)
    same = tools.table.is_file() and tools.table.read_bytes() == table
    if not same or not all(tools.model(n).is_file() for n in family.names):
        write_family(family, run_dir)
    return ToolCatalog.from_tools_dir(tools)


__all__ = ["ToolFamily", "FamilyTool", "generate_family", "check_tool", "write_family",
           "prepare_family", "FAMILY_FILE"]
