"""The ``icub-aff-sim`` argument parser: the root and each group's commands, in the order
its help lists them."""

from __future__ import annotations

import argparse

from .. import __version__
from . import collect, data, learning, replay, system, vision
from .options import Parser


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="icub-aff-sim",
        description="A MuJoCo testbed regenerating the iCub hand-to-tool affordance experiment "
        "(Saponaro et al., ICDL-EpiRob 2017): simulated iCub, imagination of silhouettes, "
        "shape descriptors.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    parser.commands = sub
    for group in (vision, collect, data, learning, replay, system):
        group.add_parsers(sub)
    return parser


__all__ = ["build_parser"]
