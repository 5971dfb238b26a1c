"""studies/accuracy_sources.py: the swaps it measures are the ones it names.

On a synthetic published dataset (tests/synthetic.py) imported as the robot's run, and a
"simulated" copy of it whose hands' taps and tool views differ: the study's first row is
the copy's own evaluation, its row with both the robot's effects and views is the robot's
run's to the digit, and a one-axis swap changes that axis in those cells only.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from icub_aff_sim.learning.experiments import evaluate_run
from icub_aff_sim.learning.metrics import EXPERIMENTS
from icub_aff_sim.learning.rows import load_views
from icub_aff_sim.storage.rundir import as_run
from icub_aff_sim.storage.tables import write_views

STUDIES = Path(__file__).parents[2] / "studies"
sys.path.insert(0, str(STUDIES))
import accuracy_sources  # noqa: E402


@pytest.fixture(scope="module")
def runs(imported, tmp_path_factory):
    """(the simulated copy, the robot's run): the copy's hand taps push 4 cm further in y
    and its tools' eccentricity is 0.2 higher."""
    _, real, _ = imported
    sim = tmp_path_factory.mktemp("sim") / "run"
    shutil.copytree(real, sim)
    trials = as_run(sim).trials().to_pylist()
    for r in trials:
        if r["manipulator"] in ("straight", "arched", "bent") and r["action"].startswith("tap"):
            r["dy"] += 0.04 if r["dy"] > 0 else -0.04
    schema = as_run(real).trials().schema
    for part in (sim / "trials").glob("*.parquet"):
        part.unlink()
    pq.write_table(pa.Table.from_pylist(trials, schema=schema), sim / "trials" / "part-sim.parquet")
    views = load_views(as_run(sim)).to_pylist()
    for v in views:
        if v["shape"] in ("stick", "rake", "hook"):
            v["eccentricity"] += 0.2
    write_views(pa.Table.from_pylist(views, schema=load_views(as_run(real)).schema), as_run(sim).views_dir)
    return sim, real


def percent(run) -> list[str]:
    m = evaluate_run(run)
    return [f"{100 * m.accuracy[e]:.1f}" for e in EXPERIMENTS]


def test_the_fully_swapped_row_is_the_robots_own_evaluation(runs, tmp_path):
    sim, real = runs
    out = subprocess.run([sys.executable, str(STUDIES / "accuracy_sources.py"), str(sim), str(real)],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    rows = {line.split("|")[0].strip(): line.split("|")[1:] for line in out if "|" in line}

    def accuracies(name):
        return [cell.split()[0] for cell in rows[name]]

    assert accuracies("SIM as it is") == percent(sim)
    assert accuracies("the robot's effects and views (the real pipeline)") == percent(real)
    # the copy's taps were made more predictable: the robot's hand effects change hand/hand
    assert accuracies("the robot's hands' effects") != accuracies("SIM as it is")


def test_a_one_axis_swap_takes_the_robots_values_in_those_cells_only(runs):
    sim, real = runs
    s, r = as_run(sim).trials().to_pylist(), as_run(real).trials().to_pylist()
    patterns, axis = accuracy_sources.parse_filter("straight,bent:*:tapFrom*@dy")
    out = accuracy_sources.swapped_trials(s, r, patterns, axis)
    assert len(out) == len(s)
    robot = {}
    for row in r:
        if row["status"] == "ok":
            robot.setdefault((row["manipulator"], row["object"], row["action"]), []).append(row["dy"])
    swapped = 0
    for before, after in zip(s, out, strict=True):
        cell = (before["manipulator"], before["object"], before["action"])
        assert after["dx"] == before["dx"]
        if before["manipulator"] in ("straight", "bent") and before["action"].startswith("tap"):
            values = robot[cell]
            assert after["dy"] == values[before["repetition"] % len(values)]
            swapped += 1
        else:
            assert after["dy"] == before["dy"]
    assert swapped > 0


@pytest.mark.parametrize("text", ["straight:pear", "a:b:c@dz", "::tap", "straight:pear:tap@"])
def test_a_malformed_cell_filter_is_refused_in_one_line(text):
    with pytest.raises(ValueError, match="bad --cells filter"):
        accuracy_sources.parse_filter(text)
