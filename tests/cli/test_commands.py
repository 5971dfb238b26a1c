"""Every command the parser registers: --help exits 0 with a usage line and an example; an
unknown option exits 2 with one line on stderr that names the command's --help."""

from __future__ import annotations

import subprocess
import sys

import pytest

from icub_aff_sim.cli import build_parser, main

#: Every command, as the parser has them: a command added later is covered without a line here.
COMMANDS = tuple(build_parser().commands.choices)


def _exit_code(argv: list[str]) -> int:
    """The status main() leaves with when argparse ends it (--help, a bad argument)."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    return stop.value.code


def _required_arguments(command: str) -> list[str]:
    """A placeholder for each argument the command requires, so that the only error left
    in its arguments is the one a test adds."""
    argv = []
    for action in build_parser().commands.choices[command]._actions:
        if (action.option_strings and not action.required) or action.nargs in ("?", "*", 0):
            continue
        value = str(action.choices[0]) if action.choices else "x"
        argv += [*action.option_strings[:1], value]
    return argv


def _usage_and_example(out: str, command: str) -> None:
    assert out.startswith(f"usage: icub-aff-sim {command} ")
    examples = [line for line in out.splitlines() if line.startswith("example: ")]
    assert len(examples) == 1 and f"icub-aff-sim {command}" in examples[0], out


def _one_line_naming_help(err: str, command: str) -> str:
    assert err.endswith("\n") and err.count("\n") == 1, err
    line = err.rstrip("\n")
    assert line.startswith(f"icub-aff-sim {command}: error: ")
    assert line.endswith(f" (see icub-aff-sim {command} --help)")
    return line


def test_the_commands_are_read_from_the_parser():
    assert {"imagine", "collect", "evaluate", "transfer", "replay", "numerics"} <= set(COMMANDS)
    assert len(COMMANDS) == len(set(COMMANDS))


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_the_usage_and_an_example(command, capsys):
    assert _exit_code([command, "--help"]) == 0
    out, err = capsys.readouterr()
    _usage_and_example(out, command)
    assert err == ""


@pytest.mark.parametrize("command", COMMANDS)
def test_an_unknown_option_is_one_line_and_exit_2(command, capsys):
    assert _exit_code([command, "--no-such-option"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    _one_line_naming_help(err, command)


@pytest.mark.parametrize("command", COMMANDS)
def test_an_unknown_option_beside_valid_arguments_is_named(command, capsys):
    assert _exit_code([command, *_required_arguments(command), "--no-such-option"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    line = _one_line_naming_help(err, command)
    assert line == (f"icub-aff-sim {command}: error: unrecognized arguments: --no-such-option "
                    f"(see icub-aff-sim {command} --help)")


def test_an_unknown_option_of_the_root_is_one_line_and_exit_2(capsys):
    assert _exit_code(["--no-such-option"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith("icub-aff-sim: error: ") and err.endswith(" (see icub-aff-sim --help)\n")


def _program(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "icub_aff_sim.cli", *argv],
                          capture_output=True, text=True, timeout=120)


def test_the_program_exits_0_on_help():
    proc = _program("transfer", "--help")
    assert proc.returncode == 0, proc.stderr
    _usage_and_example(proc.stdout, "transfer")


def test_the_program_exits_2_on_an_unknown_option():
    proc = _program("collect", "--config", "x", "--out", "x", "--no-such-option")
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert _one_line_naming_help(proc.stderr, "collect") == (
        "icub-aff-sim collect: error: unrecognized arguments: --no-such-option "
        "(see icub-aff-sim collect --help)")
