"""The pinned numeric kernels: the same trials whatever the CPU's own kernels would be."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from configs import campaign_toml
from icub_aff_sim.core import numerics
from icub_aff_sim.storage.tables import read_trials

x86_only = pytest.mark.skipif(not numerics.is_x86_64(), reason="the pinned kernels are x86-64's")

# Four trials: a curled hand and a tool, a tap and a push each, with the robot's noise.
CONFIG = campaign_toml("kernels", 2017, ["bent", "hook"], ["pear"], ["tapFromRight", "push"],
                       extra="[noise]\nvision_sd = [0.014, 0.035]\ntracking_sd = [0.007, 0.006]\n"
                       "finger_sd = 7.0\ngrasp_yaw_sd = 8.0\n")
PINNED_KEYS = (*numerics.VARIABLES, numerics.NOTED)


def _collect(tmp_path: Path, name: str, **env) -> tuple[list[dict], str]:
    """The CLI's trials and simulator fingerprint in a fresh process started with ``env``
    on top of a clean environment (none of the pinned variables)."""
    config = tmp_path / "kernels.toml"
    config.write_text(CONFIG)
    base = {k: v for k, v in os.environ.items() if k not in PINNED_KEYS}
    out = tmp_path / name
    subprocess.run([sys.executable, "-c", "import sys; from icub_aff_sim.cli import main; "
                    "sys.exit(main())", "collect", "--config", str(config), "--out", str(out),
                    "--workers", "1", "--quiet"], env={**base, **env}, check=True,
                   capture_output=True)
    rows = read_trials(out).drop_columns(["sim_time"]).to_pylist()
    return rows, json.loads((out / "manifest.json").read_text())["simulator"]


@x86_only
def test_the_command_line_gives_the_same_trials_under_any_blas_kernel(tmp_path):
    default, fp_default = _collect(tmp_path, "default")
    nehalem, fp_nehalem = _collect(tmp_path, "nehalem", OPENBLAS_CORETYPE="Nehalem",
                                   NPY_DISABLE_CPU_FEATURES="X86_V3")
    assert len(default) == 4 and [r["status"] for r in default].count("ok") >= 3
    assert nehalem == default  # every column, bit for bit
    assert fp_nehalem == fp_default
    # the same kernel choice without the pin is another machine: other bits, other
    # fingerprint (this is what the pin removes; 45 of 48 paper trials move)
    native, fp_native = _collect(tmp_path, "native", OPENBLAS_CORETYPE="Nehalem",
                                 ICUB_AFF_SIM_NUMERICS="native")
    assert fp_native != fp_default
    assert [r["trial_id"] for r in native] == [r["trial_id"] for r in default]
    assert any(a["dx"] != b["dx"] for a, b in zip(native, default, strict=True))


@x86_only
def test_the_suite_itself_runs_pinned():
    s = numerics.status()
    assert s.pinned, s.problems()
    assert s.libm == "plain" and s.numpy_dispatch == ()
    assert all(" Sandybridge" in b for b in s.blas)
    assert s.identity().startswith("x86_64 glibc") and "pinned:Sandybridge" in s.identity()


def test_the_pinned_environment_keeps_other_glibc_tunables():
    env = numerics.pinned_environment({"GLIBC_TUNABLES": "glibc.malloc.arena_max=2:"
                                       "glibc.cpu.hwcaps=-AVX512F", "HOME": "/h"})
    if not numerics.is_x86_64():
        assert "OPENBLAS_CORETYPE" not in env
        return
    assert env["GLIBC_TUNABLES"] == "glibc.malloc.arena_max=2:glibc.cpu.hwcaps=-AVX512F,-FMA,-FMA4"
    assert env["OPENBLAS_CORETYPE"] == "Sandybridge" and env["OPENBLAS_NUM_THREADS"] == "1"
    assert env["HOME"] == "/h"
    again = numerics.pinned_environment(env)
    assert again == env  # idempotent: a pinned process is not started once more
    assert numerics.pinned_environment({numerics.MARKER: "native"}) == {numerics.MARKER: "native"}


@x86_only
def test_a_library_user_who_did_not_pin_is_told_once(tmp_path):
    base = {k: v for k, v in os.environ.items() if k not in PINNED_KEYS}
    code = ("import warnings, numpy; warnings.simplefilter('always')\n"
            "from icub_aff_sim.sim.trial import TrialRunner\n"
            "from icub_aff_sim.core import numerics\n"
            "with warnings.catch_warnings(record=True) as w:\n"
            "    TrialRunner(); TrialRunner()\n"
            "print(sum(issubclass(x.category, numerics.NumericsWarning) for x in w))\n"
            "print(numerics.status().libm, numerics.status().pinned)\n")
    out = subprocess.run([sys.executable, "-c", code], env=base, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "1"  # once, not per runner
    assert out[2] == "False"
    cpu = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    if re.search(r"\bfma\b", cpu) and re.search(r"\bavx2\b", cpu):
        assert out[1] == "fma"  # the probes see glibc's FMA variants on such a CPU
    pinned = subprocess.run([sys.executable, "-c", code], env=numerics.pinned_environment(base),
                            capture_output=True, text=True, check=True).stdout.split()
    assert pinned == ["0", "plain", "True"]


def test_numerics_command_prints_the_variables(capsys):
    from icub_aff_sim.cli import main

    assert main(["numerics", "--env"]) == 0
    lines = capsys.readouterr().out.splitlines()
    if numerics.is_x86_64():
        assert "export OPENBLAS_CORETYPE=Sandybridge" in lines
        assert "export GLIBC_TUNABLES=glibc.cpu.hwcaps=-FMA,-FMA4" in lines or any(
            line.startswith("export GLIBC_TUNABLES=") and "-FMA,-FMA4" in line for line in lines)
    code = main(["numerics", "--json"])
    state = json.loads(capsys.readouterr().out)
    assert code == (0 if state["pinned"] else 1)
    assert state["machine"] and state["identity"]


def test_beyond_x86_64_nothing_is_pinned_and_one_line_says_so(monkeypatch, capsys):
    from icub_aff_sim import cli

    arm = numerics.NumericsStatus("aarch64", "glibc 2.36", ("openblas 0.3.31 NEOVERSEN1",), (),
                                  "unknown")
    monkeypatch.setattr(numerics, "is_x86_64", lambda: False)
    monkeypatch.setattr(numerics, "status", lambda: arm)
    monkeypatch.setenv(numerics.NOTED, "")  # not yet said (and restored afterwards)
    monkeypatch.setenv(numerics.MARKER, "")
    assert numerics.pinned_environment({"HOME": "/h"}) == {"HOME": "/h"}
    assert numerics.reexec_pinned(["python", "-c", "pass"]) is None  # no exec: nothing to pin
    assert not arm.pinned and arm.problems() == ["a aarch64 machine (the pinned kernels are "
                                                 "x86-64's)"]
    assert "aarch64" in arm.identity() and "pinned" not in arm.identity()
    cli._note_numerics("collect")
    cli._note_numerics("collect")  # once per run: the workers inherit the flag
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("icub-aff-sim collect: numerics: aarch64: trials are the same run "
                             "to run on this machine, not bit for bit those of x86-64 machines")


def test_the_tested_mujoco_is_the_locked_one():
    lock = (Path(__file__).parents[2] / "requirements" / "test.lock").read_text()
    assert f"\nmujoco=={numerics.TESTED_MUJOCO}\n" in lock  # a lock refresh must update both
    other = numerics.NumericsStatus("x86_64", "glibc 2.36", ("openblas 0.3.31 Sandybridge",), (),
                                    "plain", "4.0.2")
    assert other.pinned and not other.tested
    assert "MuJoCo 4.0.2, not the tested 4.0.1" in other.build_note()
