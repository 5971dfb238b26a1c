"""The checks of one config value for parse.py (private to the config package): each
returns the value validated or raises a ConfigError that names the file, the section and
the key (``where``) and says what is allowed."""

from __future__ import annotations

import math
from dataclasses import fields

from ..core.errors import ConfigError
from .bounds import MAX_SEED


def _keys(where: str, table: dict, allowed: set[str]) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def _kind(value) -> str:
    """How a message names the TOML type of ``value``."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    return f"a {type(value).__name__}"  # dates and times


def _shown(value) -> str:
    """``value`` as a message shows it: TOML's booleans as TOML writes them."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    return repr(value)


def _table(source: str, name: str, table, allowed: set[str]) -> str:
    """Check that config section [name] is a table whose keys are among ``allowed``;
    returns how messages name it."""
    where = f"{source} [{name}]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table (a TOML section), got {_kind(table)}")
    _keys(where, table, allowed)
    return where


def _section(source: str, name: str, table, settings: type) -> str:
    """:func:`_table` with the fields of the dataclass ``settings`` as its keys."""
    return _table(source, name, table, {f.name for f in fields(settings)})


def _int(where: str, value, minimum: int, maximum: int, why: str) -> int:
    """An integer within [minimum, maximum]; ``why`` says what bounds the maximum."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where} must be an integer, got {_shown(value)}")
    if value < minimum:
        raise ConfigError(f"{where} must be at least {minimum}, got {value}")
    if value > maximum:
        raise ConfigError(f"{where} must be at most {maximum:,} ({why}), got {value:,}")
    return value


def _seed(where: str, value) -> int:
    return _int(where, value, 0, MAX_SEED, "a 64-bit integer")


def _names(where: str, value, check) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where} must be a non-empty list of names")
    for v in value:
        check(v)
    if len(set(value)) != len(value):
        raise ConfigError(f"{where} lists a name twice")
    return tuple(value)


def _range(where: str, value) -> tuple[float, ...]:
    """A list of finite numbers (TOML's ``nan`` and ``inf`` are refused)."""
    if not isinstance(value, list) or not all(_is_number(v) for v in value):
        raise ConfigError(f"{where} must be a list of numbers, got {value!r}")
    if not all(math.isfinite(v) for v in value):
        raise ConfigError(f"{where} must be finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fraction(where: str, value) -> float:
    """A number in [0, 1)."""
    if not _is_number(value) or not 0 <= value < 1:  # NaN fails the comparison
        raise ConfigError(f"{where} must be a number in [0, 1), got {_shown(value)}")
    return float(value)


def _number(where: str, value, lo: float, hi: float, closed_hi: bool = False,
            unit: str = "") -> float:
    """A finite number in [lo, hi) (or [lo, hi]), of ``unit`` (" m", say)."""
    if not (_is_number(value) and math.isfinite(value)
            and lo <= value and (value <= hi if closed_hi else value < hi)):
        raise ConfigError(f"{where} must be a number in [{lo:g}, {hi:g}{']' if closed_hi else ')'}"
                          f"{unit}, got {_shown(value)}")
    return float(value)


def _step_of(where: str, key: str, value, allowed: tuple[float, ...], why: str = "") -> float:
    """``value`` as the one of the ``allowed`` steps [s] it is, or a ConfigError."""
    for t in allowed:
        if _is_number(value) and math.isclose(value, t, rel_tol=1e-9):
            return t
    shown = ", ".join(f"{t:g}" for t in allowed)
    raise ConfigError(f"{where} {key} must be one of {shown} s{why}, got {_shown(value)}")
