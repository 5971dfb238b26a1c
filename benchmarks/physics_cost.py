"""Physics cost: the paper campaign on 2 workers with this tree against an older commit's,
side by side, and MuJoCo's own per-step timers of a trial scene in both.

Run: ``python benchmarks/physics_cost.py [--old b677d59] [--pairs 1] [--workers 2]
[--limit N] [--timestep 0.004] [--physics 'rest_timestep = 0.008']``. The old commit is
exported with ``git archive`` into a temporary directory (the repository's history is
enough: a fresh clone works), and every campaign is a fresh ``icub-aff-sim collect``
process of its own tree (its own PYTHONPATH, its own experiments/paper.toml), old and new
alternating pair by pair (new first in the odd pairs), so a load that comes and goes weighs
on both alike. Each
campaign's wall time and CPU time (the command's and its workers'), the ratios new / old and the
load average (``os.getloadavg``) are printed; the machine's cores may be shared, and only ratios
measured side by side count (under others' load the CPU time says more than the wall time).
With ``--timestep T`` each pair also runs this tree's paper campaign with ``[physics] timestep
= T`` (a copy of experiments/paper.toml with that section), as a third campaign beside them;
``--physics TOML`` likewise with any ``[physics]`` body (repeatable, a campaign each).

Then, for each tree in a fresh process, MuJoCo's timers (``data.timer``) of the rake's
scene with the pear: the scene at rest (arm at home, object placed) stepped for 1,000
steps, and the steps of one trial (the paper's first rake trial on the pear): microseconds
per step of the whole step, the integrator's advance, collision (its narrow phase) and the
constraint solver.

About 2.5 min a pair on 2 idle cores (480 trials twice), plus ~20 s for the timers.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = "import sys; from icub_aff_sim.cli import main; sys.exit(main())"

#: Run in each tree's own interpreter process: the timers of a resting scene and of a
#: trial. Uses the names both layouts export (the flat package of older commits, the
#: layered one now).
TIMERS = r"""
import json, sys
import mujoco
try:
    from icub_aff_sim.sim.scene import build_scene
    from icub_aff_sim.sim.trial import TrialRunner
    from icub_aff_sim.pipeline.campaign import trial_specs
except ImportError:
    from icub_aff_sim.scene import build_scene
    from icub_aff_sim.trial import TrialRunner
    from icub_aff_sim.campaign import trial_specs
from icub_aff_sim.config import load_config

NAMES = ("STEP", "ADVANCE", "POS_COLLISION", "COL_NARROW", "CONSTRAINT")

def per_step(d):
    n = max(1, d.timer[mujoco.mjtTimer.mjTIMER_STEP].number)
    return {k: 1e6 * d.timer[getattr(mujoco.mjtTimer, "mjTIMER_" + k)].duration / n for k in NAMES}

scene = build_scene("rake", "pear")
m, d = scene.model, scene.data
for _ in range(200):
    mujoco.mj_step(m, d)
mujoco.mj_resetData(m, d)
scene.set_posture()
scene.place_object(-0.47, -0.19)
for _ in range(int(sys.argv[2])):
    mujoco.mj_step(m, d)
rest = per_step(d)
config = load_config(sys.argv[1])
spec = next(s for s in trial_specs(config) if s.manipulator == "rake" and s.object == "pear")
runner = TrialRunner(config.noise)
runner.run(spec)
# the runner's compiled scene (older commits name the accessor _scene)
trial_scene = getattr(runner, "scene", None) or runner._scene
trial_scene = trial_scene("rake", "pear")[0]
trial = per_step(trial_scene.data)
print(json.dumps({"rest": rest, "trial": trial, "integrator": int(m.opt.integrator),
                  "trial_steps": int(trial_scene.data.timer[mujoco.mjtTimer.mjTIMER_STEP].number)}))
"""


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"[load average {one:.2f} (1 min), {five:.2f} (5 min)]"


def export(commit: str, into: Path) -> Path:
    """The tree of ``commit`` in ``into``/tree (``git archive``)."""
    tree = into / "tree"
    tree.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", commit],
                             capture_output=True, check=False)
    if archive.returncode != 0:
        print(f"physics_cost: cannot export {commit}: {archive.stderr.decode().strip()} "
              "(give a commit of this repository's history with --old)", file=sys.stderr)
        sys.exit(2)
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive.stdout, check=True)
    return tree


def tree_env(tree: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src")
    env.setdefault("MUJOCO_GL", "egl")
    return env


def children_cpu() -> float:
    """CPU seconds (user and system) of the finished child processes so far, theirs included."""
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def collect(tree: Path, out: Path, workers: int, limit: int | None,
            config: Path | None = None) -> tuple[float, float]:
    """One fresh ``collect`` of ``tree``'s paper campaign (or ``config``) into ``out``: (wall
    s, CPU s of the command and its workers)."""
    shutil.rmtree(out, ignore_errors=True)
    config = config or tree / "experiments" / "paper.toml"
    # the console script's entry point: older commits have no ``python -m icub_aff_sim``
    cmd = [sys.executable, "-c", CLI, "collect", "--config", str(config), "--out", str(out),
           "--workers", str(workers)]
    if limit:
        cmd += ["--limit", str(limit)]
    start, cpu = time.perf_counter(), children_cpu()
    done = subprocess.run(cmd + ["--quiet"], env=tree_env(tree), capture_output=True, text=True,
                          check=False)
    seconds, cpu = time.perf_counter() - start, children_cpu() - cpu
    if done.returncode != 0:
        sys.exit(f"physics_cost: collect of {tree} failed: {done.stderr.strip()[-400:]}")
    return seconds, cpu


def timers(tree: Path, steps: int) -> dict:
    done = subprocess.run([sys.executable, "-c", TIMERS, str(tree / "experiments" / "paper.toml"),
                           str(steps)], env=tree_env(tree), capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        sys.exit(f"physics_cost: timers of {tree} failed: {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def timer_line(name: str, t: dict) -> str:
    return (f"  {name:5s} {t['STEP']:6.1f} us/step: advance {t['ADVANCE']:5.1f}, collision "
            f"{t['POS_COLLISION']:5.1f} (narrow {t['COL_NARROW']:5.1f}), constraint {t['CONSTRAINT']:5.1f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", default="b677d59", help="the commit to compare with (default b677d59)")
    parser.add_argument("--pairs", type=int, default=1, help="old/new campaign pairs (default 1)")
    parser.add_argument("--workers", type=int, default=2, help="collect's workers (default 2)")
    parser.add_argument("--limit", type=int, default=None,
                        help="run only N trials of each campaign (a quick check; default all 480)")
    parser.add_argument("--rest-steps", type=int, default=1000,
                        help="steps of the resting scene for its timers (default 1000)")
    parser.add_argument("--no-timers", action="store_true", help="skip the per-step timers")
    parser.add_argument("--timestep", type=float, default=None,
                        help="also run this tree's paper campaign with [physics] timestep = T [s]")
    parser.add_argument("--physics", action="append", default=[], metavar="TOML",
                        help="also run this tree's paper campaign with this [physics] section's body, "
                             "e.g. 'rest_timestep = 0.008' (repeatable: one campaign each)")
    args = parser.parse_args()
    for name in ("pairs", "workers", "rest_steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be at least 1")
    if args.limit is not None and args.limit < 1:
        parser.error("--limit must be at least 1")

    work = Path(tempfile.mkdtemp(prefix="physics_cost_"))
    try:
        configs: dict[str, Path | None] = {"old": None, "new": None}
        variants = ([f"timestep = {args.timestep!r}"] if args.timestep is not None else [])
        variants += args.physics
        if variants:
            from icub_aff_sim.config import load_config
            from icub_aff_sim.core.errors import ConfigError
        for k, body in enumerate(variants):
            variant = work / f"paper_{k}.toml"
            variant.write_text((ROOT / "experiments" / "paper.toml").read_text()
                               + f"\n[physics]\n{body}\n")
            try:
                load_config(variant)
            except ConfigError as exc:
                parser.error(f"--physics {body!r}: {exc}")
            configs[f"new@{body.replace(' ', '')}"] = variant
        old_tree = export(args.old, work / "old")
        trees = {name: old_tree if name == "old" else ROOT for name in configs}
        print(f"old: {args.old} exported to {old_tree}; new: {ROOT}; {os.cpu_count()} CPUs {load()}",
              flush=True)
        times: dict[str, list[float]] = {name: [] for name in configs}
        cpus: dict[str, list[float]] = {name: [] for name in configs}
        for r in range(args.pairs):
            order = list(configs) if r % 2 == 0 else list(configs)[::-1]
            for name in order:
                seconds, cpu = collect(trees[name], work / "run", args.workers, args.limit,
                                       configs[name])
                times[name].append(seconds)
                cpus[name].append(cpu)
                print(f"pair {r + 1} {name}: {seconds:6.1f} s wall, {cpu:6.1f} s CPU ({args.workers} "
                      f"workers) {load()}", flush=True)
            for name in list(configs)[1:]:
                print(f"pair {r + 1}: {name} / old = {times[name][-1] / times['old'][-1]:.3f} "
                      f"wall, {cpus[name][-1] / cpus['old'][-1]:.3f} CPU", flush=True)
        old = sum(times["old"])
        for name in list(configs)[1:]:
            new = sum(times[name])
            print(f"all pairs: old {old:.1f} s, {name} {new:.1f} s: {name} / old = "
                  f"{new / old:.3f} wall (aim <= 0.5), "
                  f"{sum(cpus[name]) / sum(cpus['old']):.3f} CPU {load()}")
        if not args.no_timers:
            print("MuJoCo timers, the rake's scene with the pear:")
            for name in ("old", "new"):
                t = timers(trees[name], args.rest_steps)
                print(f" {name} (integrator {t['integrator']}, {t['trial_steps']} trial steps):")
                print(timer_line("rest", t["rest"]))
                print(timer_line("trial", t["trial"]))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
