"""The commands about the machine itself: numerics (the pinned numeric kernels)."""

from __future__ import annotations

import argparse

from .options import add_command


def _cmd_numerics(args: argparse.Namespace) -> int:
    """Show the numeric kernels trials are computed with here, or the variables that pin them.

    Trials are the same bit for bit on every x86-64 CPU when OpenBLAS runs its Sandybridge
    kernels on one thread, glibc's libm its plain (not FMA) variants and NumPy its
    baseline loops. The command line pins them by itself; a Python program that runs
    trials must be started with the variables --env prints (they act when a process
    starts). Exit status 1 when this process is not pinned (beyond x86-64: always).

    example: eval "$(icub-aff-sim numerics --env)" && python my_campaign.py
    """
    import json
    import shlex

    from ..core.numerics import pinned_variables, status, unpinned_note

    if args.env:
        for key, value in pinned_variables().items():
            print(f"export {key}={shlex.quote(value)}")
        return 0
    s = status()
    if args.json:
        print(json.dumps({**s.as_dict(), "identity": s.identity()}, indent=2))
    else:
        print(f"machine {s.machine}, {s.libc}")
        print(f"BLAS: {'; '.join(s.blas) or 'none found'}")
        print(f"NumPy dispatch above its baseline: {' '.join(s.numpy_dispatch) or 'none'}")
        print(f"libm: {s.libm} variants")
        print(f"pinned: {'yes' if s.pinned else 'no'} ({s.identity()})")
        note = unpinned_note()
        if note:
            print(note)
    return 0 if s.pinned else 1


def add_parsers(sub) -> None:
    p = add_command(sub, "numerics", _cmd_numerics)
    p.add_argument("--env", action="store_true",
                   help="print the pinned variables as shell export lines")
    p.add_argument("--json", action="store_true", help="print the measured state as JSON")
