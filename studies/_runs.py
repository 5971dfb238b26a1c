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
    absent from ``trials_run``'s views are added). For swapping silhouettes between runs."""
    import pyarrow as pa
    import pyarrow.compute as pc

    from icub_aff_sim.core.errors import DatasetError
    from icub_aff_sim.storage.rundir import as_run
    from icub_aff_sim.storage.schema import VIEW_COLUMNS, VIEW_SET_COLUMN, read_views
    from icub_aff_sim.storage.tables import write_views

    def views(of: Path) -> pa.Table:
        table = read_views(as_run(of).require_run().views_table)
        if VIEW_SET_COLUMN in table.column_names:
            raise DatasetError(f"{of}'s views have separate hand and tool sets ({VIEW_SET_COLUMN}): "
                               "not swappable")
        return table.select(list(VIEW_COLUMNS))

    src = as_run(trials_run).require_run()
    run = as_run(into)
    shutil.copytree(src.root / "trials", run.root / "trials")
    for name in ("manifest.json", "config.toml"):
        if (src.root / name).is_file():
            shutil.copy(src.root / name, run.root / name)
    own = views(src.root)
    parts = [own.filter(pc.invert(pc.is_in(own.column("shape"), pa.array(list(views_from), pa.string()))))]
    for shape, other in views_from.items():
        theirs = views(other).cast(own.schema)
        parts.append(theirs.filter(pc.equal(theirs.column("shape"), shape)))
    run.views_dir.mkdir(parents=True)
    write_views(pa.concat_tables(parts), run.views_dir)
    return run.root
