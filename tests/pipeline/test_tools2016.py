"""The 2016 tool dataset's design (experiments/tools2016.toml) and its per-object report.

The config names the 11 objects of that dataset; it is checked here restricted to the
objects this simulator models, and the per-object sections are computed on the
synthetic tool trials imported from a 2016-layout folder (a run of only tool trials, as
the design makes). The design's own end-to-end run is the slow test at the end.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from icub_aff_sim.analysis.per_object import (
    effects_per_object,
    is_tool_dataset,
    per_object_sections,
    selection_per_object_table,
    write_per_object_report,
)
from icub_aff_sim.config import load_config
from icub_aff_sim.core.errors import IcubAffSimError
from icub_aff_sim.core.names import OBJECTS
from icub_aff_sim.learning.object_selection import ObjectChoice, ObjectSelection, object_selection
from icub_aff_sim.pipeline.campaign import trial_specs
from icub_aff_sim.storage.published2016 import import_any_published
from icub_aff_sim.storage.rundir import RunDir
from icub_aff_sim.storage.schema import ok_trials
from layout2016 import write_2016_layout
from synthetic import write_synthetic_published

ROOT = Path(__file__).parents[2]
CONFIG = ROOT / "experiments" / "tools2016.toml"
DESIGN_OBJECTS = ["pear", "ylego", "lemon", "wball", "ycup", "bball", "ocup", "orange", "plego",
                  "sycup", "yball"]


def restricted(tmp_path: Path, objects: list[str], repetitions: int = 10) -> Path:
    """experiments/tools2016.toml with only ``objects`` (and ``repetitions``)."""
    text = CONFIG.read_text()
    text = re.sub(r"objects = \[[^\]]*\]", "objects = " + str(objects).replace("'", '"'), text)
    text = re.sub(r"(?m)^repetitions = 10", f"repetitions = {repetitions}", text)
    path = tmp_path / "tools2016.toml"
    path.write_text(text)
    return path


def test_the_design_is_3_tools_x_11_objects_x_4_actions_x_10():
    text = CONFIG.read_text()
    objects = re.search(r"objects = \[([^\]]*)\]", text).group(1)
    assert [o.strip().strip('"') for o in objects.split(",")] == DESIGN_OBJECTS
    present = [o for o in DESIGN_OBJECTS if o in OBJECTS]
    if len(present) == len(DESIGN_OBJECTS):
        config = load_config(CONFIG)
        assert len(trial_specs(config)) == 1320
    else:  # a config naming an object the simulator lacks is refused, naming it
        with pytest.raises(IcubAffSimError, match="unknown object"):
            load_config(CONFIG)


def test_the_design_loads_with_the_objects_the_simulator_has(tmp_path):
    present = [o for o in DESIGN_OBJECTS if o in OBJECTS]
    config = load_config(restricted(tmp_path, present))
    specs = trial_specs(config)
    assert len(specs) == 3 * len(present) * 4 * 10
    assert {s.manipulator for s in specs} == {"stick", "rake", "hook"}
    assert is_tool_dataset(config.campaign.manipulators)
    assert not is_tool_dataset(load_config(ROOT / "experiments" / "paper.toml").campaign.manipulators)
    paper = load_config(ROOT / "experiments" / "paper.toml")
    assert config.noise == paper.noise  # the paper's tool trials' noise
    assert config.views == 10


@pytest.fixture(scope="module")
def tool_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("tools2016")
    src = write_synthetic_published(root / "src", reps=3)
    write_2016_layout(src / "tool_cont_eff_noheader.txt", root / "in2016",
                      desc_file=src / "tool_cont_desc_noheader.txt")
    import_any_published(root / "in2016", root / "run")
    return RunDir(root / "run")


def test_effects_per_object_are_the_cells_means_and_sds(tool_run):
    rows = ok_trials(tool_run.trials()).to_pylist()
    cells = effects_per_object(rows)
    assert len(cells) == 3 * 2 * 4 and {c["n"] for c in cells} == {3}
    rake_draw = next(c for c in cells if (c["object"], c["action"], c["tool"]) == (
        "pear", "draw", "rake"))
    dx = [r["dx"] for r in rows if (r["object"], r["action"], r["manipulator"]) == (
        "pear", "draw", "rake")]
    mean = sum(dx) / 3
    assert rake_draw["dx_mean"] == pytest.approx(mean, abs=1e-12)
    assert rake_draw["dx_sd"] == pytest.approx(math.sqrt(sum((x - mean) ** 2 for x in dx) / 2))
    assert [c["object"] for c in cells[:12]] == ["pear"] * 12


def test_tool_selection_per_object_against_the_measured_success(tool_run):
    selection = object_selection(tool_run)
    assert len(selection.choices) == 2 * 4
    draw = next(c for c in selection.choices if (c.object, c.action) == ("pear", "draw"))
    assert set(draw.scores) == {"stick", "rake", "hook"}
    assert all(0.0 <= s <= 1.0 for s in draw.scores.values())
    assert sum(n for _, n in draw.measured.values()) == 9
    # the synthetic rake draws +10 cm (the others about 0): it succeeds most, and is selected
    assert draw.best_measured == ("rake",) and draw.selected == ("rake",)
    k, n, ties = selection.agreement
    assert n == 8 and 0 <= k <= n - ties
    # tools the network scores alike are no choice: listed together, never one of them
    tie = ObjectChoice("pear", "push", {"stick": 1.0, "rake": 1.0, "hook": 0.5},
                       {"stick": (1, 2), "rake": (2, 2), "hook": (0, 2)})
    assert tie.selected == ("stick", "rake") and tie.best_measured == ("rake",)
    assert "| stick, rake (alike) | rake |" in selection_per_object_table(
        ObjectSelection((tie,)))
    lines = per_object_sections(ok_trials(tool_run.trials()).to_pylist(), selection, "g.png")
    text = "\n".join(lines)
    assert "## Effects per object" in text and "## Tool selection per object" in text
    assert f"Of {n} cases the network picks one tool in {n - ties} " in text
    assert f"one of them, in {k})" in text
    assert re.search(r"\| pear \| draw \| .* \| rake \| rake \|", text)


def test_the_report_sections_and_the_grid_are_written(tool_run):
    lines = write_per_object_report(tool_run, "synthetic")
    assert tool_run.figure("object_effects.png").stat().st_size > 10_000
    assert "![effects per object](object_effects.png)" in lines


@pytest.mark.slow
def test_reproduce_runs_the_design_and_writes_its_report(tmp_path):
    from icub_aff_sim.pipeline.reproduce import reproduce

    present = [o for o in DESIGN_OBJECTS if o in OBJECTS]
    summary = reproduce(restricted(tmp_path, present, repetitions=1), tmp_path / "run",
                        workers=2, progress=False)
    run = RunDir(tmp_path / "run")
    assert run.trials().num_rows == 3 * len(present) * 4
    text = summary.report.read_text()
    for heading in ("## Effects per object", "## Tool selection per object", "## Effect prediction"):
        assert heading in text
    assert run.figure("object_effects.png").exists()
    assert "80% tool / 20% tool" in text
    # the run in the 2016 layout too: importing it gives back its ok trials
    back = import_any_published(run.published2016_dir, tmp_path / "back")
    assert back.layout == "2016"
    key = ("manipulator", "object", "action", "init_x", "init_y", "final_x", "final_y")

    def cells(rows):
        return sorted(tuple(r[k] for k in key) for r in rows)

    assert cells(RunDir(tmp_path / "back").trials().to_pylist()) == cells(
        ok_trials(run.trials()).to_pylist())
