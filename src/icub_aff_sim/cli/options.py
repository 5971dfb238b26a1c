"""What every command's arguments share: the one-line-error parser, a subcommand
registered from its docstring, path and size arguments, exit codes, the run and count
checks."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..config import IMAGE_PX, MAX_WORKERS
from ..core.errors import ConfigError

EXIT_ERROR = 2
EXIT_PARTIAL = 3
#: --workers by default: every CPU, within the bound of config.MAX_WORKERS
DEFAULT_WORKERS = min(MAX_WORKERS, max(1, os.cpu_count() or 1))


def image_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}") from None
    lo, hi = IMAGE_PX
    if not (lo <= w <= hi and lo <= h <= hi):
        raise argparse.ArgumentTypeError(f"image size must be within {lo}..{hi} px, got {text}")
    return w, h


class PathArg(argparse.Action):
    """Stores a path argument as a Path; a blank one is noted and refused by main() in
    one line, before any work: Path("") is ".", the current folder, which a run or an
    output would then be written into."""

    def __call__(self, parser, namespace, values, option_string=None):
        given = values if isinstance(values, list) else [values]
        if any(isinstance(v, str) and not v.strip() for v in given) and not hasattr(namespace, "blank_path"):
            namespace.blank_path = option_string or self.metavar or self.dest.upper()
        paths = [v if v is None else Path(v) for v in given]
        setattr(namespace, self.dest, paths if isinstance(values, list) else paths[0])


def refuse_blank_path(args: argparse.Namespace) -> None:
    flag = getattr(args, "blank_path", None)
    if flag is not None:
        raise ConfigError(f"{flag} is empty: give a path (an empty one would mean the current "
                          "folder)")


def check_counts(args: argparse.Namespace) -> None:
    """--workers and --limit, checked before a run's folder or lock is created."""
    from ..config import check_limit, check_workers

    check_workers(args.workers)
    check_limit(getattr(args, "limit", None))


def require_run(path: Path, flag: str = ""):
    """The RunDir at ``path``, refused in one line if it is not a run (manifest checked);
    ``flag`` names the option that gave it."""
    from ..storage.rundir import RunDir

    return RunDir(path).require_run(flag)


def add_command(sub, name: str, func, run: bool = False, more: str = "") -> argparse.ArgumentParser:
    """Register subcommand ``name`` run by ``func``, documented by the docstring of
    ``func``: its first paragraph is the one-line help, its last (``example: ...``) the
    epilog, the paragraphs between them the description. ``run``: the command's first
    argument is a run directory; ``more``: a last sentence of the description."""
    import inspect

    paragraphs = [" ".join(p.split()) for p in inspect.cleandoc(func.__doc__).split("\n\n")]
    help_line = paragraphs[0].rstrip(".")
    p = sub.add_parser(name, help=help_line[0].lower() + help_line[1:],
                       description=" ".join([*paragraphs[1:-1], more]).strip() or None,
                       epilog=paragraphs[-1])
    if run:
        p.add_argument("run", action=PathArg, help="run directory")
    p.set_defaults(func=func)
    return p


class Parser(argparse.ArgumentParser):
    """An argument error is one line, as every other bad input: what is wrong and where
    the usage is (argparse would print the whole usage block first)."""

    commands = None  # the root's subcommands: an unknown option is the command's error

    def error(self, message: str):
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_args(self, args=None, namespace=None):
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            command = self.commands.choices.get(getattr(ns, "command", None)) if self.commands else None
            (command or self).error(f"unrecognized arguments: {' '.join(extra)}")
        return ns


__all__ = ["EXIT_ERROR", "EXIT_PARTIAL", "DEFAULT_WORKERS", "image_size", "PathArg",
           "refuse_blank_path", "check_counts", "require_run", "add_command", "Parser"]
