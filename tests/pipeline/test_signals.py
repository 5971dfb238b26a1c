"""Stops: SIGTERM and SIGHUP at any moment of collect and reproduce end with one line that
says what RUN holds and how to resume, exit 128 + the signal, and lose no finished trial.

The subprocess tests stop the smoke campaign (8 trials; 7 of them pinned in
tests/data/regress_smoke.json) at moments found from its stderr and its files; the
in-process ones pin the mechanics (signals.py) that make every moment safe.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from icub_aff_sim.config import load_config
from icub_aff_sim.core import numerics
from icub_aff_sim.core.errors import Interrupted
from icub_aff_sim.pipeline import signals
from icub_aff_sim.pipeline.campaign import trial_specs
from icub_aff_sim.storage.rundir import RunDir

ROOT = Path(__file__).parents[2]
SMOKE = ROOT / "experiments" / "smoke.toml"
TRIALS = 8
#: The smoke campaign's trials as a full run makes them (trial id -> [.., .., dx, dy, ..]).
GOLDEN = json.loads((ROOT / "tests" / "data" / "regress_smoke.json").read_text())["trials"]
#: Effects of other numerics than the pinned ones differ this much at most [m]
#: (tests/sim/test_noise.py: contacts amplify last-bit differences).
UNPINNED_EFFECT_TOLERANCE = 0.17
RESUME = "run the same command again to resume"


# --- the mechanics, in this process ----------------------------------------------------


def _dm_control_wrap(exc: BaseException) -> BaseException:
    """What dm_control's XML parser does with an exception: its type, a new message."""
    return type(exc)(f"Line 3: error while parsing element <geom>: {exc}")


@pytest.fixture(autouse=True)
def sighup_default():
    """The tests start from a terminal's SIGHUP, whatever this process was started with
    (under nohup, or a CI that ignores SIGHUP, the stops would stay ignored by design)."""
    old = signal.signal(signal.SIGHUP, signal.SIG_DFL)
    yield
    signal.signal(signal.SIGHUP, old)


def _terminal_sighup() -> None:
    signal.signal(signal.SIGHUP, signal.SIG_DFL)


@pytest.mark.parametrize("wrap", [
    _dm_control_wrap,
    lambda exc: ValueError(f"callback failed: {exc!r}"),  # a binding that turns it into its own
    lambda exc: ImportError("initialization failed"),  # a C extension's module init
], ids=["same type, new message", "ValueError", "ImportError"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_that_a_library_wrapped_is_still_the_stop(sig, wrap):
    said = []

    def say(signum: int) -> Interrupted:
        said.append(signum)
        return Interrupted(f"stopped by {signals.name(signum)}", 128 + signum)

    with pytest.raises(Interrupted) as stop, signals.said(say):
        try:
            os.kill(os.getpid(), sig)
            time.sleep(1)  # the handler raises within it
        except BaseException as exc:  # noqa: BLE001 (what the library does)
            raise wrap(exc) from None
    assert said == [sig] and stop.value.exit_status == 128 + sig


def test_a_stop_while_dm_control_parses_a_scene_is_the_stop(monkeypatch):
    """The stop raised in the middle of dm_control's XML parsing (which re-raises it with
    the element's line as its argument, the signal's number gone)."""
    from dm_control import mjcf
    from dm_control.mjcf import element

    add = element._ElementImpl.add

    def add_then_stop(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        return add(self, *args, **kwargs)

    monkeypatch.setattr(element._ElementImpl, "add", add_then_stop)
    with pytest.raises(Interrupted) as stop, signals.said(
            lambda s: Interrupted(signals.name(s), 128 + s)):
        mjcf.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    assert str(stop.value) == "SIGTERM" and stop.value.exit_status == 143


def test_an_import_is_never_cut(tmp_path, monkeypatch):
    """A stop within an import waits for its end: a module cut in the middle stays broken
    (a C extension's types registered twice), and the saving that follows imports."""
    (tmp_path / "slow_module_for_stops.py").write_text(
        "import os, signal, time\n"
        "os.kill(os.getpid(), signal.SIGTERM)\n"
        "time.sleep(0.2)\n"
        "COMPLETE = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(signals.Stop), signals.handling():
        try:
            import slow_module_for_stops  # noqa: F401
        finally:
            assert sys.modules["slow_module_for_stops"].COMPLETE
        time.sleep(1)  # raised here, once the import is done
    sys.modules.pop("slow_module_for_stops")


def test_a_stop_within_a_shield_is_raised_at_its_end():
    done = []
    with pytest.raises(signals.Stop), signals.handling():
        with signals.shielded():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)
            done.append("written")  # the part file, and the buffer it came from cleared
        done.append("after")
    assert done == ["written"]


def test_sighup_ignored_at_the_start_stays_ignored():
    """nohup: a campaign that should outlive its terminal is not stopped by it."""
    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with signals.handling():
            os.kill(os.getpid(), signal.SIGHUP)
            time.sleep(0.1)
            assert signals.requested() is None
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGHUP, old)


# --- real commands ---------------------------------------------------------------------


def _start(command: str, out: Path, workers: int = 1, **env: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "icub_aff_sim.cli", command, "--config", str(SMOKE),
           "--out", str(out), "--workers", str(workers)]
    return subprocess.Popen(cmd, env={**os.environ, **env}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_terminal_sighup)


def _stop_at(proc: subprocess.Popen, sig: int, moment: str, out: Path,
             group: bool = False) -> tuple[int, str]:
    """Send ``sig`` at ``moment`` ("after 0.3 s", "manifest + 0.3 s" (the run prepared: the
    simulator's imports and the first scene are being built), or a stderr line's text
    ["+ seconds"]); the exit status and stderr."""
    lines: list[str] = []
    def read() -> None:
        for line in proc.stderr:
            lines.append(line)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    text, _, wait = moment.partition(" + ")
    deadline = time.monotonic() + 120
    if text.startswith("after "):
        time.sleep(float(text.split()[1].rstrip("s")))
    else:
        def reached() -> bool:
            if text == "manifest":
                return (out / "manifest.json").exists()
            return any(text in line for line in lines)

        while not reached() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, f"ended before {moment}: {''.join(lines)}"
        time.sleep(float(wait.rstrip(" s") or 0))
    (os.killpg if group else os.kill)(proc.pid, sig)
    proc.wait(timeout=120)
    reader.join(timeout=10)
    return proc.returncode, "".join(lines)


def _assert_said(status: int, err: str, command: str, sig: int, out: Path) -> int:
    """One resume line, last, after no traceback; the trials it counts are those on disk.
    The number of trials on disk."""
    assert status == 128 + sig, err
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    have = _rows_are_a_full_runs(out)
    assert last.startswith(f"icub-aff-sim {command}: interrupted by {signals.name(sig)}"), err
    assert f": {have} of {TRIALS} trials are in {out}, {TRIALS - have} remaining; {RESUME}" in last
    return have


def _rows_are_a_full_runs(out: Path) -> int:
    """Each row on disk once, and as a full run has it (nothing half written); the count."""
    rows = RunDir(out).trials().to_pylist() if (out / "trials").is_dir() else []
    ids = [r["trial_id"] for r in rows]
    assert len(ids) == len(set(ids)) <= TRIALS
    assert set(ids) <= {s.trial_id for s in trial_specs(load_config(SMOKE))}
    tolerance = 1e-9 if numerics.status().tested else UNPINNED_EFFECT_TOLERANCE
    for r in rows:
        if r["status"] == "ok":
            _, _, dx, dy, _ = GOLDEN[r["trial_id"]]
            assert abs(r["dx"] - dx) <= tolerance and abs(r["dy"] - dy) <= tolerance, r
    return len(rows)


def test_sighup_while_trials_are_buffered_writes_them_and_says_so(tmp_path):
    """The terminal of a campaign started without nohup closes: the trials held for the
    next part file are written, one line, exit 129 (not lost without a word)."""
    out = tmp_path / "run"
    proc = _start("collect", out, ICUB_AFF_SIM_FLUSH_EVERY="1000")  # all held in memory
    status, err = _stop_at(proc, signal.SIGHUP, "collect: 2/8", out)
    assert _assert_said(status, err, "collect", signal.SIGHUP, out) >= 2


COLLECT_MOMENTS = [
    ("after 0.3 s", 1),  # the interpreter executing itself again, the config read
    ("manifest + 0.3 s", 1),  # the simulator's imports, the first scene being built
    ("manifest + 0.8 s", 1),
    ("manifest + 0.3 s", 2),  # the worker process starting
    ("collect: 3/8", 1),  # between trials
    ("collect: 2/8", 2),
]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("moment, workers", COLLECT_MOMENTS)
def test_a_stop_at_any_moment_of_collect_loses_nothing_and_the_rerun_finishes(
        sig, moment, workers, tmp_path):
    out = tmp_path / "run"
    proc = _start("collect", out, workers, ICUB_AFF_SIM_FLUSH_EVERY="1")
    # SIGHUP as a closing terminal sends it, to the whole process group
    status, err = _stop_at(proc, sig, moment, out, group=sig == signal.SIGHUP)
    _assert_said(status, err, "collect", sig, out)
    rerun = _start("collect", out, workers)
    err = rerun.communicate(timeout=300)[1]
    assert rerun.returncode == 0, err
    assert _rows_are_a_full_runs(out) == TRIALS


#: Where reproduce is stopped, in its order on one RUN, each run resuming the last.
REPRODUCE_STAGES = [
    ("imagine: 1/9", "imagination", ""),
    ("collect: 2/8", "campaign", " (imagination done)"),
    ("collect: 8/8 + 1 s", "clips", " (imagination, campaign done)"),  # rendering a clip
    ("clips: 2/2 + 0.3 s", "learning", " (imagination, campaign, clips done)"),
]


@pytest.mark.slow
def test_every_stage_of_reproduce_says_how_to_resume_and_the_rerun_finishes(tmp_path):
    out = tmp_path / "run"
    for (moment, stage, done), sig in zip(REPRODUCE_STAGES,
                                          [signal.SIGTERM, signal.SIGHUP] * 2, strict=True):
        status, err = _stop_at(_start("reproduce", out), sig, moment, out)
        _assert_said(status, err, "reproduce", sig, out)
        assert f"interrupted by {signals.name(sig)} in the {stage} stage{done}: " in err, err
    rerun = _start("reproduce", out)
    err = rerun.communicate(timeout=300)[1]
    assert rerun.returncode == 0, err
    assert (out / "report" / "report.md").exists()
    assert _rows_are_a_full_runs(out) == TRIALS
