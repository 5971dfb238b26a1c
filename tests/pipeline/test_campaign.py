"""Campaigns: stable ids and seeds, identical tables for any executor, resume after kill -9."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from configs import campaign_toml
from icub_aff_sim.cli import main
from icub_aff_sim.config import config_from_table, load_config, parse_config
from icub_aff_sim.pipeline.campaign import run_campaign, trial_seed, trial_specs
from icub_aff_sim.sim.trial import simulator_fingerprint
from icub_aff_sim.storage.tables import read_trials

TINY = campaign_toml("tiny", 3, ["straight", "rake"], ["ylego"], ["tapFromLeft", "draw"])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return load_config(path)


@pytest.fixture(scope="module")
def reference(tiny, tmp_path_factory):
    run = tmp_path_factory.mktemp("ref")
    run_campaign(tiny, run, workers=1, progress=False)
    return read_trials(run)


def test_ids_and_seeds_are_stable(tiny):
    specs = trial_specs(tiny)
    assert [s.trial_id for s in specs] == [
        "straight-ylego-tapFromLeft-000", "straight-ylego-draw-000",
        "rake-ylego-tapFromLeft-000", "rake-ylego-draw-000",
    ]
    assert specs[0].seed == trial_seed(3, "straight-ylego-tapFromLeft-000") == 3628117526694009064
    assert len({s.seed for s in specs}) == 4


def test_reference_run_is_complete_and_ok(reference, tmp_path):
    assert reference.num_rows == 4
    assert set(reference.column("status").to_pylist()) == {"ok"}
    rows = {r["trial_id"]: r for r in reference.to_pylist()}
    # with the robot's own noise (docs/calibration/noise.md) this seed's rake draw lands short
    # of the object: a full simulation, not an effect to pin (tests/sim/test_trial.py pins the
    # directions)
    assert rows["rake-ylego-draw-000"]["sim_time"] > 5.0
    assert rows["straight-ylego-tapFromLeft-000"]["dy"] > 0.05


def test_two_workers_give_the_same_table(tiny, reference, tmp_path):
    run_campaign(tiny, tmp_path, workers=2, progress=False)
    assert read_trials(tmp_path).equals(reference)


def test_ray_gives_the_same_table(tiny, reference, tmp_path):
    pytest.importorskip("ray", reason="ray is in the test extras; install with .[test]")
    from loopback import run_python, unavailable

    if (why := unavailable()) is not None:
        pytest.skip(why)
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    code = ("import sys; from icub_aff_sim.pipeline.campaign import run_campaign; "
            "from icub_aff_sim.config import load_config; "
            "run_campaign(load_config(sys.argv[1]), sys.argv[2], workers=2, executor='ray', "
            "progress=False)")
    done = run_python(["-c", code, str(cfg), str(tmp_path / "run")], timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert read_trials(tmp_path / "run").equals(reference)


def test_resume_finishes_with_one_row_per_trial(tiny, reference, tmp_path):
    first = run_campaign(tiny, tmp_path, workers=1, limit=1, progress=False)
    assert first.ran == 1 and read_trials(tmp_path).num_rows == 1
    second = run_campaign(tiny, tmp_path, workers=1, progress=False)
    assert second.skipped == 1 and second.ran == 3
    assert read_trials(tmp_path).equals(reference)
    again = run_campaign(tiny, tmp_path, workers=1, progress=False)
    assert again.ran == 0


def test_kill_9_then_rerun_gives_the_uninterrupted_table(tiny, reference, tmp_path):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    run = tmp_path / "run"
    cmd = [sys.executable, "-m", "icub_aff_sim.cli", "collect", "--config", str(cfg),
           "--out", str(run), "--workers", "1", "--quiet"]
    env = dict(os.environ, ICUB_AFF_SIM_FLUSH_EVERY="1")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((run / "trials").glob("part-*.parquet"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    written = read_trials(run).num_rows
    assert 0 < written < 4  # killed mid-campaign
    assert subprocess.run(cmd, env=env).returncode == 0
    assert read_trials(run).equals(reference)


def test_manifest_and_refusing_another_experiment(tiny, tmp_path, capsys):
    run_campaign(tiny, tmp_path, workers=1, limit=0, progress=False)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["format_version"] == 2 and manifest["config_hash"] == tiny.digest()
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace("seed = 3", "seed = 4"))
    assert main(["collect", "--config", str(other), "--out", str(tmp_path), "--quiet"]) == 2
    assert "holds a different experiment" in capsys.readouterr().err


def test_trials_of_another_simulator_are_not_mixed(tiny, tmp_path, capsys):
    # a run's manifest names the simulator that made its trials; once the physics' code
    # or assets change, collecting more into it is refused (one line, exit 2), never mixed
    run_campaign(tiny, tmp_path, workers=1, limit=1, progress=False)
    path = tmp_path / "manifest.json"
    manifest = json.loads(path.read_text())
    assert manifest["simulator"] == simulator_fingerprint() and len(manifest["simulator"]) == 16
    manifest["simulator"] = "0123456789abcdef"  # as if written before a physics change
    path.write_text(json.dumps(manifest))
    assert main(["collect", "--config", str(tiny.source), "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds trials of another simulator" in err and "\n" not in err.strip()
    assert read_trials(tmp_path).num_rows == 1  # nothing lost, nothing added


@pytest.mark.parametrize(
    "text, message",
    [
        (TINY.replace('"rake"', '"spoon"'), "unknown manipulator 'spoon'; known manipulators"),
        (TINY.replace('["ylego"]', '["banana"]'), "unknown object 'banana'; known objects"),
        (TINY.replace('"draw"', '"poke"'), "unknown action 'poke'; known actions"),
        (TINY.replace("repetitions = 1", "repetitions = -2"), "repetitions must be at least 1, got -2"),
        (TINY.replace("seed = 3", "seed = [3"), "is not valid TOML"),
        (TINY + "\n[noise]\nofset_sd = 0.1\n", "unknown key(s) ofset_sd"),
        (TINY + "\n[noise]\nmass_range = [1.2, 0.8]\n", "each range must be [low, high]"),
    ],
)
def test_bad_configs_are_refused_before_any_work(text, message, tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert main(["collect", "--config", str(cfg), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not (tmp_path / "run").exists()


def test_corrupt_part_file_is_named(tiny, tmp_path):
    run_campaign(tiny, tmp_path, workers=1, limit=1, progress=False)
    part = next((tmp_path / "trials").glob("part-*.parquet"))
    part.write_bytes(b"not parquet")
    with pytest.raises(Exception, match="part-.*parquet is damaged .*move it out of"):
        read_trials(tmp_path)


def test_shipped_configs_are_valid():
    root = Path(__file__).parents[2] / "experiments"
    paper = load_config(root / "paper.toml")
    assert len(trial_specs(paper)) == 480
    assert len(trial_specs(load_config(root / "smoke.toml"))) == 8
    soak = load_config(root / "soak.toml")  # the paper's design, every noise widened
    assert len(trial_specs(soak)) == 2016
    assert soak.noise.hand_region == pytest.approx(
        [v + d for v, d in zip(paper.noise.hand_region, (-0.04, 0.04, -0.04, 0.04), strict=True)])
    assert (soak.noise.friction_range, soak.noise.mass_range) == ((0.4, 1.6), (0.5, 1.5))
    assert parse_config(TINY).campaign.actions == ("tapFromLeft", "draw")


@pytest.mark.parametrize("name", ["paper", "smoke", "tools", "soak"])
def test_the_manifests_resolved_config_gives_the_same_experiment(name):
    # a run keeps config.as_dict() in its manifest; replay falls back on it
    config = load_config(Path(__file__).resolve().parents[2] / "experiments" / f"{name}.toml")
    again = config_from_table(json.loads(json.dumps(config.as_dict())), "manifest.json")
    assert again.digest() == config.digest()
    assert (again.noise, again.learning, again.views, again.tool_family) == \
        (config.noise, config.learning, config.views, config.tool_family)

