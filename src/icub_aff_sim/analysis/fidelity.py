"""The simulator held against the real robot: per-cell effects beside the real iCub's.

A cell is (manipulator, object, action). Its *main axis* is y for the taps and x for
push and draw. A cell agrees when the simulated mean effect along the main axis has
the real mean's sign and the same class: moving (|mean| >= 2.5 cm) or not. Off the main
axis, where the agreement looks at nothing, a cell is *close* when the simulated mean
lies within OFF_AXIS_SD real standard deviations of the real mean (never less than
OFF_AXIS_FLOOR). The report counts both axes' means so: the agreement judges neither's
size, so an error off the main axis (a curled hand's tap that moves the object away from
the robot, say) shows only there (docs/calibration/hands-effector.md).
The real figures (docs/reference.md section 8) ship with the package (data/real_effects.csv).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from ..models.assets import data_rows
from ..storage.schema import ok_trials

MOVING = 0.025  # [m]
#: Off the main axis, the simulated mean is close to the real one within this many real
#: sd, and within OFF_AXIS_FLOOR [m] whatever the sd (the real cells' sds go down to
#: 3 mm, under the table's measurement jitter).
OFF_AXIS_SD = 1.5
OFF_AXIS_FLOOR = 0.01


@dataclass(frozen=True)
class CellEffect:
    mean_dx: float
    sd_dx: float
    mean_dy: float
    sd_dy: float
    n: int = 0


def real_effects() -> dict[tuple[str, str, str], CellEffect]:
    """The real iCub's mean and sd of (dx, dy) per cell [m]."""
    rows = data_rows("real_effects.csv")
    return {
        (r["manipulator"], r["object"], r["action"]): CellEffect(
            float(r["mean_dx"]), float(r["sd_dx"]), float(r["mean_dy"]), float(r["sd_dy"])
        )
        for r in rows
    }


def main_axis(action: str) -> str:
    return "dy" if action.startswith("tap") else "dx"


def simulated_effects(trials: pa.Table) -> dict[tuple[str, str, str], CellEffect]:
    """Mean and sd of (dx, dy) per cell over the ``ok`` trials [m]."""
    ok = ok_trials(trials).to_pylist()
    cells: dict[tuple, list] = {}
    for r in ok:
        cells.setdefault((r["manipulator"], r["object"], r["action"]), []).append((r["dx"], r["dy"]))
    out = {}
    for key, values in cells.items():
        a = np.asarray(values)
        sd = a.std(axis=0, ddof=1) if len(a) > 1 else np.zeros(2)
        out[key] = CellEffect(float(a[:, 0].mean()), float(sd[0]), float(a[:, 1].mean()), float(sd[1]), len(a))
    return out


def agrees(sim: CellEffect, real: CellEffect, action: str) -> bool:
    axis = main_axis(action)
    s = sim.mean_dy if axis == "dy" else sim.mean_dx
    r = real.mean_dy if axis == "dy" else real.mean_dx
    moving_s, moving_r = abs(s) >= MOVING, abs(r) >= MOVING
    if moving_s != moving_r:
        return False
    return bool((not moving_r) or np.sign(s) == np.sign(r))


def mean_z(sim: CellEffect, real: CellEffect, axis: str) -> float:
    """|simulated - real| mean along ``axis`` ("dx" or "dy") in real sd, the sd floored
    at OFF_AXIS_FLOOR."""
    s, r, sd = ((sim.mean_dx, real.mean_dx, real.sd_dx) if axis == "dx"
                else (sim.mean_dy, real.mean_dy, real.sd_dy))
    return abs(s - r) / max(sd, OFF_AXIS_FLOOR)


def off_axis_z(sim: CellEffect, real: CellEffect, action: str) -> float:
    """:func:`mean_z` off the action's main axis."""
    return mean_z(sim, real, "dx" if main_axis(action) == "dy" else "dy")


def off_axis_close(sim: CellEffect, real: CellEffect, action: str) -> bool:
    """Whether the simulated mean off the main axis is within OFF_AXIS_SD real sd of the real."""
    return off_axis_z(sim, real, action) <= OFF_AXIS_SD


@dataclass
class FidelityRow:
    cell: tuple[str, str, str]
    sim: CellEffect | None
    real: CellEffect
    agree: bool | None


def fidelity(trials: pa.Table) -> list[FidelityRow]:
    """One row per real cell; cells the run has no ok trial for have ``sim=None``."""
    sim = simulated_effects(trials)
    rows = []
    for cell, real in real_effects().items():
        s = sim.get(cell)
        rows.append(FidelityRow(cell, s, real, None if s is None else agrees(s, real, cell[2])))
    return rows


def format_fidelity(rows: list[FidelityRow], include_missing: bool = False) -> str:
    """The fidelity table as text; cells without simulated trials only with include_missing."""
    lines = [
        f"{'manipulator':<9} {'object':<6} {'action':<13} {'n':>3}  "
        f"{'sim dx':>14} {'real dx':>14}  {'sim dy':>14} {'real dy':>14}  agree  sd ratio dx  dy",
    ]

    def ms(mean, sd):
        return f"{mean * 100:+6.1f}±{sd * 100:4.1f}cm"

    missing = sum(1 for r in rows if r.sim is None)
    for r in rows:
        m, o, a = r.cell
        if r.sim is None and not include_missing:
            continue
        if r.sim is None:
            sim_dx = sim_dy = f"{'-':>14}"
            n, mark = 0, "n/a"
        else:
            sim_dx, sim_dy = ms(r.sim.mean_dx, r.sim.sd_dx), ms(r.sim.mean_dy, r.sim.sd_dy)
            n, mark = r.sim.n, "yes" if r.agree else "NO"
        ratio = spread_ratios(r)
        ratio_text = "" if ratio is None else f"  {ratio[0]:>11.2f} {ratio[1]:>4.2f}"
        lines.append(
            f"{m:<9} {o:<6} {a:<13} {n:>3}  {sim_dx:>14} {ms(r.real.mean_dx, r.real.sd_dx):>14}  "
            f"{sim_dy:>14} {ms(r.real.mean_dy, r.real.sd_dy):>14}  {mark:<5}{ratio_text}"
        )
    have = [r for r in rows if r.agree is not None]
    agree = sum(1 for r in have if r.agree)
    if missing and not include_missing:
        lines.append(f"({missing} real cells have no ok trial in this run; --all lists them)")
    lines.append(
        f"agreement: {agree} of {len(have)} cells with data (of {len(rows)} real cells): main-axis "
        f"mean of the same sign and class (moving: |mean| >= {MOVING * 100:.1f} cm)"
    )
    if have:
        lines.append(off_axis_line(have))
    lines += [spread_line(s) for s in spread_summary(rows)]
    return "\n".join(lines)


def off_axis_line(rows: list[FidelityRow], worst: int = 4) -> str:
    """How many cells' means are close to the real ones, on the main axis and off it (the
    agreement judges neither's size), and the furthest ``worst`` off it."""
    rows = [r for r in rows if r.sim is not None]
    main = sum(1 for r in rows if mean_z(r.sim, r.real, main_axis(r.cell[2])) <= OFF_AXIS_SD)
    z = sorted(((off_axis_z(r.sim, r.real, r.cell[2]), r.cell) for r in rows), reverse=True)
    close = sum(1 for d, _ in z if d <= OFF_AXIS_SD)
    far = ", ".join(f"{' '.join(c)} {d:.1f} sd" for d, c in z[:worst] if d > OFF_AXIS_SD)
    return (f"means within {OFF_AXIS_SD:g} real sd (at least {OFF_AXIS_FLOOR * 100:.0f} cm) of the "
            f"real ones: main axis {main} of {len(rows)} cells, off the main axis {close} of "
            f"{len(rows)}" + (f"; furthest off it: {far}" if far else ""))


# --- the imagination against the real robot's views (docs/reference.md section 4) -------------

#: The five shape descriptors whose published means and spreads are compared.
SHAPE_DESCRIPTORS = ("convexity", "eccentricity", "compactness", "circularity", "squareness")
#: A hand mean is within tolerance when within this of the published mean: the hands
#: come from one CAD model, so their published spreads (0.01-0.04) are tighter than any
#: stand-in hand can be held to.
HAND_TOLERANCE = 0.05
#: A tool or object mean is within tolerance when within this many published sd.
SD_TOLERANCE = 1.0
#: The tools and objects of the 2017 trials (the others have published views only).
CAMPAIGN_SHAPES = ("stick", "rake", "hook", "pear", "ylego")


@dataclass(frozen=True)
class PublishedDescriptor:
    views: int
    mean: float
    sd: float


@dataclass(frozen=True)
class DescriptorRow:
    """One shape's descriptor: simulated mean and sd over its views, published mean and sd."""

    shape: str
    descriptor: str
    n: int
    mean: float
    sd: float
    real: PublishedDescriptor
    is_hand: bool

    @property
    def distance_sd(self) -> float:
        """|simulated mean - published mean| in published standard deviations."""
        return abs(self.mean - self.real.mean) / self.real.sd

    @property
    def within(self) -> bool:
        if self.is_hand:
            return abs(self.mean - self.real.mean) <= HAND_TOLERANCE + 1e-9
        return self.distance_sd <= SD_TOLERANCE


def published_descriptors() -> dict[tuple[str, str], PublishedDescriptor]:
    """The real robot's descriptor mean and sd per (shape, descriptor)."""
    rows = data_rows("real_descriptors.csv")
    return {
        (r["shape"], r["descriptor"]): PublishedDescriptor(int(r["views"]), float(r["mean"]), float(r["sd"]))
        for r in rows
    }


def view_fidelity(views: pa.Table) -> list[DescriptorRow]:
    """One row per (shape with published descriptors and views here) x descriptor."""
    from ..core.names import POSTURES

    real = published_descriptors()
    shapes = views.column("shape").to_pylist()
    out = []
    for shape in dict.fromkeys(s for s, _ in real):
        keep = [i for i, s in enumerate(shapes) if s == shape]
        if not keep:
            continue
        for d in SHAPE_DESCRIPTORS:
            a = np.asarray(views.column(d).take(keep).to_pylist(), dtype=float)
            sd = float(a.std(ddof=1)) if len(a) > 1 else 0.0
            out.append(DescriptorRow(shape, d, len(a), float(a.mean()), sd, real[(shape, d)],
                                     shape in POSTURES))
    return out


def view_fidelity_counts(rows: list[DescriptorRow]) -> dict[str, tuple[int, int]]:
    """(within tolerance, compared) for the hands and for the tools and objects."""
    hands = [r for r in rows if r.is_hand]
    others = [r for r in rows if not r.is_hand]
    return {"hands": (sum(r.within for r in hands), len(hands)),
            "tools_objects": (sum(r.within for r in others), len(others))}


def format_view_fidelity(rows: list[DescriptorRow]) -> str:
    """The descriptor table as text, with the counts within tolerance."""
    lines = [f"{'shape':<9} {'descriptor':<13} {'n':>3}  {'sim':>12} {'real':>12}  {'|d|/sd':>6}  within"]
    for r in rows:
        lines.append(
            f"{r.shape:<9} {r.descriptor:<13} {r.n:>3}  {r.mean:6.3f}±{r.sd:5.3f} "
            f"{r.real.mean:6.3f}±{r.real.sd:5.3f}  {r.distance_sd:6.1f}  {'yes' if r.within else 'NO'}"
        )
    counts = view_fidelity_counts(rows)
    lines.append(
        f"hands: {counts['hands'][0]} of {counts['hands'][1]} means within "
        f"{HAND_TOLERANCE} of the published; tools and objects: {counts['tools_objects'][0]} of "
        f"{counts['tools_objects'][1]} within {SD_TOLERANCE:g} published sd"
    )
    campaign = [r for r in rows if r.shape in CAMPAIGN_SHAPES and not r.is_hand]
    if campaign and len(campaign) != counts["tools_objects"][1]:
        lines.append(f"  of which the 2017 campaign's tools and objects "
                     f"({', '.join(s for s in CAMPAIGN_SHAPES if any(r.shape == s for r in campaign))}): "
                     f"{sum(r.within for r in campaign)} of {len(campaign)}")
    return "\n".join(lines)


# --- hands in the network's space: all 12 descriptors against the real hand views -------


@dataclass(frozen=True)
class HandDescriptorRow:
    """One posture's descriptor, simulated mean beside the real hand views' mean, and
    their distance in the real hand views' pooled sd (over the three postures: the
    z-scoring the hand-trained network applies before its PCA)."""

    posture: str
    descriptor: str
    mean: float
    real_mean: float
    pooled_sd: float

    @property
    def distance_sd(self) -> float:
        """(simulated mean - real mean) / pooled real sd, signed."""
        return (self.mean - self.real_mean) / self.pooled_sd if self.pooled_sd > 0 else float("inf")


def hand_view_distances(views: pa.Table, real_views: pa.Table) -> list[HandDescriptorRow]:
    """Per posture both tables have and each of the 12 network descriptors: the mean of
    ``views`` beside the mean of ``real_views`` (e.g. an imported real run's), with the
    distance in the real hand views' pooled sd. Where the hands land in the network's
    PCA space, relative to the tool views it is asked about, follows these numbers, not
    only the five shape descriptors of :func:`view_fidelity`."""
    from ..core.names import NETWORK_DESCRIPTORS, POSTURES

    def by_shape(table: pa.Table) -> dict[str, np.ndarray]:
        shapes = np.asarray(table.column("shape").to_pylist(), dtype=object)
        x = np.column_stack([np.asarray(table.column(d).to_pylist(), dtype=float)
                             for d in NETWORK_DESCRIPTORS])
        return {p: x[shapes == p] for p in POSTURES if (shapes == p).any()}

    sim, real = by_shape(views), by_shape(real_views)
    common = [p for p in POSTURES if p in sim and p in real]
    if not real:
        return []
    pooled = np.concatenate(list(real.values())).std(axis=0, ddof=1)
    return [HandDescriptorRow(p, d, float(sim[p][:, j].mean()), float(real[p][:, j].mean()),
                              float(pooled[j]))
            for p in common for j, d in enumerate(NETWORK_DESCRIPTORS)]


def format_hand_view_distances(rows: list[HandDescriptorRow]) -> str:
    """One line per posture: the signed distance of each of the 12 descriptors in pooled
    real sd, and the root mean square over them."""
    from ..core.names import NETWORK_DESCRIPTORS

    names = list(NETWORK_DESCRIPTORS)
    lines = ["hands in the network's 12 descriptors: (sim mean - real mean) / pooled real hand sd",
             f"{'posture':<9} " + " ".join(f"{n[:6]:>6}" for n in names) + "     rms"]
    for posture in dict.fromkeys(r.posture for r in rows):
        d = np.array([r.distance_sd for r in rows if r.posture == posture])
        lines.append(f"{posture:<9} " + " ".join(f"{v:+6.1f}" for v in d)
                     + f"  {float(np.sqrt((d ** 2).mean())):6.2f}")
    return "\n".join(lines)


# --- spreads -----------------------------------------------------------------------------


def spread_ratios(row: FidelityRow) -> tuple[float, float] | None:
    """(sim sd / real sd) of dx and of dy for one cell; None without >= 2 simulated trials.

    The real table's sds are population sds (divided by n: the per-trial data of the
    published dataset gives them so), the simulated ones sample sds (n - 1): the ratio
    puts the simulated one on the real one's footing, so the real data against itself
    gives 1.
    """
    if row.sim is None or row.sim.n < 2:
        return None
    k = np.sqrt((row.sim.n - 1) / row.sim.n)
    return (k * row.sim.sd_dx / row.real.sd_dx if row.real.sd_dx > 0 else float("nan"),
            k * row.sim.sd_dy / row.real.sd_dy if row.real.sd_dy > 0 else float("nan"))


@dataclass(frozen=True)
class SpreadSummary:
    """Median sim/real sd ratio over the cells of one kind of manipulator [dimensionless]."""

    kind: str  # "hands" or "tools"
    cells: int
    median: float  # over cells and both axes
    median_dx: float
    median_dy: float


def spread_summary(rows: list[FidelityRow]) -> list[SpreadSummary]:
    """The median spread ratio for hands and for tools (kinds without data are left out)."""
    from ..core.names import manipulator

    out = []
    for kind, is_tool in (("hands", False), ("tools", True)):
        ratios = [r for row in rows if manipulator(row.cell[0]).is_tool == is_tool
                  if (r := spread_ratios(row)) is not None]
        if not ratios:
            continue
        a = np.asarray(ratios, dtype=float)
        out.append(SpreadSummary(kind, len(a), float(np.nanmedian(a)), float(np.nanmedian(a[:, 0])),
                                 float(np.nanmedian(a[:, 1]))))
    return out


def spread_line(s: SpreadSummary) -> str:
    return (f"median spread ratio (sim sd / real sd), {s.kind}: {s.median:.2f} over {s.cells} cells "
            f"and both axes (dx {s.median_dx:.2f}, dy {s.median_dy:.2f})")
