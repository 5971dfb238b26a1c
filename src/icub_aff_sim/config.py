"""Experiment configs: TOML files in experiments/, validated into dataclasses.

Every problem is a ConfigError naming the file and the key: a malformed TOML, an
unknown section or key (typos do not pass silently), an unknown manipulator, object or
action (with the known names), a count below its minimum, a range the wrong way round.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from .errors import ConfigError
from .vocabulary import ACTION_NAMES, Action, manipulator, object_kind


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
    """How the affordance network learns from a run (REFERENCE sections 5-7); the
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


_SECTIONS = {"experiment", "imagination", "campaign", "noise", "learning", "tool_family"}
#: [noise] keys in degrees, and keys that are a (hand, tool) pair in metres
_DEGREE_KEYS = {"finger_sd", "grasp_yaw_sd", "grasp_tilt_sd", "grasp_roll_sd"}
_PAIR_KEYS = {"vision_sd", "vision_lateral_sd", "tracking_sd", "speed_sd"}


def _keys(where: str, table: dict, allowed: set[str]) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def _section(source: str, name: str, table, settings: type) -> str:
    """Check that config section [name] is a table whose keys are fields of the dataclass
    ``settings``; returns how messages name it."""
    where = f"{source} [{name}]"
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table")
    _keys(where, table, {f.name for f in fields(settings)})
    return where


def _int(where: str, value, minimum: int, maximum: int | None = None, why: str = "") -> int:
    """An integer within [minimum, maximum]; ``why`` says what bounds the maximum."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{where} must be an integer, got {value!r}")
    if value < minimum:
        raise ConfigError(f"{where} must be at least {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise ConfigError(f"{where} must be at most {maximum} ({why}), got {value}")
    return value


def _names(where: str, value, check) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where} must be a non-empty list of names")
    for v in value:
        check(v)
    if len(set(value)) != len(value):
        raise ConfigError(f"{where} lists a name twice")
    return tuple(value)


def _range(where: str, value, lo: float = 0.0) -> tuple[float, ...]:
    if not isinstance(value, list) or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{where} must be a list of numbers")
    return tuple(float(v) for v in value)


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
    _keys(f"{source} [experiment]", exp, {"name", "seed"})
    name = exp.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{source} [experiment] name must be a non-empty string")
    seed = _int(f"{source} [experiment] seed", exp.get("seed", 0), 0)

    img = raw.get("imagination", {})
    _keys(f"{source} [imagination]", img, {"views", "size"})
    views = img.get("views", 12)
    if views != "published":  # the published view list of each shape (imagination.view_plan)
        if isinstance(views, str):
            raise ConfigError(f"{source} [imagination] views must be a count or \"published\", "
                              f"got {views!r}")
        views = _int(f"{source} [imagination] views", views, 1)
    size_text = img.get("size", "320x240")
    try:
        w, h = (int(v) for v in str(size_text).lower().split("x"))
    except ValueError:
        raise ConfigError(f"{source} [imagination] size must be WIDTHxHEIGHT, got {size_text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ConfigError(f"{source} [imagination] size must be within 16..4096 px each way, "
                          f"got {size_text!r}")

    if "campaign" not in raw:
        raise ConfigError(f"{source} has no [campaign] section")
    camp = raw["campaign"]
    _keys(f"{source} [campaign]", camp, {"manipulators", "objects", "actions", "repetitions",
                                         "tool_repetitions"})
    for key in ("manipulators", "objects", "actions", "repetitions"):
        if key not in camp:
            raise ConfigError(f"{source} [campaign] lacks {key}")
    campaign = CampaignConfig(
        manipulators=_names(f"{source} [campaign] manipulators", camp["manipulators"], manipulator),
        objects=_names(f"{source} [campaign] objects", camp["objects"], object_kind),
        actions=_names(f"{source} [campaign] actions", camp["actions"], Action.parse),
        repetitions=_int(f"{source} [campaign] repetitions", camp["repetitions"], 1),
    )
    tool_reps = None
    if "tool_repetitions" in camp:
        tool_reps = _int(f"{source} [campaign] tool_repetitions", camp["tool_repetitions"], 1)
    campaign = CampaignConfig(
        campaign.manipulators, campaign.objects,
        tuple(Action.parse(a).label for a in campaign.actions), campaign.repetitions, tool_reps,
    )
    family = parse_tool_family(raw["tool_family"], source) if "tool_family" in raw else None

    noise_raw = raw.get("noise", {})
    allowed = {f.name for f in fields(NoiseConfig)}
    _keys(f"{source} [noise]", noise_raw, allowed)
    kwargs = {}
    for key, value in noise_raw.items():
        where = f"{source} [noise] {key}"
        if key == "yaw":
            if not isinstance(value, bool):
                raise ConfigError(f"{where} must be true or false")
            kwargs[key] = value
        elif key == "grasp_compliance":
            if not isinstance(value, int | float) or isinstance(value, bool) or not 0 <= value <= 10:
                raise ConfigError(f"{where} must be a number in [0, 10] rad/(N m), got {value!r}")
            kwargs[key] = float(value)
        elif key in ("offset_sd", "timing_jitter", "grasp_slide_sd", "grasp_slide_mean",
                     "tool_roll_extra"):
            if not isinstance(value, int | float) or isinstance(value, bool) or not 0 <= value < 1:
                raise ConfigError(f"{where} must be a number in [0, 1), got {value!r}")
            kwargs[key] = float(value)
        elif key in _DEGREE_KEYS:
            if not isinstance(value, int | float) or isinstance(value, bool) or not 0 <= value < 45:
                raise ConfigError(f"{where} must be a number of degrees in [0, 45), got {value!r}")
            kwargs[key] = float(value)
        elif key in _PAIR_KEYS:
            if not (isinstance(value, list) and len(value) == 2 and all(
                    isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v < 1 for v in value)):
                raise ConfigError(f"{where} must be [hand, tool]: two numbers in [0, 1) m, got {value!r}")
            kwargs[key] = tuple(float(v) for v in value)
        else:
            vals = _range(where, value)
            n = 4 if key.endswith("region") else 2
            if len(vals) != n:
                raise ConfigError(f"{where} must have {n} numbers, got {len(vals)}")
            pairs = [vals[i : i + 2] for i in range(0, n, 2)]
            if any(a > b for a, b in pairs):
                raise ConfigError(f"{where}: each range must be [low, high], got {list(vals)}")
            if key.endswith("_range") and vals[0] <= 0:
                raise ConfigError(f"{where}: scale factors must be positive, got {list(vals)}")
            kwargs[key] = vals
    return ExperimentConfig(name=name, seed=seed, campaign=campaign, noise=NoiseConfig(**kwargs),
                            learning=parse_learning(raw.get("learning", {}), source),
                            views=views, image_size=(w, h), source=source, tool_family=family)


def parse_tool_family(table: dict, source: str = "<config>") -> ToolFamilyConfig:
    """Validate a ``[tool_family]`` table; missing keys take the defaults."""
    import re

    where = _section(source, "tool_family", table, ToolFamilyConfig)
    kwargs: dict = {}
    if "count" in table:
        kwargs["count"] = _int(f"{where} count", table["count"], 1, 999, "names are <prefix>-NNN")
    if "seed" in table:
        kwargs["seed"] = _int(f"{where} seed", table["seed"], 0)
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
        if (len(weights) != n or not all(math.isfinite(w) and w >= 0 for w in weights)
                or sum(weights) <= 0):
            raise ConfigError(f"{where} head_weights must be {n} weights >= 0 (one per head "
                              f"kind of heads), not all 0, got {table['head_weights']!r}")
        kwargs["head_weights"] = weights
    for key, (lo, hi) in FAMILY_LIMITS.items():
        if key not in table:
            continue
        vals = _range(f"{where} {key}", table[key])
        unit = "deg" if key == "head_angle" else "m"
        if len(vals) != 2 or not all(math.isfinite(v) for v in vals) or vals[0] > vals[1]:
            raise ConfigError(f"{where} {key} must be a range [low, high] [{unit}], got "
                              f"{table[key]!r}")
        if vals[0] < lo or vals[1] > hi:
            raise ConfigError(f"{where} {key} must lie within [{lo:g}, {hi:g}] [{unit}], got "
                              f"{list(vals)}")
        kwargs[key] = vals
    return ToolFamilyConfig(**kwargs)


def _number(where: str, value, lo: float, hi: float, closed_hi: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not (lo <= value and (value <= hi if closed_hi else value < hi)):
        raise ConfigError(f"{where} must be a number in [{lo:g}, {hi:g}{']' if closed_hi else ')'}, "
                          f"got {value!r}")
    return float(value)


def parse_learning(table: dict, source: str = "<config>") -> LearningConfig:
    """Validate a ``[learning]`` table; missing keys take the paper's values."""
    where = _section(source, "learning", table, LearningConfig)
    kwargs: dict = {}
    for key in ("hand_effect_noise", "tool_effect_noise"):
        if key in table:
            kwargs[key] = _number(f"{where} {key}", table[key], 0.0, 1.0)
    if "seed" in table:
        kwargs["seed"] = _int(f"{where} seed", table["seed"], 0)
    if "train_fraction" in table:
        value = _number(f"{where} train_fraction", table["train_fraction"], 0.0, 1.0)
        if value == 0.0:
            raise ConfigError(f"{where} train_fraction must be within (0, 1), got 0")
        kwargs["train_fraction"] = value
    if "components" in table:
        kwargs["components"] = _int(f"{where} components", table["components"], 1, 12,
                                    "the descriptors per block")
    if "bins" in table:
        kwargs["bins"] = _int(f"{where} bins", table["bins"], 2)
    if "effect_edges" in table:
        edges = _range(f"{where} effect_edges", table["effect_edges"])
        if (len(edges) != 4 or not all(math.isfinite(e) for e in edges)
                or any(b <= a for a, b in zip(edges, edges[1:], strict=False))):
            raise ConfigError(f"{where} effect_edges must be 4 increasing numbers [m] (5 bins, "
                              f"as the selection criteria need), got {list(edges)}")
        kwargs["effect_edges"] = edges
    return LearningConfig(**kwargs)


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
           "parse_config", "parse_learning", "parse_tool_family", "ACTION_NAMES", "HEAD_KINDS"]
