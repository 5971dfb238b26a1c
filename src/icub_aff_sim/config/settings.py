"""The experiment's settings: frozen dataclasses of its campaign, [noise], [learning],
[tool_family] and [physics] (parse.py validates a TOML file into them)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field

from ..core.names import manipulator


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
    # The robot's own physical sources; each draws from its own stream of the trial's
    # seed, so turning one on or off changes nothing else. Pairs are (hand trials, tool
    # trials); the defaults are experiments/paper.toml's, fitted by
    # studies/calibrate_noise.py to the published effects (docs/calibration/noise.md).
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
    grasp_slide_mean: float = 0.03
    #: [m] how much further than planned a held tool's tap and push roll carries its
    #: working point along the roll (the arm's momentum with the tool's lever)
    tool_roll_extra: float = 0.06

    def without_robot_noise(self) -> NoiseConfig:
        """This config with every one of the robot's own sources at zero (placement, yaw,
        offsets, timing, friction and mass kept): trials of an ideal robot."""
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


@dataclass(frozen=True)
class ToolFamilyConfig:
    """A family of generated tools (sim/tool_family.py): ``count`` tools ``<prefix>-NNN``, their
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


#: The physics steps a config may choose [s]: each a whole number of steps in the 40 ms control
#: period, and each measured against the default on the paper config (docs/physics-cost.md).
PHYSICS_TIMESTEPS = (0.001, 0.002, 0.004)
#: The steps a config may choose while the object sleeps [s]: whole numbers of steps in the
#: control period too, and each a whole number of the config's timestep.
REST_TIMESTEPS = (0.001, 0.002, 0.004, 0.008)


@dataclass(frozen=True)
class PhysicsConfig:
    """How the trials are integrated. The default, 2 ms, is what every calibration was
    made at; 4 ms runs the paper campaign in 0.68 of the time and moves its marginal
    cells (docs/physics-cost.md); 1 ms is the finer reference. A resting object sleeps
    unless ``sleep`` is false, and while it sleeps the arm alone is stepped at
    ``rest_timestep``: the paper campaign in 0.85 of the time of 2 ms throughout."""

    timestep: float = 0.002  # [s], one of PHYSICS_TIMESTEPS
    #: an object at rest sleeps (MuJoCo's sleeping islands) until something touches it
    sleep: bool = True
    #: the step while the object sleeps [s], one of REST_TIMESTEPS: nothing touches it
    #: then, and the arm alone moves (equal to timestep: one step throughout)
    rest_timestep: float = 0.004

    def changed(self) -> dict:
        """The settings that differ from the defaults: what a config's digest and its
        written form keep (a setting at its default hashes as a config without it)."""
        default = PhysicsConfig()
        return {k: v for k, v in asdict(self).items() if v != getattr(default, k)}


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
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def digest(self) -> str:
        """A hash of everything that shapes the trial data (not the file's name or path).
        Keys a config does not use (tool_repetitions, [tool_family], head_weights) are
        left out, so a config that does not use them hashes as one without those keys."""
        campaign = asdict(self.campaign)
        if campaign["tool_repetitions"] is None:
            del campaign["tool_repetitions"]
        payload = {
            "seed": self.seed,
            "campaign": campaign,
            "noise": asdict(self.noise),
        }
        if self.physics != PhysicsConfig():  # the default hashes as a config without [physics]
            payload["physics"] = self.physics.changed()
        if self.tool_family is not None:
            payload["tool_family"] = asdict(self.tool_family)
            if payload["tool_family"]["head_weights"] is None:  # unused: left out of the hash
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
        if self.physics != PhysicsConfig():
            out["physics"] = self.physics.changed()
        return out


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


__all__ = ["HEAD_KINDS", "PHYSICS_TIMESTEPS", "REST_TIMESTEPS", "CampaignConfig",
           "ExperimentConfig", "LearningConfig", "NoiseConfig", "PhysicsConfig", "ToolFamilyConfig", "campaign_size"]
