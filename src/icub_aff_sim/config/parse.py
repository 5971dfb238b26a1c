"""Experiment configs: TOML files in experiments/, validated into settings.py's dataclasses.

Every problem is a ConfigError naming the file and the key: a malformed TOML, an
unknown section or key (typos do not pass silently), an unknown manipulator, object or
action (with the known names), a count below its minimum, a range the wrong way round.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..core.errors import ConfigError
from ..core.names import Action, manipulator, object_kind
from .bounds import (
    FAMILY_LIMITS,
    IMAGE_PX,
    MAX_BINS,
    MAX_PARENT_CONFIGS,
    MAX_TRIALS,
    MAX_VIEWS,
    SCALE_LIMITS,
    TABLE_LIMITS,
)
from .checks import (
    _fraction,
    _int,
    _is_number,
    _keys,
    _names,
    _number,
    _range,
    _section,
    _seed,
    _shown,
    _step_of,
    _table,
)
from .settings import (
    HEAD_KINDS,
    PHYSICS_TIMESTEPS,
    REST_TIMESTEPS,
    CampaignConfig,
    ExperimentConfig,
    LearningConfig,
    NoiseConfig,
    PhysicsConfig,
    ToolFamilyConfig,
    campaign_size,
)

_SECTIONS = {"experiment", "imagination", "campaign", "noise", "learning", "tool_family",
             "physics"}
#: [noise] keys in degrees, and keys that are a (hand, tool) pair in metres
_DEGREE_KEYS = {"finger_sd", "grasp_yaw_sd", "grasp_tilt_sd", "grasp_roll_sd"}
_PAIR_KEYS = {"vision_sd", "vision_lateral_sd", "tracking_sd", "speed_sd"}


def parse_config(text: str, source: str = "<config>") -> ExperimentConfig:
    """Validate the TOML text of an experiment config."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source} is not valid TOML: {exc}") from None
    return config_from_table(raw, source)


def config_from_table(raw: dict, source: str = "<config>") -> ExperimentConfig:
    """Validate an experiment config already read into tables: a parsed TOML file, or
    the resolved config a run's manifest keeps (:meth:`ExperimentConfig.as_dict`)."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{source} must be a table of sections")
    _keys(source, raw, _SECTIONS)
    exp = raw.get("experiment", {})
    _table(source, "experiment", exp, {"name", "seed"})
    name = exp.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source} [experiment] name must be a non-empty string")
    seed = _seed(f"{source} [experiment] seed", exp.get("seed", 0))
    views, size = _imagination(source, raw.get("imagination", {}))

    if "campaign" not in raw:
        raise ConfigError(f"{source} has no [campaign] section")
    camp = raw["campaign"]
    where = _table(source, "campaign", camp, {"manipulators", "objects", "actions", "repetitions",
                                              "tool_repetitions"})
    for key in ("manipulators", "objects", "actions", "repetitions"):
        if key not in camp:
            raise ConfigError(f"{where} lacks {key}")
    too_many = (f"a campaign has at most {MAX_TRIALS:,} trials, about 3 days on 2 cores; split "
                "a larger one into configs of distinct [experiment] seeds")
    tool_reps = None
    if "tool_repetitions" in camp:
        tool_reps = _int(f"{where} tool_repetitions", camp["tool_repetitions"], 1, MAX_TRIALS,
                         too_many)
    actions = _names(f"{where} actions", camp["actions"], Action.parse)
    campaign = CampaignConfig(
        manipulators=_names(f"{where} manipulators", camp["manipulators"], manipulator),
        objects=_names(f"{where} objects", camp["objects"], object_kind),
        actions=tuple(Action.parse(a).label for a in actions),
        repetitions=_int(f"{where} repetitions", camp["repetitions"], 1, MAX_TRIALS, too_many),
        tool_repetitions=tool_reps,
    )
    family = parse_tool_family(raw["tool_family"], source) if "tool_family" in raw else None
    trials = campaign_size(campaign, family)
    if trials > MAX_TRIALS:
        raise ConfigError(f"{where} has {trials:,} trials, more than {MAX_TRIALS:,} (about 3 "
                          "days on 2 cores): lower repetitions, or split it into several "
                          "configs of distinct [experiment] seeds, each collected into its own run")
    return ExperimentConfig(name=name, seed=seed, campaign=campaign,
                            noise=parse_noise(raw.get("noise", {}), source),
                            learning=parse_learning(raw.get("learning", {}), source),
                            views=views, image_size=size, source=source, tool_family=family,
                            physics=parse_physics(raw.get("physics", {}), source))


def parse_physics(table, source: str = "<config>") -> PhysicsConfig:
    """Validate a ``[physics]`` table (settings.PhysicsConfig says what each key is)."""
    where = _table(source, "physics", table, {"timestep", "sleep", "rest_timestep"})
    step = _step_of(where, "timestep", table.get("timestep", PhysicsConfig.timestep),
                    PHYSICS_TIMESTEPS, " (a whole number of steps in the 40 ms control period, "
                    "each measured)")
    sleep = table.get("sleep", PhysicsConfig.sleep)
    if not isinstance(sleep, bool):
        raise ConfigError(f"{where} sleep must be true or false, got {_shown(sleep)}")
    # unsaid: the default's rest step, never finer than the step; without sleep, the step
    default = max(PhysicsConfig.rest_timestep, step) if sleep else step
    rest = _step_of(where, "rest_timestep", table.get("rest_timestep", default), REST_TIMESTEPS)
    if rest < step or not math.isclose(rest / step, round(rest / step), rel_tol=1e-9):
        raise ConfigError(f"{where} rest_timestep must be a whole number of timesteps ({step:g} s), "
                          f"got {rest:g}")
    if not sleep and rest != step:
        raise ConfigError(f"{where} rest_timestep is the step while the object sleeps: it needs "
                          "sleep = true")
    return PhysicsConfig(timestep=step, sleep=sleep, rest_timestep=rest)


def _imagination(source: str, img) -> tuple[int | str, tuple[int, int]]:
    """The views and image size of an ``[imagination]`` table."""
    where = _table(source, "imagination", img, {"views", "size"})
    views = img.get("views", 12)
    if views != "published":  # the published view list of each shape (view_plan.view_plan)
        if isinstance(views, str):
            raise ConfigError(f"{where} views must be a count or \"published\", got {views!r}")
        views = _int(f"{where} views", views, 1, MAX_VIEWS,
                     "each view is rendered; the published lists have 12-15")
    size_text = img.get("size", "320x240")
    if not isinstance(size_text, str):
        raise ConfigError(f"{where} size must be a string WIDTHxHEIGHT such as \"320x240\", "
                          f"got {size_text!r}")
    try:
        w, h = (int(v) for v in size_text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"{where} size must be WIDTHxHEIGHT, got {size_text!r}") from None
    lo, hi = IMAGE_PX
    if not (lo <= w <= hi and lo <= h <= hi):
        raise ConfigError(f"{where} size must be within {lo}..{hi} px each way, got {size_text!r}")
    return views, (w, h)


def parse_noise(table, source: str = "<config>") -> NoiseConfig:
    """Validate a ``[noise]`` table; missing keys take the defaults."""
    where = _section(source, "noise", table, NoiseConfig)
    kwargs: dict = {}
    for key, value in table.items():
        at = f"{where} {key}"
        if key == "yaw":
            if not isinstance(value, bool):
                raise ConfigError(f"{at} must be true or false, got {_shown(value)}")
            kwargs[key] = value
        elif key == "grasp_compliance":
            kwargs[key] = _number(at, value, 0.0, 10.0, closed_hi=True, unit=" rad/(N m)")
        elif key in ("offset_sd", "timing_jitter", "grasp_slide_sd", "grasp_slide_mean",
                     "tool_roll_extra"):
            kwargs[key] = _fraction(at, value)
        elif key in _DEGREE_KEYS:
            if not _is_number(value) or not 0 <= value < 45:  # NaN fails the comparison
                raise ConfigError(f"{at} must be a number of degrees in [0, 45), "
                                  f"got {_shown(value)}")
            kwargs[key] = float(value)
        elif key in _PAIR_KEYS:
            if not (isinstance(value, list) and len(value) == 2
                    and all(_is_number(v) and 0 <= v < 1 for v in value)):
                unit = "(the sd of the log of the speed factor)" if key == "speed_sd" else "m"
                raise ConfigError(f"{at} must be [hand, tool]: two numbers in [0, 1) {unit}, "
                                  f"got {value!r}")
            kwargs[key] = tuple(float(v) for v in value)
        else:
            kwargs[key] = _noise_range(at, key, value)
    return NoiseConfig(**kwargs)


def _noise_range(where: str, key: str, value) -> tuple[float, ...]:
    """A placement region [x_min, x_max, y_min, y_max] on the table [m], or a range of
    scale factors [low, high] within :data:`SCALE_LIMITS`."""
    vals = _range(where, value)
    region = key.endswith("region")
    n = 4 if region else 2
    if len(vals) != n:
        raise ConfigError(f"{where} must have {n} numbers, got {len(vals)}")
    pairs = [vals[i : i + 2] for i in range(0, n, 2)]
    if any(a > b for a, b in pairs):
        raise ConfigError(f"{where}: each range must be [low, high], got {list(vals)}")
    if region:
        for axis, (a, b) in zip(("x", "y"), pairs, strict=True):
            lo, hi = TABLE_LIMITS[axis]
            if a < lo or b > hi:
                raise ConfigError(f"{where}: {axis} must lie on the table, within [{lo:g}, "
                                  f"{hi:g}] m of the root frame, got [{a:g}, {b:g}]")
    else:
        lo, hi = SCALE_LIMITS
        if vals[0] < lo or vals[1] > hi:
            raise ConfigError(f"{where}: scale factors must lie within [{lo:g}, {hi:g}], "
                              f"got {list(vals)}")
    return vals


def parse_tool_family(table: dict, source: str = "<config>") -> ToolFamilyConfig:
    """Validate a ``[tool_family]`` table; missing keys take the defaults."""
    import re

    where = _section(source, "tool_family", table, ToolFamilyConfig)
    kwargs: dict = {}
    if "count" in table:
        kwargs["count"] = _int(f"{where} count", table["count"], 1, 999, "names are <prefix>-NNN")
    if "seed" in table:
        kwargs["seed"] = _seed(f"{where} seed", table["seed"])
    if "prefix" in table:
        prefix = table["prefix"]
        if not isinstance(prefix, str) or not re.fullmatch(r"[a-z][a-z0-9]{0,11}", prefix):
            raise ConfigError(f"{where} prefix must be 1-12 lower-case letters or digits, "
                              f"starting with a letter, got {prefix!r}")
        kwargs["prefix"] = prefix
    if "heads" in table:
        heads = table["heads"]
        if (not isinstance(heads, list) or not heads or not all(isinstance(h, str) for h in heads)
                or len(set(heads)) != len(heads)):
            raise ConfigError(f"{where} heads must be a non-empty list of distinct head kinds "
                              f"among {', '.join(HEAD_KINDS)}")
        bad = [h for h in heads if h not in HEAD_KINDS]
        if bad:
            raise ConfigError(f"{where} heads: unknown head kind(s) {', '.join(bad)}; known: "
                              f"{', '.join(HEAD_KINDS)}")
        kwargs["heads"] = tuple(heads)
    if "head_weights" in table:
        weights = _range(f"{where} head_weights", table["head_weights"])
        n = len(kwargs.get("heads", HEAD_KINDS))
        if len(weights) != n or not all(w >= 0 for w in weights) or sum(weights) <= 0:
            raise ConfigError(f"{where} head_weights must be {n} weights >= 0 (one per head "
                              f"kind of heads), not all 0, got {table['head_weights']!r}")
        kwargs["head_weights"] = weights
    for key, (lo, hi) in FAMILY_LIMITS.items():
        if key not in table:
            continue
        vals = _range(f"{where} {key}", table[key])
        unit = "deg" if key == "head_angle" else "m"
        if len(vals) != 2 or vals[0] > vals[1]:
            raise ConfigError(f"{where} {key} must be a range [low, high] [{unit}], got "
                              f"{table[key]!r}")
        if vals[0] < lo or vals[1] > hi:
            raise ConfigError(f"{where} {key} must lie within [{lo:g}, {hi:g}] [{unit}], got "
                              f"{list(vals)}")
        kwargs[key] = vals
    return ToolFamilyConfig(**kwargs)


def parse_learning(table: dict, source: str = "<config>") -> LearningConfig:
    """Validate a ``[learning]`` table; missing keys take the paper's values."""
    where = _section(source, "learning", table, LearningConfig)
    kwargs = {key: learning_value(f"{where} {key}", key, value) for key, value in table.items()}
    settings = LearningConfig(**kwargs)
    configs = settings.bins ** (2 * settings.components)
    if configs > MAX_PARENT_CONFIGS:
        raise ConfigError(f"{where} bins {settings.bins} and components {settings.components} "
                          f"give {configs:,} parent configurations (bins ** (2 components)), "
                          f"more than {MAX_PARENT_CONFIGS:,}, which the network's dense "
                          "tables hold in memory: lower bins or components")
    return settings


def learning_value(where: str, key: str, value):
    """One validated value of LearningConfig field ``key``; messages start with ``where``
    (a config's key, or the command-line flag that overrides it)."""
    if key in ("hand_effect_noise", "tool_effect_noise"):
        return _number(where, value, 0.0, 1.0, unit=" m")
    if key == "seed":
        return _seed(where, value)
    if key == "train_fraction":
        fraction = _number(where, value, 0.0, 1.0)
        if fraction == 0.0:
            raise ConfigError(f"{where} must be within (0, 1), got 0")
        return fraction
    if key == "components":
        return _int(where, value, 1, 12, "the descriptors per block")
    if key == "bins":
        return _int(where, value, 2, MAX_BINS,
                    "each bin needs training rows in every parent configuration")
    if key == "effect_edges":
        edges = _range(where, value)
        if len(edges) != 4 or any(b <= a for a, b in zip(edges, edges[1:], strict=False)):
            raise ConfigError(f"{where} must be 4 increasing numbers [m] (5 bins, as the "
                              f"selection criteria need), got {list(edges)}")
        if not all(-1.0 < e < 1.0 for e in edges):
            raise ConfigError(f"{where} must lie within (-1, 1) m (the table's size), "
                              f"got {list(edges)}")
        return edges
    raise ConfigError(f"{where}: unknown learning setting")


__all__ = ["config_from_table", "learning_value", "parse_config", "parse_learning",
           "parse_noise", "parse_physics", "parse_tool_family"]
