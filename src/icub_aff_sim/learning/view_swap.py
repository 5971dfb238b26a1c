"""The tool views' yardstick: a run's trials seen with its own tool views and with the robot's.

The yardstick of a simulated run's tool views is not the measured success (the robot's
own views make the hand-trained network select the stick for draw at 0.54 while it
draws in few trials, docs/reference.md section 7) but the robot's own choice: on the
run's trials, the hand-trained (HT) network's strict tool selection and its accuracy on
the tool rows, once with the run's tool views and once with the real robot's tool views
swapped in for them (the run's hands and objects kept), averaged over learning seeds.
The HT network learns from hand rows only, which the swap leaves as they are, so one
network per seed answers both.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from ..core.errors import ConfigError, DatasetError
from ..core.names import ACTION_NAMES, TOOLS
from ..storage.rundir import RunDir, as_run
from ..storage.schema import VIEW_SET_COLUMN, ok_trials
from .cache import trained_network
from .expansion import expand_affordances
from .metrics import accuracy, selection_scores
from .rows import AffordanceRows, learning_data, load_views, manipulator_views, object_views
from .settings import resolve_settings

#: The learning seeds the yardstick averages over by default.
DEFAULT_SEEDS: tuple[int, ...] = (0, 1, 2, 3, 4)
#: The two sets of tool views the yardstick compares, in its JSON's order.
VARIANTS: tuple[str, ...] = ("ours", "robot_views")
#: Our views stand in for the robot's when each tool's draw selection is within this of
#: the robot views' ...
DRAW_TOLERANCE = 0.15
#: ... and the HT accuracy on the tools within this many points (percent) of theirs.
ACCURACY_TOLERANCE_POINTS = 1.5


def swap_views(own: pa.Table, other: pa.Table, shapes: Iterable[str]) -> pa.Table:
    """``own``'s views table with every shape of ``shapes`` taking ``other``'s views
    instead (a shape absent from ``own`` is added), in ``own``'s columns. When either
    table has a view set column (an object seen apart for hands and for tools,
    learning/expansion.py), the result has one: a view without a set counts for both."""
    shapes = list(dict.fromkeys(shapes))
    present = set(other.column("shape").to_pylist())
    missing = [s for s in shapes if s not in present]
    if missing:
        raise DatasetError(f"the views to swap in have no views of {', '.join(missing)}")
    if VIEW_SET_COLUMN in other.column_names and VIEW_SET_COLUMN not in own.column_names:
        own = own.append_column(VIEW_SET_COLUMN, pa.array([""] * own.num_rows, pa.string()))
    wanted = pa.array(shapes, pa.string())
    kept = own.filter(pc.invert(pc.is_in(own.column("shape"), wanted)))
    theirs = other.filter(pc.is_in(other.column("shape"), wanted))
    columns = {}
    for name in own.column_names:
        if name in theirs.column_names:
            columns[name] = theirs.column(name).cast(own.schema.field(name).type)
        elif name == VIEW_SET_COLUMN:
            columns[name] = pa.array([""] * theirs.num_rows, own.schema.field(name).type)
        else:
            raise DatasetError(f"the views to swap in have no {name!r} column")
    return pa.concat_tables([kept, pa.table(columns, schema=own.schema)])


@dataclass(frozen=True)
class ViewYardstick:
    """The HT network on a run's trials, with its tool views (``ours``) and with the
    robot's (``robot_views``): per variant the strict selection {action: {tool: share}}
    and the accuracy on the tool rows (per axis), each the mean over ``seeds``; and the
    same per seed (``per_seed``: {seed: {"selection": ..., "accuracy_hand_tool": ...}})."""

    run: str
    real: str
    seeds: tuple[int, ...]
    tools: tuple[str, ...]
    selection: dict[str, dict[str, dict[str, float]]]
    accuracy_hand_tool: dict[str, float]
    per_seed: dict[int, dict]

    def draw_gap(self, tool: str) -> float:
        """|our draw selection of ``tool`` - the robot views'|."""
        return abs(self.selection["ours"]["draw"][tool] - self.selection["robot_views"]["draw"][tool])

    @property
    def accuracy_gap(self) -> float:
        """|our HT accuracy on tools - the robot views'|, in points (percent)."""
        return 100.0 * abs(self.accuracy_hand_tool["ours"] - self.accuracy_hand_tool["robot_views"])

    @property
    def within(self) -> bool:
        """Whether our views make the network choose as the robot's do: every tool's draw
        selection within DRAW_TOLERANCE, the accuracy within ACCURACY_TOLERANCE_POINTS."""
        return (all(self.draw_gap(t) <= DRAW_TOLERANCE for t in self.tools)
                and self.accuracy_gap <= ACCURACY_TOLERANCE_POINTS)

    def to_json(self) -> dict:
        return {"selection": self.selection, "accuracy_hand_tool": self.accuracy_hand_tool,
                "seeds": list(self.seeds)}


def check_real_run(real: Path | RunDir, flag: str = "--against-views") -> RunDir:
    """``real`` as the run of the real robot an import made (``import-published``): a
    run whose manifest says it was imported, with a views table; else one line."""
    path = Path(real)
    run = RunDir(path)
    if not path.is_dir() or not run.manifest_path.exists():
        what = ("does not exist" if not path.exists() else "is a file" if not path.is_dir()
                else "has no manifest.json")
        raise ConfigError(f"{flag} {path} {what}: give the run `icub-aff-sim import-published "
                          "DATASET --out REAL` wrote")
    manifest = run.manifest()
    if manifest.kind != "published":
        raise ConfigError(f"{flag} {path} is a simulated run ({manifest.kind}), not an imported "
                          "real one: give the run `icub-aff-sim import-published DATASET --out REAL` wrote")
    if not run.views_table.exists():
        raise ConfigError(f"{flag} {path} has no views table ({run.views_table}): import the "
                          "published dataset again")
    return run


def _tool_rows(trials: pa.Table, views: pa.Table, noise: float, seed: int) -> AffordanceRows:
    """The tool rows of ``trials``' ok trials of the built-in tools, expanded by ``views``
    as the learning expands them (rows.learning_data)."""
    ok = ok_trials(trials)
    keep = np.isin(np.asarray(ok.column("manipulator").to_pylist(), dtype=object), list(TOOLS))
    return AffordanceRows.from_table(expand_affordances(ok.filter(pa.array(keep)), views, noise, seed))


def view_yardstick(run_dir: Path | RunDir, real: Path | RunDir,
                   seeds: Sequence[int] = DEFAULT_SEEDS) -> ViewYardstick:
    """The yardstick of ``run_dir``'s tool views against the real robot's (``real``: an
    imported real run), on ``run_dir``'s trials, over learning ``seeds``. Reads both
    runs and writes nothing."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("the yardstick needs at least one learning seed")
    run = as_run(run_dir).require_run()
    real_run = check_real_run(real)
    own = load_views(run)
    trials = run.trials()
    ok = ok_trials(trials)
    if ok.num_rows == 0:
        raise DatasetError(f"{run.root} has no ok trials (RUN/trials/part-*.parquet)")
    tried = set(ok.column("manipulator").to_pylist())
    tools = tuple(t for t in TOOLS if t in tried)
    if not tools:
        raise DatasetError(f"{run.root} has no ok trial of a tool ({', '.join(TOOLS)}): nothing "
                           "to measure the tool views by")
    theirs = load_views(real_run)
    lacking = [t for t in tools if t not in set(theirs.column("shape").to_pylist())]
    if lacking:
        raise DatasetError(f"{real_run.root} has no views of {', '.join(lacking)}: give the import "
                           "of the 2017 dataset (docs/real-data.md)")
    swapped = swap_views(own, theirs, tools)
    per_seed: dict[int, dict] = {}
    for seed in seeds:
        settings = resolve_settings(run, seed=seed)
        cfg = settings.config
        data = learning_data(run, cfg, write_cache=False)
        if data.hand is None or data.tool is None:
            raise DatasetError(f"{run.root} needs ok trials of hands and of tools for the "
                               "hand-trained network's tool selection")
        # the run's own cached HT network is used when it is this one; none is written
        net = trained_network(run, "hand_100", data.hand, settings.network_args, save=False)
        result: dict[str, dict] = {"selection": {}, "accuracy_hand_tool": {}}
        for variant, views, rows in (
                ("ours", own, data.tool),
                ("robot_views", swapped, _tool_rows(trials, swapped, cfg.tool_effect_noise, seed))):
            targets = {t: v for t, v in manipulator_views(views, "tool").items() if t in tools}
            result["selection"][variant] = selection_scores(net, targets, object_views(views, "tool"),
                                                            criterion="strict")
            result["accuracy_hand_tool"][variant] = accuracy(net, rows).per_axis
        per_seed[seed] = result
    mean = {v: {a: {t: float(np.mean([per_seed[s]["selection"][v][a][t] for s in seeds]))
                    for t in tools} for a in ACTION_NAMES} for v in VARIANTS}
    acc = {v: float(np.mean([per_seed[s]["accuracy_hand_tool"][v] for s in seeds]))
           for v in VARIANTS}
    return ViewYardstick(str(run.root), str(real_run.root), seeds, tools, mean, acc, per_seed)


__all__ = ["ACCURACY_TOLERANCE_POINTS", "DEFAULT_SEEDS", "DRAW_TOLERANCE", "VARIANTS", "ViewYardstick", "check_real_run", "swap_views",
           "view_yardstick"]
