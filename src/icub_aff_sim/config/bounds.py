"""The bounds of an experiment's sizes and ranges, and the checked counts of the command
line and the environment (workers, limits, flush size): each bound says what it guards."""

from __future__ import annotations

import os

from ..core.errors import ConfigError

#: Trials of one campaign at most: 1,000,000 trials take about 3 days on 2 cores at ~4
#: trials/s (the paper's 2,016 take 9 minutes), and a campaign's trial list is held in memory.
MAX_TRIALS = 1_000_000
#: Views per shape at most: a view takes ~0.15 s to render and describe, so 1,000 views of
#: the 10 shapes of the paper take about half an hour (the published lists have 12-15).
MAX_VIEWS = 1_000
#: Equal-frequency bins per PCA component at most (the paper: 2, the median split).
MAX_BINS = 20
#: Parent configurations of the network at most (bins ** (2 components)): the network
#: keeps dense counts over them, for each action and 5 x 5 effect cells; 20 bins of the
#: paper's 2 components give 160,000 (~130 MB), 12 components of 2 bins 16.8 million (13 GB).
MAX_PARENT_CONFIGS = 20**4
#: Seeds at most: TOML integers are 64-bit, and numpy seeds are non-negative.
MAX_SEED = 2**63 - 1
#: Where [noise] regions may place an object, root frame [m]: the table top
#: (scene.TABLE_X, scene.TABLE_Y; not imported here, so configs load without MuJoCo).
TABLE_LIMITS: dict[str, tuple[float, float]] = {"x": (-1.25, -0.05), "y": (-1.00, 0.40)}
#: What the friction and mass factors may be: beyond 10x the object is another object.
SCALE_LIMITS = (0.01, 10.0)

#: Worker processes at most: each holds its own MuJoCo scene (~200 MB), so 64 of them
#: need ~13 GB; more than the machine's cores only queue.
MAX_WORKERS = 64
#: An image's width and height [px], each: the config's size, --size and an Imaginer's.
IMAGE_PX = (16, 4096)

#: What each [tool_family] range may span: [m] or [deg].
FAMILY_LIMITS: dict[str, tuple[float, float]] = {
    "shaft_length": (0.08, 0.45),
    "head_length": (0.0, 0.20),
    "head_angle": (0.0, 180.0),
    "blade_drop": (0.0, 0.06),
    "radius": (0.004, 0.025),
}


def count_within(value, flag: str, maximum: int, why: str, kind: str = "an integer") -> int:
    """``value`` if it is an integer in 1..``maximum``, else ConfigError saying ``why`` the
    limit is there."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{flag} must be {kind}, got {value!r}")
    if value < 1:
        raise ConfigError(f"{flag} must be at least 1, got {value}")
    if value > maximum:
        raise ConfigError(f"{flag} must be at most {maximum:,} ({why}), got {value:,}")
    return value


def check_limit(limit: int | None, flag: str = "--limit") -> int | None:
    """A number of trials to run at most (0 or more), or None for all, else ConfigError."""
    if limit is not None and limit < 0:
        raise ConfigError(f"{flag} must be 0 or more, got {limit}")
    return limit


def check_workers(workers: int, flag: str = "--workers") -> int:
    """A number of worker processes in 1..MAX_WORKERS, else ConfigError."""
    return count_within(workers, flag, MAX_WORKERS,
                        "each worker holds its own MuJoCo scene, ~200 MB")


def env_number(name: str, default: float, kind: type, maximum: float) -> float:
    """The number in environment variable ``name`` (``default`` when unset): of ``kind``,
    finite, above 0 and at most ``maximum``, else one line naming the variable."""
    text = os.environ.get(name)
    if text is None:
        return default
    try:
        value = kind(text)
    except ValueError:
        value = None
    if value is None or not 0 < value <= maximum:  # NaN fails the comparison
        what = "an integer" if kind is int else "a number"
        raise ConfigError(f"{name} must be {what} in (0, {maximum:g}], got {text!r}")
    return value


def flush_every() -> int:
    """Trials a campaign buffers before it writes a part file: 24, or
    ICUB_AFF_SIM_FLUSH_EVERY (at most 10,000: the buffered trials are lost to a crash)."""
    return env_number("ICUB_AFF_SIM_FLUSH_EVERY", 24, int, 10_000)


__all__ = ["FAMILY_LIMITS", "IMAGE_PX", "MAX_BINS", "MAX_PARENT_CONFIGS", "MAX_SEED", "MAX_TRIALS", "MAX_VIEWS",
           "MAX_WORKERS", "SCALE_LIMITS", "TABLE_LIMITS", "check_limit", "check_workers",
           "count_within", "env_number", "flush_every"]
