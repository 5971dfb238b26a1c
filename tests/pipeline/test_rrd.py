"""Rerun recordings of trials and views, read back with rerun's own reader: the entity
paths, one frame per control period, the same trial from its trajectory or simulated
again, and bad arguments refused in one line."""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import pyarrow.compute as pc
import pytest

from configs import campaign_toml
from icub_aff_sim.cli import main
from icub_aff_sim.sim.trajectory_table import read_trajectories

rerun = pytest.importorskip("rerun")
TID = "rake-ylego-draw-000"
#: the entities logged at every control period of a trial
PER_PERIOD = ("world/object_path", "world/contacts", "phase", "eye/image")


def _chunks(path: Path) -> tuple[Counter, Counter]:
    """Rows per entity path: (on a timeline, static)."""
    from rerun.chunk import RrdReader

    timed, static = Counter(), Counter()
    for chunk in RrdReader(path).stream():
        (static if chunk.is_static else timed)[chunk.entity_path.lstrip("/")] += chunk.num_rows
    return timed, static


def _column(path: Path, entity: str, column: str) -> list:
    """The values of ``column`` (e.g. ``Transform3D:translation``) of ``entity`` on sim_time."""
    from rerun.chunk import RrdReader

    values = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path.lstrip("/") == entity and not chunk.is_static:
            batch = chunk.to_record_batch()
            names = [n for n in batch.schema.names if n.endswith(column)]
            values += batch.column(names[0]).to_pylist()
    return values


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One rake draw on the lego, collected with --record."""
    root = tmp_path_factory.mktemp("rrd")
    (root / "c.toml").write_text(campaign_toml("rrd", 7, ["rake"], ["ylego"], ["draw"]))
    assert main(["collect", "--config", str(root / "c.toml"), "--out", str(root / "run"),
                 "--workers", "1", "--record", "--quiet"]) == 0
    return root / "run"


@pytest.fixture(scope="module")
def recordings(run, tmp_path_factory):
    """(every recorded trial of the run from its trajectory, the trial replayed: simulated)."""
    out = tmp_path_factory.mktemp("out")
    assert main(["export-rerun", str(run), "--out", str(out / "recorded.rrd"),
                 "--size", "64x48", "--quiet"]) == 0
    assert main(["replay", str(run), TID, "--rerun", str(out / "simulated.rrd"),
                 "--size", "64x48"]) == 0
    assert not (out / f"{TID}.mp4").exists()
    return out / "recorded.rrd", out / "simulated.rrd"


def test_a_recording_holds_every_body_and_a_frame_per_control_period(run, recordings):
    periods = pc.sum(pc.equal(read_trajectories(run, [TID])["trial_id"], TID)).as_py()
    assert periods > 100  # 25 Hz over the settle, the action and the return
    for path in recordings:
        timed, static = _chunks(path)
        for entity in PER_PERIOD:
            assert timed[f"{TID}/{entity}"] == periods, entity
        bodies = [e for e in timed if e.startswith(f"{TID}/world/bodies/")]
        assert len(bodies) > 30  # the torso, arm, hand, head, the rake, the object
        assert {timed[b] for b in bodies} == {periods}
        geoms = {e for e in static if "/geom_" in e}
        assert len(geoms) > 30
        assert any("rake" in g for g in geoms) and any("ylego" in g for g in geoms)


def test_the_trajectory_and_the_simulation_put_the_object_in_the_same_places(recordings):
    recorded, simulated = (_column(p, f"{TID}/world/object_path", "strips")
                           for p in recordings)
    assert len(recorded) == len(simulated)
    start, end = recorded[-1][0][0], recorded[-1][0][-1]
    assert abs(end[0] - start[0]) + abs(end[1] - start[1]) > 0.01  # the draw moved the lego
    import numpy as np

    # float32 at rest in both: the samples are the same trial's
    assert np.array_equal(np.asarray(recorded[-1][0]), np.asarray(simulated[-1][0]))


def test_contacts_are_logged_while_the_rake_touches_the_object(run, recordings):
    # the trial's flag is the contacts its last physics step began with, the recording's are
    # the geometry at the sample's pose, one step later: they may part where a contact
    # flickers as it begins or ends (a touch that lasts the period's last step alone), within
    # two samples (80 ms) of one the recording shows touching, and nowhere else
    touching = read_trajectories(run, [TID]).column("contact").to_pylist()
    counts = [len(v or []) for v in _column(recordings[0], f"{TID}/world/contacts", "positions")]
    assert len(counts) == len(touching)
    assert 0 < sum(touching) < len(touching)
    logged = [n > 0 for n in counts]
    apart = [i for i, (a, b) in enumerate(zip(logged, touching, strict=True)) if a != b]
    assert len(apart) <= 0.02 * len(touching), apart
    assert all(any(logged[max(0, i - 2):i + 3]) for i in apart), apart


def test_with_no_trial_named_every_recorded_trial_is_exported(recordings):
    timed, _ = _chunks(recordings[0])
    assert {e.split("/")[0] for e in timed} == {TID}


def test_imagine_rerun_logs_each_view_with_its_descriptors(tmp_path, capsys):
    from icub_aff_sim.core.names import DESCRIPTORS

    assert main(["imagine", "pear", "rake", "--views", "2", "--size", "96x72", "--out",
                 str(tmp_path / "v"), "--rerun", str(tmp_path / "v.rrd"), "--quiet"]) == 0
    timed, _ = _chunks(tmp_path / "v.rrd")
    for shape in ("pear", "rake"):
        assert timed[f"views/{shape}/silhouette"] == 2
        assert timed[f"views/{shape}/descriptors"] == 2
        for name in DESCRIPTORS:
            assert timed[f"views/{shape}/descriptors/{name}"] == 2


@pytest.mark.parametrize("argv, message", [
    (["export-rerun", "{run}", "nope-ylego-draw-000", "--out", "{tmp}/x.rrd"], "has no trial"),
    (["export-rerun", "{run}", "--out", "{tmp}/x.mp4"], "must end in .rrd"),
    (["export-rerun", "{run}", "--out", "{tmp}/folder.rrd"], "is a directory"),
    (["export-rerun", "{tmp}", "--out", "{tmp}/x.rrd"], "not a run"),
    (["export-rerun", "{run}", "--out", "/proc/x.rrd"], "not writable"),
    (["replay", "{run}", TID, "--rerun", "{tmp}/x.txt"], "--rerun must end in .rrd"),
    (["imagine", "pear", "--out", "{tmp}/v", "--rerun", "{tmp}/folder.rrd"], "is a directory"),
])
def test_bad_arguments_are_one_line_and_write_nothing(run, tmp_path, argv, message, capsys):
    (tmp_path / "folder.rrd").mkdir()
    assert main([a.format(run=run, tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.rrd"]


def test_without_rerun_sdk_the_commands_say_how_to_install_it(run, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    for argv in (["export-rerun", str(run), TID, "--out", str(tmp_path / "x.rrd")],
                 ["replay", str(run), TID, "--rerun", str(tmp_path / "x.rrd")],
                 ["imagine", "pear", "--out", str(tmp_path / "v"), "--rerun", str(tmp_path / "x.rrd")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "pip install 'icub-aff-sim[rerun]'" in err, err
    assert not list(tmp_path.iterdir())
