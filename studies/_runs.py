"""What the studies share: the sim-to-real studies' two arguments, a simulated run and
the imported real run; scratch runs (so a study never writes into the run it
measures); the kinds of manipulator; and a study's exit on a bad input (one line, 2)."""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

from icub_aff_sim.core.names import POSTURES, TOOLS

#: The manipulators of each kind, as the paper's experiments split them.
KINDS: dict[str, tuple[str, ...]] = {"hands": tuple(POSTURES), "tools": tuple(TOOLS)}


def run_study(main: Callable[[], None], name: str) -> None:
    """Run a study's ``main``; a bad input (the package's own errors, a file it cannot
    read) is one line on stderr and exit status 2, not a traceback."""
    from icub_aff_sim.core.errors import IcubAffSimError

    try:
        main()
    except (IcubAffSimError, OSError) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        sys.exit(2)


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


def scratch_run(into: Path, like: Path, views, trials=None) -> Path:
    """A scratch run at ``into`` with ``like``'s config and manifest, the views table
    ``views`` and the trials table ``trials`` (None: ``like``'s own trials)."""
    import pyarrow.parquet as pq

    from icub_aff_sim.storage.rundir import as_run
    from icub_aff_sim.storage.tables import write_views

    like, run = Path(like), as_run(into)
    if trials is None:
        shutil.copytree(like / "trials", run.root / "trials")
    else:
        (run.root / "trials").mkdir(parents=True)
        pq.write_table(trials, run.root / "trials" / "part-scratch.parquet")
    for name in ("manifest.json", "config.toml"):
        if (like / name).is_file():
            shutil.copy(like / name, run.root / name)
    run.views_dir.mkdir(parents=True)
    write_views(views, run.views_dir)
    return run.root


def mixed_views_run(into: Path, trials_run: Path, views_from: dict[str, Path]) -> Path:
    """A scratch run at ``into``: ``trials_run``'s trials, config and manifest, with its
    views table but each shape of ``views_from`` taking that run's views instead (shapes
    absent from ``trials_run``'s views are added; the swap of
    icub_aff_sim.learning.view_swap.swap_views). For swapping silhouettes between runs."""
    from icub_aff_sim.learning.rows import load_views
    from icub_aff_sim.learning.view_swap import swap_views
    from icub_aff_sim.storage.rundir import as_run

    src = as_run(trials_run).require_run()
    views = load_views(src)
    by_run: dict[Path, list[str]] = {}
    for shape, other in views_from.items():
        by_run.setdefault(Path(other), []).append(shape)
    for other, shapes in by_run.items():
        views = swap_views(views, load_views(other), shapes)
    return scratch_run(into, src.root, views)
