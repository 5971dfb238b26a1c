"""The generated tool family: deterministic generation, refusals, the run's catalog,
and the tool benchmark through reproduce on a tiny family."""

import dataclasses
import json
import pickle
from pathlib import Path

import mujoco
import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.config import ToolFamilyConfig, load_config, parse_config
from icub_aff_sim.core.errors import ConfigError, ToolGeometryError, UnknownNameError
from icub_aff_sim.core.names import MANIPULATORS, manipulator
from icub_aff_sim.models.catalog import ToolCatalog
from icub_aff_sim.models.props import TOOL_SPECS, ToolSpec
from icub_aff_sim.pipeline.campaign import trial_specs
from icub_aff_sim.sim import tool_family as fam

ROOT = Path(__file__).parents[2]
TINY = ROOT / "tests" / "data" / "family_tiny.toml"

BASE = """
[experiment]
name = "f"
[campaign]
manipulators = ["straight", "stick"]
objects = ["pear"]
actions = ["draw", "push"]
repetitions = 3
"""


def _fresh(cfg: ToolFamilyConfig) -> fam.ToolFamily:
    return fam.generate_family.__wrapped__(cfg)  # not the process cache


def test_generation_is_deterministic_and_seeded():
    cfg = ToolFamilyConfig(count=6, seed=3)
    a, b = _fresh(cfg), _fresh(cfg)
    assert a.names == b.names == tuple(f"gen-{i:03d}" for i in range(6))
    assert fam.family_table(a) == fam.family_table(b)
    assert [a.xml(t) for t in a.tools] == [b.xml(t) for t in b.tools]
    other = _fresh(ToolFamilyConfig(count=6, seed=4))
    assert fam.family_table(other) != fam.family_table(a)
    for t in a.tools:  # every model compiles, its effector at the shaft's end
        m = mujoco.MjModel.from_xml_string(a.xml(t))
        assert m.site("effector").pos[2] == pytest.approx(-t.spec.shaft_length, abs=1e-6)


def test_plan_offsets_of_the_builtin_tools_come_out_of_the_geometry():
    # the hand-set z shifts of actions.py (stick -0.015, rake 0) follow from the rule
    assert fam.check_tool(TOOL_SPECS["stick"]) == (-0.015, 0.0)
    z, clearance = fam.check_tool(TOOL_SPECS["rake"])
    assert z == pytest.approx(0.0, abs=1e-3) and 0.035 <= clearance <= 0.045


def test_a_head_that_hits_the_hand_is_refused_in_one_line():
    spec = ToolSpec("bad", 0.12, 0.05, 0.01, 0.05, "angled", head_length=0.12, head_angle=170.0)
    with pytest.raises(ToolGeometryError, match="hits the hand") as exc:
        fam.check_tool(spec)
    assert "\n" not in str(exc.value)
    # a config from which no candidate passes is refused, naming the reason
    text = BASE + """
[tool_family]
count = 2
heads = ["angled"]
shaft_length = [0.1, 0.12]
head_length = [0.1, 0.12]
head_angle = [165.0, 175.0]
"""
    with pytest.raises(ConfigError, match="hits the hand") as exc:
        _fresh(parse_config(text).tool_family)
    assert "\n" not in str(exc.value)


def test_rejected_candidates_are_listed_with_their_reason():
    cfg = ToolFamilyConfig(count=4, seed=0, heads=("angled",), shaft_length=(0.12, 0.2),
                           head_length=(0.08, 0.12), head_angle=(120.0, 175.0))
    f = _fresh(cfg)
    assert len(f.tools) == 4 and f.rejected
    table = fam.family_table(f).decode().splitlines()
    rejected = [row for row in table if ",rejected," in row]
    assert len(rejected) == len(f.rejected) and all("hits the hand" in r for r in rejected)


@pytest.mark.parametrize("key, value, message", [
    ("shaft_length", "[0.3, 0.2]", "range"),
    ("radius", "[0.001, 0.01]", "within"),
    ("heads", '["hook", "spoon"]', "unknown head"),
    ("prefix", '"Gen-"', "prefix"),
    ("count", "0", "at least 1"),
    ("head_weights", "[1, 2]", "head_weights must be 4 weights"),
    ("head_weights", "[0, 0, 0, 0]", "not all 0"),
    ("colour", '"red"', "unknown key"),
])
def test_invalid_family_settings_are_one_line_errors(key, value, message, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BASE + f"\n[tool_family]\n{key} = {value}\n")
    with pytest.raises(ConfigError, match=message):
        load_config(path)
    assert main(["collect", "--config", str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[tool_family]" in err


def test_old_configs_keep_their_hash_and_tools_repeat_as_asked():
    # pinned: the committed configs' digests; keys a config does not set ([tool_family],
    # tool_repetitions) do not enter its digest
    assert load_config(ROOT / "experiments" / "paper.toml").digest() == "a2d1d1871f06d7fd"
    assert load_config(ROOT / "experiments" / "smoke.toml").digest() == "196daec893d03462"
    cfg = parse_config(BASE.replace("repetitions = 3", "repetitions = 3\ntool_repetitions = 2")
                       + "\n[tool_family]\ncount = 3\n")
    specs = trial_specs(cfg)
    by = {}
    for s in specs:
        by[s.manipulator] = by.get(s.manipulator, 0) + 1
    assert by == {"straight": 6, "stick": 4, "gen-000": 4, "gen-001": 4, "gen-002": 4}
    assert cfg.digest() != parse_config(BASE).digest()


def test_a_catalog_knows_its_family_and_no_other(tmp_path):
    """Two runs' catalogs side by side in one process: each knows its own generated tools,
    the built-in names know none, and nothing global changed."""
    cfg = parse_config(BASE + "\n[tool_family]\ncount = 2\n").tool_family
    a = fam.prepare_family(cfg, tmp_path / "a")
    b = fam.prepare_family(dataclasses.replace(cfg, prefix="other", count=1), tmp_path / "b")
    assert a.family_names == ("gen-000", "gen-001") and b.family_names == ("other-000",)
    assert a.manipulator("gen-001").is_tool and a.manipulator("gen-001").family
    assert a.model_path("gen-001") == tmp_path / "a" / "assets" / "tools" / "gen-001.xml"
    assert a.model_path("stick") is None and a.manipulator("stick").published_id == 9
    with pytest.raises(UnknownNameError, match="known manipulators: straight") as exc:
        b.manipulator("gen-001")
    assert "other-000" in str(exc.value) and "gen-000" not in str(exc.value)
    with pytest.raises(UnknownNameError):
        manipulator("gen-001")  # the built-in names are read-only
    assert "gen-001" not in MANIPULATORS
    with pytest.raises(TypeError):
        MANIPULATORS["gen-009"] = MANIPULATORS["stick"]
    assert ToolCatalog.of_run(tmp_path / "a") == a  # read back from the run's family.csv
    assert pickle.loads(pickle.dumps(a)) == a  # workers receive it
    assert ToolCatalog.of_run(tmp_path / "nothing") == ToolCatalog.builtin()


def test_tools_toml_has_the_benchmark_design():
    cfg = load_config(ROOT / "experiments" / "tools.toml")
    specs = trial_specs(cfg)
    assert len(specs) == 240 + 120 + 24 * 2 * 4 * 5
    assert cfg.tool_family.count >= 24


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    from icub_aff_sim.pipeline.reproduce import reproduce

    out = tmp_path_factory.mktemp("family")
    summary = reproduce(TINY, out, workers=1, progress=False)
    return out, summary


def test_a_tiny_family_runs_through_reproduce(tiny_run):
    out, summary = tiny_run
    tools = out / "assets" / "tools"
    assert sorted(p.name for p in tools.iterdir()) == ["family.csv", "gen-000.xml", "gen-001.xml"]
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    bench = metrics["tool_benchmark"]
    assert list(bench) == ["draw"]
    draw = bench["draw"]
    assert set(draw["tools"]) == {"gen-000", "gen-001"}
    for t in draw["tools"].values():
        assert 0.0 <= t["score"] <= 1.0 and t["success"] in (0.0, 1.0) and t["trials"] == 1
        assert t["parameters"]["head"] in ("none", "hook", "rake", "angled")
    assert {"auc", "spearman", "top5_precision"} <= set(draw["baseline_tool_trained"])
    # the hand-trained network is the evaluate's: trained on every hand trial
    assert metrics["tool_benchmark_settings"]["networks"]["hand_trained"] == "models/hand_100.json"
    report = (out / "report" / "report.md").read_text()
    assert "Tools the robot never saw" in report and "| gen-00" in report
    assert (out / "report" / "family.png").stat().st_size > 1000
    assert (out / "report" / "tool_benchmark.png").stat().st_size > 1000
    # the family tools were imagined with everything else
    views = (out / "views" / "views.csv").read_text()
    assert '"gen-000"' in views and '"gen-001"' in views


def test_pool_workers_receive_the_catalog(tiny_run, tmp_path):
    """The family's trials on two local workers (pool processes that know the generated
    tools only from the catalog they are handed) are the rows of the one-worker run."""
    from icub_aff_sim.pipeline.campaign import run_campaign
    from icub_aff_sim.storage.tables import read_trials

    out, _ = tiny_run
    summary = run_campaign(load_config(TINY), tmp_path / "two", workers=2, progress=False)
    assert summary.counts["ok"] == 4
    rows = {r["trial_id"]: r for r in read_trials(tmp_path / "two").to_pylist()}
    once = {r["trial_id"]: r for r in read_trials(out).to_pylist()}
    assert {t for t in rows if t.startswith("gen-")} == {"gen-000-ylego-draw-000",
                                                          "gen-001-ylego-draw-000"}
    assert {t: (r["final_x"], r["final_y"]) for t, r in rows.items()} == {
        t: (r["final_x"], r["final_y"]) for t, r in once.items()}


def test_commands_on_the_run_know_its_family(tiny_run, capsys):
    out, _ = tiny_run
    assert main(["predict", str(out), "--manipulator", "gen-001", "--object", "ylego",
                 "--action", "draw", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["manipulator"] == "gen-001"
    assert main(["predict", str(out), "--manipulator", "gen-777", "--object", "ylego",
                 "--action", "draw"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "gen-000, gen-001" in err


def test_select_ranks_the_family_too(tiny_run, capsys):
    out, _ = tiny_run
    assert main(["select", str(out), "--action", "draw"]) == 0
    printed = capsys.readouterr().out
    assert "rake" in printed and "gen-000" in printed and "gen-001" in printed


def test_head_weights_steer_the_mix_and_leave_unweighted_families_as_they_were():
    """[tool_family] head_weights (enough tools that cannot draw): weights of 0 never
    draw that head; equal weights and no weights are both uniform, but no weights keeps
    the unweighted draw (the families of configs without the key)."""
    sticks = _fresh(ToolFamilyConfig(count=6, seed=3, head_weights=(1.0, 0.0, 0.0, 0.0)))
    assert {t.spec.head for t in sticks.tools} == {"none"}
    heavy = _fresh(ToolFamilyConfig(count=24, seed=3, head_weights=(0.55, 0.1, 0.15, 0.2)))
    plain = _fresh(ToolFamilyConfig(count=24, seed=3))
    n_sticks = sum(t.spec.head == "none" for t in heavy.tools)
    assert n_sticks > sum(t.spec.head == "none" for t in plain.tools) and n_sticks >= 9
    assert fam.family_table(heavy) == fam.family_table(
        _fresh(ToolFamilyConfig(count=24, seed=3, head_weights=(0.55, 0.1, 0.15, 0.2))))
    cfg = parse_config(BASE + "\n[tool_family]\nhead_weights = [2, 1, 1, 1]\n")
    assert cfg.tool_family.head_weights == (2.0, 1.0, 1.0, 1.0)
    assert "head_weights" not in parse_config(BASE + "\n[tool_family]\n").as_dict()["tool_family"]
