"""What the sim-to-real studies share: their two arguments, a simulated run and the
imported real run, and a scratch copy of the simulated run (so a study never writes
into the run it measures)."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path


def sim_and_real(doc: str) -> argparse.Namespace:
    """The command line ``SIM REAL`` of a study whose docstring is ``doc``."""
    parser = argparse.ArgumentParser(description=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sim", type=Path, help="a simulated run (make reproduce)")
    parser.add_argument("real", type=Path, help="the imported real run (import-published)")
    return parser.parse_args()


def scratch_copy(run: Path, into: Path, *leave_out: str) -> Path:
    """``run`` copied to ``into``/sim, without the entries matching ``leave_out``."""
    copy = Path(into) / "sim"
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns(*leave_out))
    return copy


def mixed_views_run(into: Path, trials_run: Path, views_from: dict[str, Path]) -> Path:
    """A scratch run at ``into``: ``trials_run``'s trials, config and manifest, with its
    views table but each shape of ``views_from`` taking that run's views instead (shapes
    absent from ``trials_run``'s views are added; the swap of
    icub_aff_sim.learning.view_swap.swap_views). For swapping silhouettes between runs."""
    from icub_aff_sim.learning.rows import load_views
    from icub_aff_sim.learning.view_swap import swap_views
    from icub_aff_sim.storage.rundir import as_run
    from icub_aff_sim.storage.tables import write_views

    src = as_run(trials_run).require_run()
    run = as_run(into)
    shutil.copytree(src.root / "trials", run.root / "trials")
    for name in ("manifest.json", "config.toml"):
        if (src.root / name).is_file():
            shutil.copy(src.root / name, run.root / name)
    views = load_views(src)
    by_run: dict[Path, list[str]] = {}
    for shape, other in views_from.items():
        by_run.setdefault(Path(other), []).append(shape)
    for other, shapes in by_run.items():
        views = swap_views(views, load_views(other), shapes)
    run.views_dir.mkdir(parents=True)
    write_views(views, run.views_dir)
    return run.root
