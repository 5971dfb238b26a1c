"""Rerun recordings of trials (.rrd): every body's mesh and pose, the object's path, the
contacts, the phase and the eye's image at each control period of a trial.

A recording is one ``rerun.RecordingStream`` written to a file (no viewer, no network).
A trial comes from its run's recorded trajectory (``collect --record``: the joints and the
object's pose of each control period put back into the scene, with the trial's own tool
grasp and finger offsets) or, when the run holds none, from simulating it again (replay.py:
the trial is a pure function of its spec and seed). Entity paths:

- ``world/bodies/<body>``: the body's pose (``Transform3D``) on the ``sim_time`` timeline
  [s]; ``world/bodies/<body>/geom_<i>``: its visible geoms, logged once as static meshes
  (MuJoCo's mesh data) or primitives, in the body's frame;
- ``world/object_path``: the object's path so far (``LineStrips3D``);
- ``world/contacts``: where the hand or tool touches the object in the period (``Points3D``);
- ``phase``: the action's phase (``TextLog``);
- ``eye/image``: the robot's left eye (``Image``), ``size`` px.

The ``rerun`` package is imported only here, when a recording is made: ``import
icub_aff_sim`` never needs it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..core.errors import ConfigError
from ..sim.scene import EYE_CAMERA, Scene
from .film import offscreen_renderer

#: How to get rerun-sdk: pyproject.toml's ``rerun`` extra pins the release the recordings are
#: tested with (the .rrd format changes between releases).
RERUN_HINT = "pip install 'icub-aff-sim[rerun]'"
APPLICATION = "icub-aff-sim"
TIMELINE = "sim_time"
RRD_SUFFIX = ".rrd"


def import_rerun():
    """The rerun module, or one line saying how to install it."""
    try:
        import rerun
    except ImportError:
        raise ConfigError(f"Rerun recordings need rerun-sdk: {RERUN_HINT}") from None
    return rerun


def check_rrd_path(path: Path, flag: str = "--out") -> Path:
    """An output .rrd file, refused in one line before any work: another suffix, a folder,
    a folder that cannot be written."""
    from ..storage.rundir import check_output_file

    path = Path(path)
    if path.suffix.lower() != RRD_SUFFIX:
        raise ConfigError(f"{flag} must end in {RRD_SUFFIX}, got {path.name!r}")
    check_output_file(path, flag)
    return path


def open_recording(path: Path, name: str):
    """A RecordingStream that writes to ``path`` (a temporary name until :func:`close_recording`)."""
    rr = import_rerun()
    rec = rr.RecordingStream(APPLICATION)
    # simulated time is the one timeline: the wall clock of the writing says nothing of a trial
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    rec.send_recording_name(name)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.part")
    rec.save(tmp)
    return rec, tmp


def close_recording(rec, tmp: Path, path: Path) -> int:
    """Flush ``rec``, move its file onto ``path``; its size in bytes."""
    import os

    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return path.stat().st_size


def _entity(name: str) -> str:
    return name.replace("/", "-") or "world-body"


def _quat_xyzw(wxyz) -> list[float]:
    w, x, y, z = (float(v) for v in wxyz)
    return [x, y, z, w]


def log_scene_geometry(rec, m: mujoco.MjModel) -> int:
    """Every visible geom of ``m`` as a static mesh or primitive under its body; the count."""
    import rerun as rr

    n = 0
    for g in range(m.ngeom):
        rgba = m.geom_rgba[g]
        if rgba[3] == 0 or m.geom_group[g] > 2:  # invisible, or collision only
            continue
        body = _entity(m.body(int(m.geom_bodyid[g])).name)
        path = f"world/bodies/{body}/geom_{g}"
        size = m.geom_size[g]
        colour = (np.clip(rgba, 0, 1) * 255).astype(np.uint8)
        kind = m.geom_type[g]
        T = mujoco.mjtGeom
        offset = np.zeros(3)
        if kind == T.mjGEOM_MESH:
            mid = int(m.geom_dataid[g])
            va, vn = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
            fa, fn = m.mesh_faceadr[mid], m.mesh_facenum[mid]
            shape = rr.Mesh3D(vertex_positions=m.mesh_vert[va:va + vn],
                              triangle_indices=m.mesh_face[fa:fa + fn], albedo_factor=colour)
        elif kind == T.mjGEOM_BOX:
            shape = rr.Boxes3D(half_sizes=[size], colors=[colour], fill_mode="solid")
        elif kind == T.mjGEOM_SPHERE:
            shape = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[colour], fill_mode="solid")
        elif kind == T.mjGEOM_ELLIPSOID:
            shape = rr.Ellipsoids3D(half_sizes=[size], colors=[colour], fill_mode="solid")
        elif kind == T.mjGEOM_CAPSULE:  # rerun's capsule starts at the origin, along +z
            shape = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour])
            offset = np.array([0.0, 0.0, -size[1]])
        elif kind == T.mjGEOM_CYLINDER:
            shape = rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[colour])
        elif kind == T.mjGEOM_PLANE:
            shape = rr.Boxes3D(half_sizes=[[size[0], size[1], 1e-4]], colors=[colour],
                               fill_mode="solid")
        else:
            continue
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        rec.log(path, rr.Transform3D(translation=m.geom_pos[g] + rot.reshape(3, 3) @ offset,
                                     quaternion=rr.Quaternion(xyzw=_quat_xyzw(m.geom_quat[g]))),
                static=True)
        rec.log(path, shape, static=True)
        n += 1
    return n


class TrialRecording:
    """A trial observer (trial.Observer) that logs the scene at each control period."""

    def __init__(self, rec, size: tuple[int, int] = (320, 240), eye: bool = True):
        self.rec, self.size, self.eye = rec, size, eye
        self.frames = 0
        self.path: list[list[float]] = []
        self._renderer: mujoco.Renderer | None = None
        self._model = None

    def open(self, scene: Scene) -> None:
        m = scene.model
        log_scene_geometry(self.rec, m)
        self._model = m
        # the contacts of the trajectory's ``contact`` column: the hand or tool on the object
        self._toucher = set(scene.toucher_geoms())
        self._object = set(scene.object_geoms.tolist())
        self._bodies = [(b, "world/bodies/" + _entity(m.body(b).name)) for b in range(1, m.nbody)]
        if self.eye:
            self._renderer = offscreen_renderer(m, self.size)

    def __call__(self, phase: str, scene: Scene) -> None:
        import rerun as rr

        if self._model is not scene.model:
            self.open(scene)
        rec, d = self.rec, scene.data
        rec.set_time(TIMELINE, duration=float(d.time))
        for b, path in self._bodies:
            rec.log(path, rr.Transform3D(translation=d.xpos[b],
                                         quaternion=rr.Quaternion(xyzw=_quat_xyzw(d.xquat[b]))))
        self.path.append(scene.object_position().tolist())
        rec.log("world/object_path", rr.LineStrips3D([self.path], colors=[[255, 217, 26]]))
        points = np.array([c.pos for c in (d.contact[i] for i in range(d.ncon))
                           if (c.geom1 in self._object and c.geom2 in self._toucher)
                           or (c.geom2 in self._object and c.geom1 in self._toucher)]).reshape(-1, 3)
        rec.log("world/contacts", rr.Points3D(points, radii=0.004, colors=[[230, 40, 40]]))
        rec.log("phase", rr.TextLog(phase))
        if self._renderer is not None:
            self._renderer.update_scene(d, camera=EYE_CAMERA)
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            rec.log("eye/image", rr.Image(self._renderer.render()))
        self.frames += 1

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


@dataclass
class TrialLog:
    """What one trial's recording holds."""

    trial_id: str
    frames: int
    source: str  # "recorded" (its trajectory) or "simulated" (run again)
    status: str


@dataclass
class RecordingSummary:
    path: Path
    trials: list[TrialLog]
    bytes: int
    seconds: float


def _replay_recorded(runner, spec, config, columns: dict, observer: TrialRecording) -> None:
    """Put each recorded sample of ``spec`` into its scene (set up as the trial's own: its
    tool grasp and finger offsets) and show it to ``observer``. The set-up is that of
    TrialRunner.execute before the action, less the object's mass and friction, which
    move nothing when the poses are given."""
    from ..models.postures import ARM_HOME_DEG
    from ..sim.noise import draw_noise, finger_targets, place_tool
    from ..sim.trajectory import JOINT_COLUMNS, JOINTS, OBJECT_COLUMNS

    scene, _, nominal = runner.scene(spec.manipulator, spec.object)
    m, d = scene.model, scene.data
    drawn = draw_noise(spec, config.noise, runner.catalog)
    mujoco.mj_resetData(m, d)
    if nominal["tool_pose"] is not None:
        place_tool(m, nominal["tool_pose"], drawn.grasp)
    scene.set_posture(arm_deg=ARM_HOME_DEG)
    if drawn.finger_offsets_deg:
        scene.set_joint_targets(finger_targets(scene, drawn.finger_offsets_deg))
    qadr = np.array([scene.joint_qpos_adr(j) for j in JOINTS])
    oadr = scene.object_qpos_adr()
    q = np.column_stack([columns[c] for c in JOINT_COLUMNS])
    obj = np.column_stack([columns[c] for c in OBJECT_COLUMNS])
    for i, phase in enumerate(columns["phase"]):
        d.qpos[qadr] = q[i]
        d.qpos[oadr:oadr + 7] = obj[i]
        d.time = columns["time"][i]
        mujoco.mj_forward(m, d)
        observer(phase, scene)


def record_trials(run_dir: Path, trial_ids: list[str], out: Path, size: tuple[int, int] = (320, 240),
                  eye: bool = True, simulate: bool | None = None,
                  progress: bool = True) -> RecordingSummary:
    """Write the trials ``trial_ids`` of ``run_dir`` into the Rerun recording ``out``, each
    under ``<trial_id>/`` from sim_time 0. ``simulate``: None takes a trial's recorded
    trajectory when the run holds one and simulates it again otherwise; True always
    simulates; False requires the trajectories."""
    from threadpoolctl import threadpool_limits

    from ..core.errors import DatasetError
    from ..core.progress import Progress
    from ..models.catalog import ToolCatalog
    from ..sim.trajectory_table import read_trajectories, recorded_trial_ids
    from ..sim.trial import TrialRunner
    from ..storage.rundir import as_run
    from .replay import run_config, stored_trial, trial_spec

    start = time.perf_counter()
    out = check_rrd_path(out)
    import_rerun()
    run = as_run(run_dir)
    config = run_config(run)
    rows = {tid: stored_trial(run, tid) for tid in dict.fromkeys(trial_ids)}
    recorded = recorded_trial_ids(run) if simulate is not True else set()
    if simulate is False and (lacking := [t for t in rows if t not in recorded]):
        raise DatasetError(f"{run.root} has no trajectory of {', '.join(lacking[:3])}: collect "
                           "with --record, or leave --recorded out to simulate them again")
    runner = TrialRunner(config.noise, ToolCatalog.of_run(run), config.physics)
    rec, tmp = open_recording(out, run.root.name)
    logs = []
    try:
        with Progress(len(rows), "rerun", "trial", enabled=progress) as bar:
            for tid, row in rows.items():
                spec = trial_spec(config, tid)
                observer = TrialRecording(_Prefixed(rec, tid), size, eye)
                try:
                    if tid in recorded:
                        columns = read_trajectories(run, [tid]).to_pydict()
                        _replay_recorded(runner, spec, config, columns, observer)
                        source, status = "recorded", row["status"]
                    else:
                        with threadpool_limits(1):  # as the campaign's workers
                            status = runner.run(spec, observer=observer).status
                        source = "simulated"
                finally:
                    observer.close()
                logs.append(TrialLog(tid, observer.frames, source, str(status)))
                bar.update(1)
        size_bytes = close_recording(rec, tmp, out)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise
    return RecordingSummary(out, logs, size_bytes, time.perf_counter() - start)


class _Prefixed:
    """A recording stream whose entity paths all start with ``prefix/``."""

    def __init__(self, rec, prefix: str):
        self.rec, self.prefix = rec, prefix

    def log(self, path: str, *args, **kwargs):
        self.rec.log(f"{self.prefix}/{path}", *args, **kwargs)

    def set_time(self, *args, **kwargs):
        self.rec.set_time(*args, **kwargs)


def record_views(imagination, out: Path) -> int:
    """Write the views of an imagination (pipeline/imagine.py) into the Rerun recording
    ``out``: per shape, on the ``view`` timeline, its silhouette
    (``views/<shape>/silhouette``), its 13 descriptors as scalars
    (``views/<shape>/descriptors/<name>``) and as a text document; the file's size."""
    from ..core.names import DESCRIPTORS

    out = check_rrd_path(out)
    rr = import_rerun()
    rec, tmp = open_recording(out, "imagination")
    try:
        for v in imagination.views:
            base = f"views/{v.shape}"
            rec.set_time("view", sequence=v.view)
            if v.mask is not None:
                rec.log(f"{base}/silhouette", rr.Image((v.mask > 0).astype(np.uint8) * 255))
            if v.descriptors is None:
                rec.log(f"{base}/descriptors", rr.TextDocument(f"not described: {v.error}"))
                continue
            for name in DESCRIPTORS:
                rec.log(f"{base}/descriptors/{name}", rr.Scalars(float(v.descriptors[name])))
            text = "\n".join(f"{name}: {v.descriptors[name]:.6g}" for name in DESCRIPTORS)
            rec.log(f"{base}/descriptors", rr.TextDocument(text))
        return close_recording(rec, tmp, out)
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)
        raise


__all__ = ["RERUN_HINT", "record_views", "TIMELINE", "import_rerun", "check_rrd_path", "open_recording",
           "close_recording", "log_scene_geometry", "TrialRecording", "TrialLog",
           "RecordingSummary", "record_trials"]
