"""`reproduce` end to end on the smoke campaign, and the golden test on predicted effect bins.

The golden file tests/data/regress_smoke.json pins what the network predicts for every
manipulator x object x action of the smoke campaign. A change to the simulator, the
imagination or the learning that changes a prediction fails here; when the change is
intended, rewrite it with
    icub-aff-sim regress RUN --golden tests/data/regress_smoke.json --update
(after `icub-aff-sim reproduce --config experiments/smoke.toml --out RUN`).
"""

import json
import re
from pathlib import Path

import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.core import numerics
from icub_aff_sim.pipeline.film import read_video
from icub_aff_sim.pipeline.imagine import fingerprint
from icub_aff_sim.pipeline.reproduce import reproduce
from icub_aff_sim.storage.tables import read_trials

ROOT = Path(__file__).parents[2]
GOLDEN = ROOT / "tests" / "data" / "regress_smoke.json"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    summary = reproduce(ROOT / "experiments" / "smoke.toml", out, workers=1, progress=False)
    return out, summary


def test_reproduce_writes_every_stage(run):
    out, summary = run
    for rel in ("views/views.parquet", "views/contact_sheet.png", "manifest.json",
                "affordances.parquet", "report/metrics.json", "report/report.md",
                "report/effects.png", "report/contact_sheet.png",
                "published/cont_eff_noheader.txt", "published/tool_cont_eff_noheader.txt"):
        assert (out / rel).exists(), rel
    assert list((out / "trials").glob("part-*.parquet"))
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    assert set(metrics["accuracy"]) == {"hand_hand", "tool_tool", "hand_tool"}
    assert set(metrics["selection"]["hand_tool"]["draw"]) == {"rake"}
    report = (out / "report" / "report.md").read_text()
    assert "![effects](effects.png)" in report and "measured draw success" in report
    # 2 trials per cell: the taps and the rake's draw went the right way (with the robot's
    # own noise a straight hand's draw sometimes drags the object: 2 trials cannot say)
    assert re.search(r"\b[34] of 4 cells agree", report)
    for cell in ("straight  ylego  tapFromLeft", "rake      ylego  tapFromLeft", "rake      ylego  draw"):
        line = next(x for x in report.splitlines() if x.startswith(cell))
        assert " yes " in line + " ", line
    # the spreads beside the means: the sd ratio per cell and the median per kind
    assert "Spread of the effects: median over cells and both axes" in report
    assert "median spread ratio (sim sd / real sd), hands:" in report
    assert "median spread ratio (sim sd / real sd), tools:" in report
    # the views' descriptor means beside the published ones, next to the effect table
    assert "## The silhouettes against the real iCub's" in report
    assert "hands: " in report and " of 5 means within 0.05" in report
    # one replayed clip per manipulator (draw; smoke has no pear: ylego), beside the effects
    for tid in ("straight-ylego-draw-000", "rake-ylego-draw-000"):
        assert f"![{tid}](clips/{tid}.gif)" in report
        frames, size = read_video(out / "report" / "clips" / f"{tid}.gif")
        assert size == (160, 120) and frames > 50
    assert "equal to the stored one in 2 of 2" in summary.stages["clips"]


def test_reproduce_again_reuses_everything(run, monkeypatch):
    import icub_aff_sim.storage.rundir as rundir

    reads = []
    real_read = rundir.read_trial_parts
    monkeypatch.setattr(rundir, "read_trial_parts", lambda *a, **k: reads.append(1) or real_read(*a, **k))
    out, _ = run
    again = reproduce(ROOT / "experiments" / "smoke.toml", out, workers=1, progress=False)
    # every stage (campaign, clips, learning, export, report) shares one reading of the trials
    assert len(reads) == 1
    assert again.stages["imagination"].startswith("reused")
    assert "0 trials run" in again.stages["campaign"]
    assert "2 reused" in again.stages["clips"]


def test_views_made_by_another_simulator_are_rendered_again(run):
    # the views' stamp names what rendered them; a stamp from before a change to the
    # imagination's code or assets does not hide that change
    out, _ = run
    stamp = out / "views" / "imagination.json"
    made = json.loads(stamp.read_text())
    assert made["simulator"] == fingerprint()
    stamp.write_text(json.dumps({**made, "simulator": "0123456789abcdef"}))
    again = reproduce(ROOT / "experiments" / "smoke.toml", out, workers=1, progress=False)
    assert again.stages["imagination"].startswith("rendered")
    assert json.loads(stamp.read_text())["simulator"] == fingerprint()


def test_golden_predicted_effect_bins(run, capsys):
    out, _ = run
    # pinned numerics and the tested MuJoCo: the trials are the golden run's bit for bit,
    # so every prediction is compared strictly; elsewhere the trials differ by numerical
    # noise, judged as such
    strict = ["--tolerance", "1e-6"] if numerics.status().tested else []
    code = main(["regress", str(out), "--golden", str(GOLDEN), *strict])
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    if strict:
        assert "trials identical" in printed.out or "match" in printed.out


def test_regress_lists_changed_predictions(run, tmp_path, capsys):
    out, _ = run
    golden = json.loads(GOLDEN.read_text())
    tampered = tmp_path / "golden.json"
    text = json.dumps(golden)
    # move one prediction to another bin
    first = next(iter(golden["predictions"])) if "predictions" in golden else None
    assert first is not None
    golden["predictions"][first]["bins"] = [(b + 1) % 5 for b in golden["predictions"][first]["bins"]]
    tampered.write_text(json.dumps(golden))
    assert text != tampered.read_text()
    assert main(["regress", str(out), "--golden", str(tampered), "--tolerance", "1e-6"]) == 1
    assert first in capsys.readouterr().out


def test_reproduce_real_adds_the_transfer_section(run, tmp_path):
    from synthetic import write_synthetic_published

    out, _ = run
    real = write_synthetic_published(tmp_path / "real-data", seed=0, reps=1)
    summary = reproduce(ROOT / "experiments" / "smoke.toml", out, workers=1, progress=False,
                        real=real)
    assert "imported into" in summary.stages["transfer"]
    report = (out / "report" / "report.md").read_text()
    assert "## From simulation to the real robot" in report
    assert "| hand -> tool |" in report and "![sim to real](transfer-real.png)" in report
    assert (out / "report" / "transfer-real.png").exists()
    # the tool views' yardstick against the real run's, as `fidelity --against-views` has it
    from icub_aff_sim.analysis.report import view_yardstick_section
    from icub_aff_sim.learning.view_swap import view_yardstick

    section = "\n".join(view_yardstick_section(view_yardstick(out, out / "real")))
    assert "## Our tool views against the robot's" in report and section in report
    assert "| draw | rake |" in section and "| draw | stick |" not in section  # the smoke tool
    assert summary.stages["tool views against the robot's"].startswith("rake draw ")
    result = json.loads((out / "report" / "transfer-real.json").read_text())
    assert result["test"] == str(out / "real") and result["accuracy"]["hand_tool"] is not None
    assert set(result["measured_success"]["draw"]) == {"stick", "hook", "rake"}
    # an imported run is used as it is
    again = reproduce(ROOT / "experiments" / "smoke.toml", out, workers=1, progress=False,
                      real=out / "real")
    assert again.stages["transfer"].startswith(f"real robot's run {out / 'real'}")
    assert json.loads((out / "report" / "transfer-real.json").read_text())["accuracy"] == \
        result["accuracy"]
    # the smoke run's metrics carry the baseline and the simulator's measured success
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    rake = [r for r in read_trials(out).to_pylist()
            if r["trial_id"].startswith("rake-ylego-draw") and r["status"] == "ok"]
    assert metrics["measured_success"]["draw"]["rake"] == sum(r["dx"] >= 0.025 for r in rake) / len(rake)
    assert metrics["baseline_action_only"]["hand_tool"] is not None


def test_reproduce_refuses_a_bad_real_path_before_any_work(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "--config", str(ROOT / "experiments" / "smoke.toml"), "--out",
                 str(out), "--real", str(tmp_path / "nothing"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--real" in err and "nothing does not exist" in err
    assert not out.exists()
