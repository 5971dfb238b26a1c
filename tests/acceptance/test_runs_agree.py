"""The same experiment run twice, with one worker and with two, is the same run: byte-
identical generated tool models (every model and family.csv), identical trial rows and
an identical tool benchmark (metrics.json's ``tool_benchmark``)."""

import json
import math
from pathlib import Path

import pytest

from icub_aff_sim.pipeline.reproduce import reproduce
from icub_aff_sim.storage.tables import read_trials

TINY = Path(__file__).parents[1] / "data" / "family_tiny.toml"


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.glob("*")) if p.is_file()}


def _same_row(x: dict, y: dict) -> bool:
    """Equal rows; NaN (a trial that measured nothing) equals NaN."""
    return x.keys() == y.keys() and all(
        x[k] == y[k] or (isinstance(x[k], float) and math.isnan(x[k]) and math.isnan(y[k]))
        for k in x)


@pytest.mark.slow
def test_one_and_two_workers_give_the_same_run(tmp_path):
    a, b = tmp_path / "one", tmp_path / "two"
    reproduce(TINY, a, workers=1, progress=False)
    reproduce(TINY, b, workers=2, progress=False)

    ta, tb = _files(a / "assets" / "tools"), _files(b / "assets" / "tools")
    assert "family.csv" in ta and len(ta) >= 3  # the table and the two generated tools
    assert sorted(ta) == sorted(tb)
    assert [n for n in ta if ta[n] != tb[n]] == []

    ra = {r["trial_id"]: r for r in read_trials(a).to_pylist()}
    rb = {r["trial_id"]: r for r in read_trials(b).to_pylist()}
    assert len(ra) == 4 and sorted(ra) == sorted(rb)  # straight, rake and 2 generated tools
    assert [t for t in ra if not _same_row(ra[t], rb[t])] == []

    ma = json.loads((a / "report" / "metrics.json").read_text())["tool_benchmark"]
    mb = json.loads((b / "report" / "metrics.json").read_text())["tool_benchmark"]
    assert ma and ma == mb
