"""Experiment config files: a path, or one of the package's own configs by name, read and validated."""

from __future__ import annotations

from pathlib import Path

from ..core.errors import ConfigError
from .parse import parse_config
from .settings import ExperimentConfig

#: The experiment configs the package carries: a link to the repository's experiments/, so
#: an installed wheel runs `reproduce` and `collect --config paper` outside a checkout.
EXPERIMENTS_DIR = Path(__file__).resolve().parents[1] / "experiments"


def builtin_experiments() -> list[str]:
    """The names of the experiment configs the package carries (paper, smoke, ...)."""
    return sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.toml"))


def config_path(path: str | Path) -> Path:
    """The file a ``--config`` names: the path itself when it exists; otherwise, for a bare
    name (``paper``, ``paper.toml``) or ``experiments/<name>.toml`` (the commands the docs
    give, run outside a checkout), the package's own config of that name."""
    path = Path(path)
    if path.is_file():
        return path
    bare = len(path.parts) == 1 or (len(path.parts) == 2 and path.parts[0] == "experiments")
    if bare and path.suffix in ("", ".toml"):
        builtin = EXPERIMENTS_DIR / f"{path.stem}.toml"
        if builtin.is_file():
            return builtin
    return path


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config file (or a built-in one, by name:
    ``config_path``)."""
    path = config_path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"no config {path}: neither a file nor a built-in experiment "
                          f"({', '.join(builtin_experiments())})") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config {path} is not UTF-8 text (byte {exc.start}: "
                          f"{exc.object[exc.start:exc.start + 1]!r}); TOML files are UTF-8") from None
    return parse_config(text, str(path))


__all__ = ["EXPERIMENTS_DIR", "builtin_experiments", "config_path", "load_config"]
