"""The run manifest: one schema with its version checked, refused in one line when it is
not one, version 1 read."""

from __future__ import annotations

import json

import pytest

from icub_aff_sim.cli import main
from icub_aff_sim.core.errors import DatasetError
from icub_aff_sim.storage.manifest import FORMAT_VERSION, Manifest
from icub_aff_sim.storage.rundir import RunDir


@pytest.mark.parametrize(
    "text, message",
    [
        ("[1, 2]", "is not a run manifest (a JSON object); got a JSON list"),
        ('"hello"', "got a JSON str"),
        (json.dumps({"format_version": FORMAT_VERSION + 1, "kind": "campaign"}),
         f"manifest format version {FORMAT_VERSION + 1}; this icub-aff-sim"),
        (json.dumps({"format_version": "2", "kind": "campaign"}), "an unknown version"),
        (json.dumps({"kind": "campaign"}), "manifest format version None"),
        ("{not json", "is unreadable"),
    ],
)
def test_bad_manifests_are_refused_in_one_line(text, message, tmp_path, capsys):
    run = RunDir(tmp_path / "run")
    run.trials_dir.mkdir(parents=True)
    run.manifest_path.write_text(text)
    with pytest.raises(DatasetError, match=message.replace("(", r"\(").replace(")", r"\)")):
        run.manifest()
    assert main(["fidelity", str(run.root)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and ("manifest" in err or "unreadable" in err)


def test_version_1_manifests_of_both_old_schemas_are_read(tmp_path):
    old_campaign = {"format_version": 1, "package": "icub-aff-sim", "package_version": "0.1",
                    "config_hash": "abc", "experiment": "paper", "config": {"x": 1}, "trials": 480}
    old_import = {"format_version": 1, "config_hash": "f" * 64, "source": "published",
                  "source_dir": "/d", "files": {"a": "1"}, "trials": {"hand": 3, "tool": 4},
                  "views": {"pear": 2}}
    for raw, kind, trials in ((old_campaign, "campaign", 480), (old_import, "published", 7)):
        m = Manifest.from_json(raw, tmp_path / "manifest.json")
        assert (m.kind, m.trials, m.format_version) == (kind, trials, FORMAT_VERSION)
