"""What `regress` reports for numerical noise and for real simulator changes.

Runs the paper config's campaign once as it is (the golden run, with its views and a
golden file) and once per variant, each in this process with one worker, the variant
applied in place; each variant's trials are judged against the golden file:

- noise:   every trial's initial object position moved by 1e-9 m (numerical noise);
- kernel:  the trials under the CPU's own kernels, not the pinned ones (another machine);
- draw:    the draw travels 1 cm further (actions.DRAW_TRAVEL + 0.01);
- pear:    the pear 20 % heavier (its mass scale x 1.2, inertia with it).

    python studies/regress_sensitivity.py --out /tmp/regress-study [--config experiments/paper.toml]

Prints, per variant, the verdict and the lines regress prints. About 2 minutes a variant
on one core; variants run two at a time (about 5 minutes in all on 2 cores, the golden
run's reproduce first when OUT holds none). Findings: docs/numerics.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("noise", "kernel", "draw", "pear")


def _apply(variant: str) -> None:
    from icub_aff_sim.sim import actions, trial

    if variant == "noise":
        original = trial.draw_noise

        def nudged(spec, noise, catalog=None):
            n = original(spec, noise, catalog)
            return dataclasses.replace(n, x=n.x + 1e-9, y=n.y + 1e-9)

        trial.draw_noise = nudged
    elif variant == "draw":
        actions.DRAW_TRAVEL += 0.01
    elif variant == "pear":
        original = trial.draw_noise

        def heavier(spec, noise, catalog=None):
            n = original(spec, noise, catalog)
            return dataclasses.replace(n, mass_scale=n.mass_scale * 1.2) if spec.object == "pear" else n

        trial.draw_noise = heavier


def _collect(variant: str, config: Path, out: Path, views: Path) -> None:
    """One variant's campaign into ``out`` (this process, one worker), with the golden views."""
    _apply(variant)
    from icub_aff_sim.config import load_config
    from icub_aff_sim.pipeline.campaign import run_campaign

    run_campaign(load_config(config), out, workers=1, progress=False)
    shutil.copytree(views, out / "views", dirs_exist_ok=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--config", type=Path, default=ROOT / "experiments" / "paper.toml")
    p.add_argument("--variant", choices=VARIANTS, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    from icub_aff_sim.core.numerics import reexec_pinned

    reexec_pinned()  # as the command line: the golden run and the variants pinned
    golden_run = args.out / "golden"
    if args.variant:
        _collect(args.variant, args.config, args.out / args.variant, golden_run / "views")
        return 0
    cli = [sys.executable, "-m", "icub_aff_sim.cli"]
    golden_file = args.out / "golden.json"
    if not (golden_run / "report").is_dir():
        subprocess.run([*cli, "reproduce", "--config", str(args.config), "--out", str(golden_run),
                        "--quiet"], check=True)
    subprocess.run([*cli, "regress", str(golden_run), "--golden", str(golden_file), "--update"],
                   check=True, stdout=subprocess.DEVNULL)
    procs = []
    for v in VARIANTS:
        if (args.out / v / "views").is_dir():
            continue
        env = dict(os.environ)
        if v == "kernel":  # the CPU's own kernels: none of the pinned variables
            from icub_aff_sim.core.numerics import MARKER, NOTED, VARIABLES

            for k in (*VARIABLES, NOTED):
                env.pop(k, None)
            env[MARKER] = "native"
        procs.append(subprocess.Popen([sys.executable, __file__, "--out", str(args.out),
                                       "--config", str(args.config), "--variant", v], env=env))
        if len(procs) == 2:
            for q in procs:
                q.wait()
            procs = []
    for q in procs:
        q.wait()
    for v in VARIANTS:
        r = subprocess.run([*cli, "regress", str(args.out / v), "--golden", str(golden_file)],
                           capture_output=True, text=True)
        print(f"== {v}: exit {r.returncode}")
        print(r.stdout.strip() or r.stderr.strip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
