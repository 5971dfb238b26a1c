"""The per-object sections of a tool dataset's report: effects per object, tool selection per object, and the per-object effect grid.

A tool dataset (the 2016 design, docs/tools2016.md) is read object by object: for each
object, action and tool the mean and sd of the effect over its ok trials, and which tool
the tool-tool network selects (learning/object_selection.py) beside the measured success.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.names import ACTION_NAMES, OBJECTS, TOOLS
from ..learning.object_selection import ObjectSelection
from .figures import save_figure

#: The tools' colours in the effect grid.
TOOL_COLOURS = {"stick": "tab:blue", "rake": "tab:orange", "hook": "tab:green"}


def _objects(rows: list[dict]) -> list[str]:
    present = {r["object"] for r in rows}
    return [o for o in OBJECTS if o in present] + sorted(present - set(OBJECTS))


def effects_per_object(rows: list[dict]) -> list[dict]:
    """Per object x action x tool with ok trials of a built-in tool: n ok, mean and sd
    (ddof 1; NaN with one trial) of dx and dy [m], in core.names' order."""
    out = []
    for obj in _objects(rows):
        for action in ACTION_NAMES:
            for tool in TOOLS:
                cell = [(r["dx"], r["dy"]) for r in rows
                        if (r["object"], r["action"], r["manipulator"]) == (obj, action, tool)]
                if not cell:
                    continue
                a = np.asarray(cell, float)
                sd = a.std(axis=0, ddof=1) if len(a) > 1 else np.full(2, np.nan)
                out.append({"object": obj, "action": action, "tool": tool, "n": len(a),
                            "dx_mean": float(a[:, 0].mean()), "dx_sd": float(sd[0]),
                            "dy_mean": float(a[:, 1].mean()), "dy_sd": float(sd[1])})
    return out


def _cm(x: float) -> str:
    return "-" if np.isnan(x) else f"{x * 100:+.1f}"


def effects_table(cells: list[dict]) -> str:
    """Markdown: one line per object x action, the tools side by side (dx, dy in cm)."""
    header = "| object | action | " + " | ".join(
        f"{t}: n, dx mean (sd), dy mean (sd) [cm]" for t in TOOLS) + " |"
    lines = [header, "|---|---|" + "---|" * len(TOOLS)]
    keyed = {(c["object"], c["action"], c["tool"]): c for c in cells}
    for obj in dict.fromkeys(c["object"] for c in cells):
        for action in ACTION_NAMES:
            row = []
            for tool in TOOLS:
                c = keyed.get((obj, action, tool))
                row.append("no ok trial" if c is None else
                           f"{c['n']}, {_cm(c['dx_mean'])} ({_cm(c['dx_sd']).lstrip('+')}), "
                           f"{_cm(c['dy_mean'])} ({_cm(c['dy_sd']).lstrip('+')})")
            if any(r != "no ok trial" for r in row):
                lines.append(f"| {obj} | {action} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def selection_per_object_table(selection: ObjectSelection) -> str:
    """Markdown: per object and action the tools' TT scores, the selected tool, and the
    measured success (successes/ok trials) with the tool that succeeded most."""
    lines = ["| object | action | " + " | ".join(f"{t} score, measured" for t in TOOLS)
             + " | selected | best measured |", "|---|---|" + "---|" * (len(TOOLS) + 2)]
    for c in selection.choices:
        cells = []
        for t in TOOLS:
            score = c.scores.get(t)
            k, n = c.measured.get(t, (0, 0))
            cells.append(("n/a" if score is None else f"{score:.2f}") + ", "
                         + (f"{k}/{n}" if n else "no ok trial"))
        best = ", ".join(c.best_measured) or "n/a"
        if len(c.selected) > 1:
            chosen = ", ".join(c.selected) + " (alike)"
        else:
            miss = c.best_measured and c.selected[0] not in c.best_measured
            chosen = c.selected[0] + (" (differs)" if miss else "")
        lines.append(f"| {c.object} | {c.action} | " + " | ".join(cells)
                     + f" | {chosen} | {best} |")
    return "\n".join(lines)


def object_effects_grid(rows: list[dict], path: Path, title: str = "") -> Path:
    """One panel per object x action, every ok tool trial's effect as seen from above
    (right = +dy, up = away from the robot, -dx), coloured by tool."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    objects = _objects(rows) or ["(none)"]
    fig, axes = plt.subplots(len(objects), len(ACTION_NAMES), squeeze=False,
                             figsize=(2.4 * len(ACTION_NAMES), 2.4 * len(objects)))
    lim = max([0.05] + [max(abs(r["dx"]), abs(r["dy"])) for r in rows]) * 1.1
    for i, obj in enumerate(objects):
        for j, action in enumerate(ACTION_NAMES):
            ax = axes[i, j]
            for tool, colour in TOOL_COLOURS.items():
                pts = [(r["dy"], -r["dx"]) for r in rows
                       if (r["object"], r["action"], r["manipulator"]) == (obj, action, tool)]
                if pts:
                    a = np.asarray(pts)
                    ax.scatter(a[:, 0], a[:, 1], s=8, c=colour, label=tool, alpha=0.8)
            ax.axhline(0, c="0.85", lw=0.6)
            ax.axvline(0, c="0.85", lw=0.6)
            ax.set_xlim(-lim, lim)
            ax.set_ylim(-lim, lim)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            if i == 0:
                ax.set_title(action, fontsize=9)
            if j == 0:
                ax.set_ylabel(f"{obj}\n-dx [m]", fontsize=8)
    axes[0, 0].legend(fontsize=6, loc="upper right")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path, dpi=90)


def per_object_sections(rows: list[dict], selection: ObjectSelection | None,
                        figure: str | None = None) -> list[str]:
    """report.md's "Effects per object" and "Tool selection per object" (Markdown lines);
    ``rows``: the run's ok trials, ``figure``: the effect grid's link."""
    text = ["## Effects per object", "",
            "Per object, action and tool: the ok trials and the mean (sd) of the object's "
            "displacement, dx toward the robot positive, dy to its right positive [cm].", "",
            effects_table(effects_per_object(rows))]
    if figure:
        text += ["", f"![effects per object]({figure})"]
    text += ["", "## Tool selection per object", ""]
    if selection is None or not selection.choices:
        return text + ["Not available: the run has no ok tool trials with tool and object views."]
    k, n, ties = selection.agreement
    text += ["Per object and action, the tool-tool network's score of each tool (strict "
             "criterion over every view of the tool x that object's views; trained on every "
             "tool trial) and the simulator's measured success (ok trials whose effect reached "
             f"the action's strict bins). Of {n} cases the network picks one tool in {n - ties} "
             f"(the measured best, or one of them, in {k}) and scores two or three alike in "
             f"{ties}.", "", selection_per_object_table(selection)]
    return text


def is_tool_dataset(manipulators) -> bool:
    """Whether a campaign of these manipulators is a tool dataset (built-in tools only, no
    hand posture): its report is read object by object."""
    return bool(manipulators) and all(m in TOOLS for m in manipulators)


def write_per_object_report(run, name: str) -> list[str]:
    """The per-object sections of ``run`` (a storage.rundir.RunDir) with their effect grid
    written to RUN/report/object_effects.png; ``name`` titles the grid."""
    from ..learning.object_selection import object_selection
    from ..storage.schema import ok_trials

    rows = [r for r in ok_trials(run.trials()).to_pylist() if r["manipulator"] in TOOLS]
    figure = run.figure("object_effects.png")
    object_effects_grid(rows, figure, title=f"{name}: {len(rows)} ok tool trials")
    return per_object_sections(rows, object_selection(run), figure.name)


__all__ = ["TOOL_COLOURS", "is_tool_dataset", "write_per_object_report", "effects_per_object", "effects_table", "object_effects_grid",
           "per_object_sections", "selection_per_object_table"]
