"""The commands of the published plain-text format: import-published, export-published."""

from __future__ import annotations

import argparse

from .options import PathArg, add_command, require_run


def _cmd_import_published(args: argparse.Namespace) -> int:
    """Import the published real-iCub dataset folder into a run directory.

    Read the published hand-posture dataset (cont_desc_noheader.txt,
    cont_eff_noheader.txt and, when present, tool_cont_desc_noheader.txt,
    tool_cont_eff_noheader.txt) into RUN: trials/part-published.parquet,
    views/views.parquet and manifest.json, so evaluate, predict, select and regress work
    on the real robot's data. A malformed line is refused with file:line; an OUT that
    holds another run is refused.

    example: icub-aff-sim import-published ~/hand-posture-affordances --out runs/real
    """
    from ..storage.published import import_published

    s = import_published(args.dir, args.out)
    views = ", ".join(f"{k} {v}" for k, v in s.views.items())
    print(f"imported {s.hand_trials} hand trials and {s.tool_trials} tool trials from {args.dir} "
          f"into {args.out}; views: {views}")
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def _cmd_export_published(args: argparse.Namespace) -> int:
    """Write a run in the published plain-text format (for the original MATLAB code).

    Write the run's ok trials and views as cont_desc_noheader.txt,
    cont_eff_noheader.txt, tool_cont_desc_noheader.txt and tool_cont_eff_noheader.txt
    (ids of the published dataset; u, v pixel columns written as 0, since runs do not
    record them; shapes without a published id left out and listed).

    example: icub-aff-sim export-published runs/paper --out runs/paper/published
    """
    from ..storage.published_export import export_published

    run = require_run(args.run)
    out = args.out or run.published_dir
    own = out.resolve() == run.published_dir.resolve()
    s = export_published(run, out, overwrite=args.force or own)
    print(f"exported {s.hand_trials} hand trials and {s.tool_trials} tool trials of {args.run} "
          f"to {', '.join(str(f) for f in s.files)} (u, v pixel columns written as 0)")
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def add_parsers(sub) -> None:
    p = add_command(sub, "import-published", _cmd_import_published)
    p.add_argument("dir", action=PathArg, metavar="DIR", help="the published dataset folder")
    p.add_argument("--out", action=PathArg, required=True, help="run directory to write")

    p = add_command(sub, "export-published", _cmd_export_published, run=True)
    p.add_argument("--out", action=PathArg, default=None, help="folder (default RUN/published)")
    p.add_argument("--force", action="store_true", help="overwrite published files in --out")
