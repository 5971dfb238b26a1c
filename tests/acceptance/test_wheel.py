"""The built wheel works on its own: installed into a fresh virtual environment, outside the
checkout, it runs `imagine` and a smoke `collect`, and fingerprints the simulator as the
checkout does.

The wheel is built by pip from this tree (an isolated build, from the configured index)
and installed with ``--no-deps``; the new environment sees the dependencies through a
``.pth`` line naming this environment's site-packages. A plain path line does not run the
``.pth`` files of that folder, so an editable install of the package there does not leak
in: the test checks that ``icub_aff_sim`` is imported from the new environment.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

from configs import campaign_toml

ROOT = Path(__file__).resolve().parents[2]
#: The package's files a command reads besides its code.
ASSET_FILES = {"assets/icub_mjcf/icub_left_arm.xml", "assets/tools/stick.xml",
               "assets/tools/rake.xml", "assets/tools/hook.xml", "assets/objects/pear.xml",
               "assets/objects/ylego.xml", "assets/objects/lemon.xml", "assets/objects/wball.xml",
               "assets/objects/ycup.xml", "data/real_descriptors.csv", "data/real_effects.csv",
               "data/tool_toward_eye_poses.csv", "experiments/paper.toml",
               "experiments/smoke.toml"}


def _clean_env(home: Path) -> dict[str, str]:
    keep = ("PATH", "HOME", "LANG", "LC_ALL", "TMPDIR", "PIP_INDEX_URL", "PIP_EXTRA_INDEX_URL",
            "PIP_FIND_LINKS", "PIP_CONFIG_FILE", "PIP_CERT", "SSL_CERT_FILE")
    env = {k: v for k, v in os.environ.items() if k in keep}
    env.update(MUJOCO_GL="egl", HOME=env.get("HOME", str(home)))
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the new environment's python, a work folder outside the checkout, its environment)."""
    root = tmp_path_factory.mktemp("wheel")
    env = _clean_env(root)
    dist = root / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w",
                    str(dist), str(ROOT)], check=True, env=env, cwd=root)
    (wheel,) = dist.glob("icub_aff_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = {f for f in ASSET_FILES if f"icub_aff_sim/{f}" not in names}
    assert not missing, f"the wheel lacks {sorted(missing)}"

    target = root / "venv"
    venv.EnvBuilder(with_pip=False).create(target)
    python = target / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install",
                    "--no-deps", "--no-index", "--quiet", str(wheel)], check=True, env=env)
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    (Path(site) / "test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    work = root / "work"
    work.mkdir()
    return python, work, env


def _run(installed, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    python, work, env = installed
    return subprocess.run([str(python), *args], cwd=work, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_the_package_is_imported_from_the_new_environment(installed):
    python, work, _ = installed
    r = _run(installed, "-c", "import icub_aff_sim, json; from icub_aff_sim.models import assets;"
             "print(json.dumps([icub_aff_sim.__file__, str(assets.assets_dir())]))")
    assert r.returncode == 0, r.stderr
    module, assets_dir = json.loads(r.stdout)
    venv_root = python.parent.parent
    assert Path(module).is_relative_to(venv_root), module
    assert Path(assets_dir).is_relative_to(venv_root), assets_dir
    assert not Path(module).is_relative_to(ROOT)


def test_imagine_and_a_smoke_collect_run_outside_the_checkout(installed):
    python, work, _ = installed
    cli = str(python.parent / "icub-aff-sim")
    r = subprocess.run([cli, "imagine", "pear", "rake", "--views", "2", "--out", "views",
                        "--quiet"], cwd=work, env=installed[2], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "rendered 4 views of 2 shapes" in r.stdout and "0 failed" in r.stdout
    assert len(list((work / "views" / "pear").glob("*.png"))) == 2

    (work / "smoke.toml").write_text(campaign_toml("wheel", 7, ["straight"], ["ylego"], ["draw"], 2))
    r = _run(installed, "-m", "icub_aff_sim.cli", "collect", "--config", "smoke.toml", "--out",
             "run", "--workers", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    import pyarrow.parquet as pq

    trials = pq.read_table(work / "run" / "trials").to_pylist()
    assert len(trials) == 2
    assert {t["status"] for t in trials} <= {"ok", "unsafe", "unreachable"}


def test_the_built_in_experiments_run_by_name_outside_the_checkout(installed):
    """`--config smoke` and the docs' `--config experiments/smoke.toml` name the package's
    own config where no such file is; a wrong name lists the built-in ones."""
    for name, out in (("smoke", "by-name"), ("experiments/smoke.toml", "by-path")):
        r = _run(installed, "-m", "icub_aff_sim", "collect", "--config", name, "--out", out,
                 "--workers", "1", "--limit", "1", "--quiet")
        assert r.returncode == 0, r.stderr
        assert "1 trials run" in r.stdout and "of 8" in r.stdout, r.stdout
    r = _run(installed, "-m", "icub_aff_sim", "collect", "--config", "papr", "--out", "x")
    assert r.returncode == 2 and "built-in experiment (paper, smoke" in r.stderr, r.stderr
    assert not (installed[1] / "x").exists()


def test_the_fingerprints_are_those_of_the_checkout(installed):
    code = ("import json; from icub_aff_sim.sim.trial import simulator_fingerprint;"
            "from icub_aff_sim.models import assets;"
            "print(json.dumps([simulator_fingerprint(), assets.fingerprint(('vision',), (), "
            "('real_descriptors.csv',))]))")
    r = _run(installed, "-c", code)
    assert r.returncode == 0, r.stderr
    # the same environment but the checkout's sources: the numerics (part of the simulator's
    # fingerprint) are those of an unpinned process in both
    here = subprocess.run([sys.executable, "-c", code], cwd=installed[1],
                          env={**installed[2], "PYTHONPATH": str(ROOT / "src")},
                          capture_output=True, text=True, check=True)
    assert json.loads(r.stdout) == json.loads(here.stdout)
