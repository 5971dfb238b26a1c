"""Experiment configs: TOML files in experiments/, validated into dataclasses.

Every problem is a ConfigError naming the file and the key: a malformed TOML, an
unknown section or key (typos do not pass silently), an unknown manipulator, object or
action (with the known names), a count below its minimum, a range the wrong way round.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from .core.errors import ConfigError
from .core.names import ACTION_NAMES, Action, manipulator, object_kind


@dataclass(frozen=True)
class NoiseConfig:
    """Noise of a trial, drawn from its seed. Ranges are uniform unless said otherwise."""

    #: object placement regions, root frame [m]: (x_min, x_max, y_min, y_max)
    hand_region: tuple[float, float, float, float] = (-0.42, -0.32, -0.26, -0.14)
    tool_region: tuple[float, float, float, float] = (-0.52, -0.42, -0.24, -0.14)
    yaw: bool = True  # uniform yaw in [0, 2 pi)
    offset_sd: float = 0.005  # [m] Gaussian offset of the approach and roll points, per axis
    timing_jitter: float = 0.10  # roll time multiplied by U(1 - j, 1 + j)
    friction_range: tuple[float, float] = (0.8, 1.2)  # multiplies the object's friction
    mass_range: tuple[float, float] = (0.8, 1.2)  # multiplies the object's mass
    # The robot's own physical sources (issue 12); each draws from its own stream of the
    # trial's seed, so turning one on or off changes nothing else. Pairs are
    # (hand trials, tool trials); the defaults are experiments/paper.toml's, fitted by
    # benchmarks/calibrate_noise.py, with the evidence for each in that file's comments.
    #: [m] sd of the vision's error locating the object along x (the eyes' depth
    #: direction) and along y (lateral): the plan is made from the estimate, the object
    #: stays where it is. Stereo depth error grows with distance squared, lateral linearly.
    vision_sd: tuple[float, float] = (0.014, 0.035)
    vision_lateral_sd: tuple[float, float] = (0.014, 0.006)
    #: [m] sd per horizontal axis of the Cartesian controller's error at each waypoint
    #: (the approach point and the end of the roll miss independently)
    tracking_sd: tuple[float, float] = (0.007, 0.006)
    #: sd of the log of the roll's speed factor (the controller's trial-to-trial speed;
    #: the roll's duration is divided by exp(N(0, sd))) [dimensionless]
    speed_sd: tuple[float, float] = (0.0, 0.6)
    #: [deg] sd of each finger flexion joint about its posture (tendon-driven fingers)
    finger_sd: float = 7.0
    #: how the tool sits in the hand, drawn per trial; the controller still believes the
    #: nominal grasp: [m] along the handle; [deg] yaw (in the table plane), tilt (tip up or
    #: down) and roll (about the shaft)
    grasp_slide_sd: float = 0.02
    grasp_yaw_sd: float = 8.0
    grasp_tilt_sd: float = 0.0
    grasp_roll_sd: float = 0.0
    #: [rad/(N m)] how the tool gives under load: 0 welds it to the hand; above 0 it turns
    #: in the fist (yaw and tilt) on springs of stiffness 1 / compliance
    grasp_compliance: float = 0.0
    #: [m] where the tool sits along the handle on average, beyond the robot's model of
    #: it (> 0: the tip reaches further out than the plan believes; the trial's slide is
    #: this plus N(0, grasp_slide_sd))
    grasp_slide_mean: float = 0.04
    #: [m] how much further than planned a held tool's tap and push roll carries its
    #: working point along the roll (the arm's momentum with the tool's lever)
    tool_roll_extra: float = 0.06

    def without_robot_noise(self) -> NoiseConfig:
        """This config with every source of issue 12 at zero (placement, yaw, offsets,
        timing, friction and mass kept): the trials as they were before the robot's noise."""
        from dataclasses import replace

        return replace(self, vision_sd=(0.0, 0.0), vision_lateral_sd=(0.0, 0.0),
                       tracking_sd=(0.0, 0.0), speed_sd=(0.0, 0.0), finger_sd=0.0,
                       grasp_slide_sd=0.0, grasp_yaw_sd=0.0, grasp_tilt_sd=0.0,
                       grasp_roll_sd=0.0, grasp_compliance=0.0, grasp_slide_mean=0.0,
                       tool_roll_extra=0.0)


@dataclass(frozen=True)
class LearningConfig:
    """How the affordance network learns from a run (docs/reference.md sections 5-7); the
    defaults are the paper's. Not part of the config's digest: it shapes the networks,
    not the trials, so changing it retrains on the same run."""

    hand_effect_noise: float = 0.02  # [m] half-width of the uniform noise on each hand effect of each expanded row
    tool_effect_noise: float = 0.0  # [m] the same for tool rows (the paper: none)
    seed: int = 0  # of the effect noise and of the train/test split
    train_fraction: float = 0.8  # training share of the hand/hand and tool/tool experiments
    components: int = 2  # PCA components kept per block (manipulator, object)
    bins: int = 2  # equal-frequency bins per component (2: the median split)
    effect_edges: tuple[float, float, float, float] = (-0.06, -0.025, 0.025, 0.06)  # [m], 5 bins

    def network_args(self) -> dict:
        """The AffordanceNetwork hyper-parameters these settings name."""
        return {"n_components": self.components, "component_bins": self.bins,
                "effect_edges": tuple(self.effect_edges)}


@dataclass(frozen=True)
class CampaignConfig:
    manipulators: tuple[str, ...]
    objects: tuple[str, ...]
    actions: tuple[str, ...]
    repetitions: int
    #: repetitions of every tool (the listed ones and the family's); None: ``repetitions``
    tool_repetitions: int | None = None


#: Head kinds of a generated tool: a straight stick, a hook (90 deg), a rake (bar and
#: blade), an angled head (a tip at ``head_angle`` from the shaft, in the hook's plane).
HEAD_KINDS: tuple[str, ...] = ("none", "hook", "rake", "angled")
#: What each [tool_family] range may span: [m] or [deg].
FAMILY_LIMITS: dict[str, tuple[float, float]] = {
    "shaft_length": (0.08, 0.45),
    "head_length": (0.0, 0.20),
    "head_angle": (0.0, 180.0),
    "blade_drop": (0.0, 0.06),
    "radius": (0.004, 0.025),
}


@dataclass(frozen=True)
class ToolFamilyConfig:
    """A family of generated tools (family.py): ``count`` tools ``<prefix>-NNN``, their
    parameters drawn uniformly from these ranges by a generator seeded with ``seed``.
    The defaults span tools that can and cannot draw, push and tap."""

    count: int = 24
    seed: int = 0
    prefix: str = "gen"
    heads: tuple[str, ...] = HEAD_KINDS
    #: [m] grip centre to the working point; from 0.19: a shorter tool puts the hand beyond
    #: the arm's reach at the far end of the tool region (NoiseConfig.tool_region)
    shaft_length: tuple[float, float] = (0.19, 0.30)
    head_length: tuple[float, float] = (0.03, 0.12)  # [m] hook tip, rake bar width, angled tip
    head_angle: tuple[float, float] = (30.0, 150.0)  # [deg] angled head, from the shaft's line
    blade_drop: tuple[float, float] = (0.005, 0.04)  # [m] rake blade below the shaft axis
    radius: tuple[float, float] = (0.006, 0.014)  # [m] shaft and tip radius
    #: how often each of ``heads`` is drawn (relative weights, one per head); None: alike
    head_weights: tuple[float, ...] | None = None


@dataclass(frozen=True)
class ExperimentConfig:
    name: str
    seed: int
    campaign: CampaignConfig
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    views: int | str = 12  # a count per shape, or "published" (the published view list)
    image_size: tuple[int, int] = (320, 240)
    source: str = ""
    learning: LearningConfig = field(default_factory=LearningConfig)
    tool_family: ToolFamilyConfig | None = None

    def digest(self) -> str:
        """A hash of everything that shapes the trial data (not the file's name or path).
        Keys a config does not use (tool_repetitions, [tool_family]) are left out, so
        configs written before them keep their hash."""
        campaign = asdict(self.campaign)
        if campaign["tool_repetitions"] is None:
            del campaign["tool_repetitions"]
        payload = {
            "seed": self.seed,
            "campaign": campaign,
            "noise": asdict(self.noise),
        }
        if self.tool_family is not None:
            payload["tool_family"] = asdict(self.tool_family)
            if payload["tool_family"]["head_weights"] is None:  # hashes as before the key
                del payload["tool_family"]["head_weights"]
        text = json.dumps(payload, sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def as_dict(self) -> dict:
        out = {
            "experiment": {"name": self.name, "seed": self.seed},
            "imagination": {"views": self.views, "size": f"{self.image_size[0]}x{self.image_size[1]}"},
            "campaign": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self.campaign).items()
                         if not (k == "tool_repetitions" and v is None)},
            "noise": {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self.noise).items()},
            "learning": {k: list(v) if isinstance(v, tuple) else v
                         for k, v in asdict(self.learning).items()},
        }
        if self.tool_family is not None:
            out["tool_family"] = {k: list(v) if isinstance(v, tuple) else v
                                  for k, v in asdict(self.tool_family).items() if v is not None}
        return out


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

_SECTIONS = {"experiment", "imagination", "campaign", "noise", "learning", "tool_family"}
#: [noise] keys in degrees, and keys that are a (hand, tool) pair in metres
_DEGREE_KEYS = {"finger_sd", "grasp_yaw_sd", "grasp_tilt_sd", "grasp_roll_sd"}
_PAIR_KEYS = {"vision_sd", "vision_lateral_sd", "tracking_sd", "speed_sd"}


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
    if not isinstance(value, list) or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{where} must be a list of numbers, got {value!r}")
    if not all(math.isfinite(v) for v in value):
        raise ConfigError(f"{where} must be finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def campaign_size(campaign: CampaignConfig, family: ToolFamilyConfig | None) -> int:
    """How many trials a campaign has (campaign.trial_specs, counted without listing them)."""
    def reps(is_tool: bool) -> int:
        if is_tool and campaign.tool_repetitions is not None:
            return campaign.tool_repetitions
        return campaign.repetitions

    per_rep = len(campaign.objects) * len(campaign.actions)
    listed = sum(reps(manipulator(m).is_tool) for m in campaign.manipulators)
    generated = family.count * reps(True) if family is not None else 0
    return per_rep * (listed + generated)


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
                            views=views, image_size=size, source=source, tool_family=family)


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
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ConfigError(f"{where} size must be within 16..4096 px each way, got {size_text!r}")
    return views, (w, h)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _fraction(where: str, value) -> float:
    """A number in [0, 1)."""
    if not _is_number(value) or not 0 <= value < 1:  # NaN fails the comparison
        raise ConfigError(f"{where} must be a number in [0, 1), got {_shown(value)}")
    return float(value)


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


def _number(where: str, value, lo: float, hi: float, closed_hi: bool = False,
            unit: str = "") -> float:
    """A finite number in [lo, hi) (or [lo, hi]), of ``unit`` (" m", say)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not (lo <= value and (value <= hi if closed_hi else value < hi)):
        raise ConfigError(f"{where} must be a number in [{lo:g}, {hi:g}{']' if closed_hi else ')'}"
                          f"{unit}, got {_shown(value)}")
    return float(value)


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


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config {path} is not UTF-8 text (byte {exc.start}: "
                          f"{exc.object[exc.start:exc.start + 1]!r}); TOML files are UTF-8") from None
    return parse_config(text, str(path))


__all__ = ["ExperimentConfig", "CampaignConfig", "LearningConfig", "ToolFamilyConfig", "load_config",
           "parse_config", "parse_learning", "learning_value", "parse_noise", "parse_tool_family", "campaign_size",
           "ACTION_NAMES", "HEAD_KINDS", "MAX_TRIALS", "MAX_VIEWS", "MAX_BINS",
           "MAX_PARENT_CONFIGS", "MAX_SEED", "MAX_WORKERS", "check_limit", "check_workers", "env_number",
           "flush_every"]
