"""The commands of the published plain-text format: import-published, export-published."""

from __future__ import annotations

import argparse

from .options import PathArg, add_command, require_run

#: The published layouts (storage/published.py reads 2017, storage/published2016.py 2016);
#: named here so that building the parser imports no table code.
FORMATS = ("2017", "2016")


def _cmd_import_published(args: argparse.Namespace) -> int:
    """Import a published real-iCub dataset folder (2017 or 2016 layout) into a run directory.

    The layout is detected (or given with --format). 2017: the hand-posture dataset
    (cont_desc_noheader.txt, cont_eff_noheader.txt and, when present,
    tool_cont_desc_noheader.txt, tool_cont_eff_noheader.txt). 2016: the tool dataset,
    <tool>/<object>/<action>/effData.txt (rows `tool object action initX initY initU initV
    finalX finalY finalU finalV`, or the 8 numbers alone), its own descriptors in
    descData.txt at the top (kept apart, in RUN/views2016: they are not the paper's 13),
    and optionally a 2017 tool_cont_desc_noheader.txt beside the folders for views the
    learning can use. Writes RUN's trials/part-published.parquet, views and manifest.json,
    so evaluate, predict, select and regress work on the real robot's data. A malformed
    line is refused with file:line, an unknown folder name with the known ones; an OUT
    that holds another run is refused; a refusal writes nothing.

    example: icub-aff-sim import-published ~/visual-affordances-of-objects-and-tools --out runs/real2016
    """
    from ..storage.published2016 import import_any_published

    s = import_any_published(args.dir, args.out, args.format)
    views = ", ".join(f"{k} {v}" for k, v in s.views.items()) or "none"
    print(f"imported {s.hand_trials} hand trials and {s.tool_trials} tool trials from {args.dir} "
          f"({s.layout} layout) into {args.out}; views: {views}")
    if s.views2016:
        print("  2016 descriptors (views2016): "
              + ", ".join(f"{k} {v}" for k, v in s.views2016.items()))
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def _cmd_export_published(args: argparse.Namespace) -> int:
    """Write a run in a published plain-text format (for the original MATLAB code).

    --format 2017 (default): the run's ok trials and views as cont_desc_noheader.txt,
    cont_eff_noheader.txt, tool_cont_desc_noheader.txt and tool_cont_eff_noheader.txt
    (ids of the published dataset; shapes without a published id left out and listed).
    --format 2016: the ok trials of the stick, rake and hook as
    <tool>/<object>/<action>/effData.txt, and descData.txt when the run holds 2016
    descriptors (a 2016 import; a run's 13 paper descriptors are never written as them).
    u, v pixel columns are written as 0, since runs do not record them.

    example: icub-aff-sim export-published runs/tools2016 --format 2016 --out runs/tools2016/as2016
    """
    from ..storage.published_export import export_published, export_published_2016

    run = require_run(args.run)
    out = args.out or run.published_dir
    own = out.resolve() == run.published_dir.resolve()
    write = export_published_2016 if args.format == "2016" else export_published
    s = write(run, out, overwrite=args.force or own)
    files = (f"{len(s.files)} files under {out}" if args.format == "2016"
             else ", ".join(str(f) for f in s.files))
    print(f"exported {s.hand_trials} hand trials and {s.tool_trials} tool trials of {args.run} "
          f"to {files} (u, v pixel columns written as 0)")
    for note in s.notes:
        print(f"  note: {note}")
    return 0


def add_parsers(sub) -> None:
    p = add_command(sub, "import-published", _cmd_import_published)
    p.add_argument("dir", action=PathArg, metavar="DIR", help="the published dataset folder")
    p.add_argument("--out", action=PathArg, required=True, help="run directory to write")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="the folder's layout: 2017 (the hand-posture dataset's four files) or "
                        "2016 (<tool>/<object>/<action>/effData.txt); default: detected")

    p = add_command(sub, "export-published", _cmd_export_published, run=True)
    p.add_argument("--out", action=PathArg, default=None, help="folder (default RUN/published)")
    p.add_argument("--force", action="store_true", help="overwrite published files in --out")
    p.add_argument("--format", choices=FORMATS, default="2017",
                   help="2017: the hand-posture dataset's four files (default); 2016: the tool "
                        "dataset's <tool>/<object>/<action>/effData.txt folders")
