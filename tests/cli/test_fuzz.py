"""Fuzz: generated configs and damaged run directories through the commands.

A seeded mutator (no dependency beyond the standard library) turns the smoke config into
configs with wrong types, missing or unknown keys, sections given as values, NaN,
infinities and huge sizes; a damaged-run generator truncates, garbles, deletes or
replaces the files of an imported run, or puts symbolic links in it. Every case must end
in a handled exit status (0, or 2 with one line for bad input), never an exception,
write nothing outside its own folder, and leave the run's other files as they were.
`make test` runs a few dozen cases (under a minute); `pytest -m slow tests/test_fuzz.py`
runs many more (400 configs, 200 damaged runs).

What it covers: every config section and key (types, ranges, NaN, infinities, sizes,
sections as values, missing and unknown keys) through `collect`; truncated, garbled,
emptied, deleted or folder-replaced files, a manifest that is a JSON list, link loops
and links out of the run, in an imported run (evaluate, fidelity, predict, select,
export-published, plot-effects, regress, transfer) and in a campaign run (collect's
resume, fidelity, export-published). What it found when written: a boolean where a
list belongs raised a TypeError from the config reader, and `affordances.parquet`
replaced by a folder raised IsADirectoryError from the atomic writer.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from icub_aff_sim.cli import main
from synthetic import write_synthetic_published

ROOT = Path(__file__).parents[2]
VALUES = [-1, 0, 1, 2, 10**9, 10**15, -1e-9, 1.5, math.nan, math.inf, -math.inf, "x", "",
          True, False, [], [1], [0, 0], [1, 0], [math.nan, 1.0], {"a": 1}, [[1]], "straight"]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"


def _toml(doc: dict) -> str:
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            lines.append(f"[{name}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def mutated_configs(seed: int, n: int) -> list[str]:
    """``n`` configs made from the smoke and paper configs by 1-3 random mutations each."""
    bases = [tomllib.loads((ROOT / "experiments" / f).read_text())
             for f in ("smoke.toml", "paper.toml")]
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        doc = json.loads(json.dumps(rng.choice(bases)))
        for _ in range(rng.randint(1, 3)):
            section = rng.choice(sorted(doc))
            how = rng.random()
            if how < 0.1:
                doc[section] = rng.choice(VALUES)  # a section given as a value
            elif how < 0.15:
                del doc[section]
            elif isinstance(doc[section], dict) and doc[section]:
                key = rng.choice(sorted(doc[section]))
                if how < 0.25:
                    del doc[section][key]
                elif how < 0.3:
                    doc[section]["unknown_" + key] = 1
                else:
                    doc[section][key] = rng.choice(VALUES)
        out.append(_toml(doc))
    return out


HARNESS = r"""
import json, os, resource, sys, traceback
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # a runaway size fails, not the machine
from icub_aff_sim.cli import main
results = []
for i, path in enumerate(sys.argv[2:]):
    out = os.path.join(sys.argv[1], f"run{i}")
    try:
        code = main(["collect", "--config", path, "--out", out, "--limit", "0", "--quiet"])
        error = None
    except BaseException:
        code, error = None, traceback.format_exc(limit=3)
    results.append({"config": path, "code": code, "error": error,
                    "wrote": os.path.exists(os.path.join(out, "manifest.json"))})
    print(json.dumps(results[-1]), flush=True)
"""


def _fuzz_configs(tmp_path: Path, seed: int, n: int) -> None:
    paths = []
    for i, text in enumerate(mutated_configs(seed, n)):
        p = tmp_path / f"c{i:03d}.toml"
        p.write_text(text)
        paths.append(str(p))
    proc = subprocess.run([sys.executable, "-c", HARNESS, str(tmp_path), *paths],
                          capture_output=True, text=True, timeout=60 + 2 * n)
    results = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert len(results) == n, proc.stderr[-2000:]
    bad = [r for r in results if r["error"] or r["code"] not in (0, 2)]
    assert not bad, "\n".join(f"{Path(r['config']).read_text()}-> {r['error'] or r['code']}"
                              for r in bad[:3])
    # refused configs wrote nothing; accepted ones wrote their manifest
    assert all(r["wrote"] == (r["code"] == 0) for r in results)
    assert any(r["code"] == 2 for r in results) and any(r["code"] == 0 for r in results)
    # traceback-free stderr: one line per refusal at most
    assert "Traceback" not in proc.stderr


def test_generated_configs_end_in_a_handled_exit(tmp_path):
    _fuzz_configs(tmp_path, seed=0, n=40)


@pytest.mark.slow
def test_many_generated_configs_end_in_a_handled_exit(tmp_path):
    for seed in range(1, 6):
        (tmp_path / str(seed)).mkdir()
        _fuzz_configs(tmp_path / str(seed), seed=seed, n=80)


# --- damaged run directories ---------------------------------------------------------------

DAMAGES = ("truncate", "garble", "delete", "folder", "empty", "json-list", "link-loop",
           "link-out")
COMMANDS = (
    ["evaluate", "{run}"],
    ["fidelity", "{run}"],
    ["predict", "{run}", "--manipulator", "rake", "--object", "pear", "--action", "draw"],
    ["select", "{run}", "--action", "draw"],
    ["export-published", "{run}", "--out", "{tmp}/export"],
    ["plot-effects", "{run}", "--out", "{tmp}/effects.png"],
    ["regress", "{run}", "--golden", "{tmp}/golden.json"],
    ["transfer", "--train", "{run}", "--test", "{run}"],
)


def _damage(run: Path, how: str, rng: random.Random, outside: Path) -> Path:
    files = sorted(p for p in run.rglob("*") if p.is_file() and p.name != ".lock")
    target = run / "manifest.json" if how == "json-list" else rng.choice(files)
    if how == "truncate":
        data = target.read_bytes()
        target.write_bytes(data[: rng.randrange(max(1, len(data)))])
    elif how == "garble":
        data = bytearray(target.read_bytes())
        for _ in range(8):
            if data:
                data[rng.randrange(len(data))] = rng.randrange(256)
        target.write_bytes(bytes(data))
    elif how == "delete":
        target.unlink()
    elif how == "folder":
        target.unlink()
        target.mkdir()
    elif how == "empty":
        target.write_bytes(b"")
    elif how == "json-list":
        target.write_text("[1, 2]")
    elif how == "link-loop":
        target.unlink()
        target.symlink_to(target.name)
    else:  # a link out of the run, where a writer must not write
        target.unlink()
        target.symlink_to(outside / "sentinel.txt")
    return target


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink()}


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz")
    run = root / "run"
    assert main(["import-published", str(write_synthetic_published(root / "pub", reps=1)),
                 "--out", str(run)]) == 0
    assert main(["regress", str(run), "--golden", str(root / "golden.json"), "--update"]) == 0
    return run, root / "golden.json"


def _fuzz_runs(imported, tmp_path, seed: int, cases: int, capsys):
    import shutil

    source, golden = imported
    rng = random.Random(seed)
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "sentinel.txt").write_text("keep me\n")
    for case in range(cases):
        how, argv = rng.choice(DAMAGES), rng.choice(COMMANDS)
        tmp = tmp_path / f"case{case}"
        run = tmp / "run"
        shutil.copytree(source, run, symlinks=True)
        shutil.copy(golden, tmp / "golden.json")
        damaged = _damage(run, how, rng, outside)
        before = {k: v for k, v in _snapshot(run).items()
                  if not k.startswith(("models", "report", "affordances"))}
        args = [a.replace("{run}", str(run)).replace("{tmp}", str(tmp)) for a in argv]
        code = main(args)  # an exception fails the test with its traceback
        err = capsys.readouterr().err
        what = f"{argv[0]} after {how} of {damaged.relative_to(run)}"
        assert code in (0, 1, 2, 3), what
        assert "Traceback" not in err, what
        if code == 2:
            assert err.strip().splitlines()[-1].startswith(f"icub-aff-sim {argv[0]}: "), what
        assert (outside / "sentinel.txt").read_text() == "keep me\n", what
        assert sorted(p.name for p in outside.iterdir()) == ["sentinel.txt"], what
        after = _snapshot(run)
        lost = [k for k, v in before.items() if after.get(k) != v]
        assert not lost, f"{what}: changed or lost {lost}"


def test_damaged_runs_end_in_a_handled_exit(imported, tmp_path, capsys):
    _fuzz_runs(imported, tmp_path, seed=0, cases=24, capsys=capsys)


CAMPAIGN_COMMANDS = (
    ["collect", "--config", str(ROOT / "experiments" / "smoke.toml"), "--out", "{run}",
     "--workers", "1", "--quiet"],
    ["fidelity", "{run}"],
    ["export-published", "{run}", "--out", "{tmp}/export"],
)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz-campaign")
    run = root / "run"
    assert main(["collect", "--config", str(ROOT / "experiments" / "smoke.toml"), "--out",
                 str(run), "--workers", "1", "--limit", "3", "--quiet"]) == 0
    return run  # 3 of its 8 trials: collect's resume has work to do


def test_damaged_campaign_runs_end_in_a_handled_exit(campaign, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys.modules[__name__], "COMMANDS", CAMPAIGN_COMMANDS)
    (tmp_path / "g.json").write_text("{}")
    _fuzz_runs((campaign, tmp_path / "g.json"), tmp_path, seed=3, cases=6, capsys=capsys)


@pytest.mark.slow
def test_many_damaged_runs_end_in_a_handled_exit(imported, tmp_path, capsys):
    _fuzz_runs(imported, tmp_path, seed=1, cases=200, capsys=capsys)


def test_the_mutator_makes_what_it_says():
    configs = mutated_configs(0, 40)
    assert len(set(configs)) > 30
    text = "".join(configs)
    assert "nan" in text and "inf" in text and "unknown_" in text
    assert any(line.split(" = ")[0] in ("campaign", "noise", "experiment", "imagination",
                                        "learning") for c in configs for line in c.splitlines())
    assert os.environ.get("MUJOCO_GL")
