"""Looking at a trial: re-simulate it from its run's config and its seed, film it to a video
(film.py); the report's clips; the interactive viewer on any scene.

A trial is a pure function of its spec and seed (sim/trial.py), so a run needs to store
nothing to be watched later: :func:`replay_trial` runs the trial again with a TrialFilm
as its observer, and compares the replayed final object position with the one the run
holds, exactly (float64 is what the trials table stores), so a changed simulator or
package version shows instead of hiding.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import ExperimentConfig
from ..core.errors import ConfigError, DatasetError, DisplayError
from ..models.catalog import ToolCatalog
from ..sim.spec import TrialSpec
from ..sim.trial import TrialRunner
from ..storage.schema import ok_trials
from .film import CONTROL_RATE, TrialFilm, check_video_path, write_video

# --- the run: its config and its stored trial ---------------------------------------


def run_config(run_dir: Path) -> ExperimentConfig:
    """The experiment a run was made with: RUN/config.toml (as run) when it is there, else
    the manifest's resolved config; either is checked against the manifest's config hash."""
    from ..config import config_from_table, parse_config
    from ..storage.rundir import as_run

    run = as_run(run_dir)
    path = run.manifest_path
    manifest = run.manifest()  # the one reader of manifests: not an object, a version, ...
    if manifest is None:
        raise DatasetError(f"{run_dir} is not a run directory (no manifest.json)")
    if manifest.kind == "published":
        raise DatasetError(f"{run_dir} is an imported run (import-published: the real robot's "
                           "trials): it has no simulation to replay; replay a trial of a run "
                           "`icub-aff-sim collect` made")
    if manifest.config is None and not run.config_path.is_file():
        raise DatasetError(f"{path} does not hold a simulated run's config (it has no 'config')")
    try:
        if run.config_path.is_file():
            config = parse_config(run.config_path.read_bytes().decode("utf-8"), str(run.config_path))
        else:
            config = config_from_table(manifest.config, str(path))
    except (OSError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise DatasetError(f"{path} does not hold a simulated run's config ({exc!r})") from None
    if config.digest() != manifest.config_hash:
        raise DatasetError(
            f"{path}: the config does not match its hash ({config.digest()} != "
            f"{manifest.config_hash}); this run cannot be replayed by this version"
        )
    return config


def stored_trial(run_dir: Path, trial_id: str) -> dict:
    """The row of ``trial_id`` in RUN's trials table."""
    import pyarrow.compute as pc

    from ..storage.rundir import as_run

    run = as_run(run_dir)
    table = run.trials()
    rows = table.filter(pc.equal(table["trial_id"], trial_id)).to_pylist() if trial_id else []
    if not rows:
        import difflib

        ids = table.column("trial_id").to_pylist()
        near = difflib.get_close_matches(trial_id, ids, n=3) if trial_id.strip() else []
        if near:
            raise ConfigError(f"{run_dir} has no trial {trial_id!r}; did you mean {', '.join(near)}?")
        what = "the trial id is empty" if not trial_id.strip() else f"{run_dir} has no trial {trial_id!r}"
        such = f", such as {ids[0]}" if ids else ""
        raise ConfigError(f"{what}: give one of the {len(ids)} trial ids of {run_dir}{such} "
                          f"(MANIPULATOR-OBJECT-ACTION-NNN; all of them: the trial_id column of "
                          f"{run.trials_dir}/part-*.parquet)")
    return rows[0]


def trial_spec(config: ExperimentConfig, trial_id: str) -> TrialSpec:
    from .campaign import trial_specs

    for spec in trial_specs(config):
        if spec.trial_id == trial_id:
            return spec
    raise ConfigError(f"trial {trial_id!r} is not part of experiment {config.name!r}")


# --- replay ---------------------------------------------------------------------------


@dataclass
class ReplaySummary:
    trial_id: str
    path: Path
    frames: int
    size: tuple[int, int]
    status: str
    stored_status: str
    replayed_final: tuple[float, float]
    stored_final: tuple[float, float]
    seconds: float
    phases: dict[str, int] = field(default_factory=dict)  # frames per phase

    @property
    def matches(self) -> bool:
        """The replayed trial ends where the stored one did, to the stored precision
        (float64: exactly), with the same status."""
        same = all((a == b) or (np.isnan(a) and np.isnan(b))
                   for a, b in zip(self.replayed_final, self.stored_final, strict=True))
        return same and self.status == self.stored_status

    def verdict(self) -> str:
        r, s = self.replayed_final, self.stored_final
        if self.matches:
            return (f"replayed final object position ({r[0]:.6f}, {r[1]:.6f}) m equals the stored "
                    f"one (float64, exactly); status {self.status}")
        diff = float(np.hypot(r[0] - s[0], r[1] - s[1]))
        return (f"MISMATCH: replayed final object position ({r[0]!r}, {r[1]!r}) m, status "
                f"{self.status}; stored ({s[0]!r}, {s[1]!r}) m, status {self.stored_status}; "
                f"distance {diff:.3g} m (another simulator or package version?)")


def replay_trial(run_dir: Path, trial_id: str, out: Path, camera: str | None = None,
                 size: tuple[int, int] = (320, 240), fps: float = CONTROL_RATE,
                 overlay: bool = True, runner: TrialRunner | None = None) -> ReplaySummary:
    """Re-simulate ``trial_id`` of ``run_dir`` and write its video to ``out``."""
    from threadpoolctl import threadpool_limits

    start = time.perf_counter()
    out = check_video_path(out)
    config = run_config(run_dir)
    stored = stored_trial(run_dir, trial_id)
    spec = trial_spec(config, trial_id)
    if int(stored["seed"]) != spec.seed:
        raise DatasetError(f"{trial_id}: the stored seed {stored['seed']} is not the config's "
                           f"{spec.seed}; the run is inconsistent")
    film = TrialFilm(size, fps, camera, overlay, title=trial_id)
    runner = runner or TrialRunner(config.noise, ToolCatalog.of_run(run_dir), config.physics)
    try:
        # the camera and the renderer before the trial: the trial turns any error inside
        # it into a status
        film.open(runner.scene(spec.manipulator, spec.object)[0])
        with threadpool_limits(1):  # as the campaign's workers: the same rounding
            result = runner.run(spec, observer=film)
        if not film.frames:  # not attempted (unsafe, unreachable): show where it stood
            scene = runner.scene(spec.manipulator, spec.object)[0]
            still = film.render(scene, f"not attempted: {result.status}")
            film.frames = [still] * max(1, round(fps))
            film.phases = [result.status] * len(film.frames)
    finally:
        film.close()
    write_video(film.frames, out, fps)
    phases: dict[str, int] = {}
    for p in film.phases:
        phases[p] = phases.get(p, 0) + 1
    h, w = film.frames[0].shape[:2]
    return ReplaySummary(
        trial_id, out, len(film.frames), (w, h), result.status, stored["status"],
        (float(result.final[0]), float(result.final[1])),
        (float(stored["final_x"]), float(stored["final_y"])),
        time.perf_counter() - start, phases,
    )


# --- the interactive viewer -------------------------------------------------------------


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(manipulator_name: str, object_name: str | None = None,
         seconds: float | None = None, on_open=None) -> None:
    """The interactive MuJoCo viewer on the scene of a manipulator (and object) at home.

    ``seconds``: close the viewer after that long (None: when its window is closed).
    ``on_open()`` is called once the window is up.
    """
    from ..core.names import manipulator, object_kind
    from ..sim.scene import build_scene

    manipulator(manipulator_name)
    if object_name is not None:
        object_kind(object_name)
    if not has_display():
        raise DisplayError("view needs a display (DISPLAY is not set); on a headless machine "
                           "watch a trial with `icub-aff-sim replay RUN TRIAL_ID --out trial.mp4`")
    import copy
    import warnings

    import glfw
    import mujoco.viewer

    with warnings.catch_warnings():  # GLFW warns, then the viewer would print and exit 1
        warnings.simplefilter("ignore")
        if not glfw.init():
            raise DisplayError(f"view cannot open the display {os.environ.get('DISPLAY')!r}; "
                               "watch a trial with `icub-aff-sim replay RUN TRIAL_ID` instead")

    scene = build_scene(manipulator_name, object_name)
    # the viewer gets a model and data of its own: dm_control's physics frees its copies
    # at exit in an order the viewer's thread does not expect (a segfault at exit)
    m = copy.copy(scene.model)
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = scene.data.qpos, scene.data.ctrl
    mujoco.mj_forward(m, d)
    del scene
    try:
        handle = mujoco.viewer.launch_passive(m, d,
                                              show_left_ui=False, show_right_ui=False)
    except Exception as exc:
        raise DisplayError(f"cannot open the viewer on {os.environ.get('DISPLAY')!r} "
                           f"({type(exc).__name__}: {exc}); try `icub-aff-sim replay`") from None
    try:
        if on_open is not None:
            on_open()
        start = time.monotonic()
        while handle.is_running():
            now = time.monotonic() - start
            if seconds is not None and now >= seconds:
                break
            with handle.lock():  # the physics runs in real time; the servos hold home
                while d.time < now:
                    mujoco.mj_step(m, d)
            handle.sync()
            time.sleep(0.01)
    finally:
        handle.close()
        # let the viewer's thread end before the interpreter's exit terminates GLFW
        deadline = time.monotonic() + 5.0
        while handle.is_running() and time.monotonic() < deadline:
            time.sleep(0.02)


# --- clips for the report ---------------------------------------------------------------

#: The report's clips: small GIFs, one per manipulator, of this action on this object.
CLIP_SIZE = (160, 120)
CLIP_FPS = 10.0
CLIP_ACTION, CLIP_OBJECT = "draw", "pear"


def clip_trials(config: ExperimentConfig, trials) -> list[dict]:
    """Per manipulator of the run, its first ok trial of CLIP_ACTION on CLIP_OBJECT (or, when
    the run lacks them, its first action and object), by trial id."""
    c = config.campaign
    action = CLIP_ACTION if CLIP_ACTION in c.actions else c.actions[0]
    obj = CLIP_OBJECT if CLIP_OBJECT in c.objects else c.objects[0]
    rows = sorted((r for r in ok_trials(trials).to_pylist()
                   if r["action"] == action and r["object"] == obj), key=lambda r: r["trial_id"])
    out = []
    for man in c.manipulators:
        mine = [r for r in rows if r["manipulator"] == man]
        if mine:
            out.append(mine[0])
    return out


def report_clips(run_dir, progress: bool = True) -> list[dict]:
    """Render the report's clips into RUN/report/clips (reusing those already there) and
    write its ``clips.json``: per clip its trial, file and replay verdict. ``run_dir``: a
    RunDir (whose trials table is then not read again) or its path."""
    from ..core.io import atomic_write_json
    from ..core.progress import Progress
    from ..storage.rundir import as_run

    run = as_run(run_dir)
    run_dir = run.root
    config = run_config(run)
    index_path = run.clips_index
    try:
        old = {c["trial_id"]: c for c in json.loads(index_path.read_text())["clips"]}
    except (OSError, json.JSONDecodeError, KeyError, TypeError):
        old = {}
    wanted = clip_trials(config, run.trials())
    runner = TrialRunner(config.noise, ToolCatalog.of_run(run), config.physics)
    clips = []
    with Progress(len(wanted), "clips", "clip", enabled=progress) as bar:
        for row in wanted:
            tid = row["trial_id"]
            path = run.clip(tid)
            if path.exists() and tid in old and old[tid].get("size") == list(CLIP_SIZE):
                clips.append({**old[tid], "reused": True})
            else:
                s = replay_trial(run, tid, path, size=CLIP_SIZE, fps=CLIP_FPS, runner=runner)
                clips.append({"trial_id": tid, "manipulator": row["manipulator"],
                              "file": path.name, "frames": s.frames, "size": list(s.size),
                              "fps": CLIP_FPS, "matches": s.matches, "verdict": s.verdict(),
                              "reused": False})
            bar.update(1)
    atomic_write_json(index_path, {"clips": [{k: v for k, v in c.items() if k != "reused"}
                                             for c in clips]})
    return clips
