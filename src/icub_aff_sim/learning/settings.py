"""The learning settings of a run: its [learning] table, overridden, and their record.

The one resolver of what the learning stage uses on a run: the run's own ``[learning]``
(RUN/config.toml; the paper's values for a run without one, such as an imported
dataset) or settings given by the caller, with overrides applied and validated, and the
network's hyper-parameters. metrics.json and a transfer's result record them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from ..config import LearningConfig, load_config, parse_learning
from ..storage.rundir import RunDir, as_run
from .network import AffordanceNetwork

#: The paper's effect noise for hand data [m] (docs/reference.md section 5); tool data had none.
HAND_EFFECT_NOISE = LearningConfig.hand_effect_noise


@dataclass(frozen=True)
class SettingsRecord:
    """The learning settings as a result records them (metrics.json ``settings``)."""

    hand_effect_noise: float
    tool_effect_noise: float
    seed: int
    network: dict  # the network's hyper-parameters
    source: str  # where the settings came from
    overridden: dict  # {key: value} of every override applied
    train_fraction: float | None = None  # recorded by evaluate, not by a transfer

    def to_json(self) -> dict:
        out = {"hand_effect_noise": self.hand_effect_noise,
               "tool_effect_noise": self.tool_effect_noise, "seed": self.seed}
        if self.train_fraction is not None:
            out["train_fraction"] = self.train_fraction
        return {**out, "network": self.network, "from": self.source,
                "overridden": self.overridden}


@dataclass(frozen=True)
class LearningSettings:
    """The settings to learn with on a run, where they came from and what overrode them."""

    config: LearningConfig
    source: str
    overridden: dict  # {key: value}; "network": the network's arguments when given
    network_args: dict  # the AffordanceNetwork arguments

    @property
    def hyperparameters(self) -> dict:
        return AffordanceNetwork(**self.network_args).hyperparameters

    def record(self, with_train_fraction: bool = False) -> SettingsRecord:
        cfg = self.config
        return SettingsRecord(cfg.hand_effect_noise, cfg.tool_effect_noise, cfg.seed,
                              self.hyperparameters, self.source, self.overridden,
                              cfg.train_fraction if with_train_fraction else None)


def _run_config(run_dir: Path | RunDir) -> tuple[LearningConfig, str]:
    """The ``[learning]`` settings of a run's experiment config (RUN/config.toml), or the
    paper's values for a run without one (an imported dataset); and where they came from."""
    path = as_run(run_dir).config_path
    if path.is_file():
        return load_config(path).learning, f"{path} [learning]"
    return LearningConfig(), "the paper's values (the run has no config.toml)"


def resolve_settings(run_dir: Path | RunDir, settings: LearningConfig | None = None,
                     network_args: dict | None = None, **overrides) -> LearningSettings:
    """The learning settings to use on a run: ``settings`` if given, else the run's own
    [learning] (or the paper's values), with every override that is not None applied and
    validated (keys of LearningConfig: a bad value is a ConfigError). The network's
    arguments are ``network_args`` when given (recorded as overridden), else the
    settings' own."""
    if settings is None:
        settings, source = _run_config(run_dir)
    else:
        source = "given by the caller"
    changed = {k: v for k, v in overrides.items() if v is not None}
    if changed:
        table = {k: list(v) if isinstance(v, tuple) else v
                 for k, v in {**asdict(settings), **changed}.items()}
        settings = parse_learning(table, "overrides:")
    if network_args is not None:
        changed["network"] = dict(network_args)
    else:
        network_args = settings.network_args()
    return LearningSettings(settings, source, changed, network_args)


__all__ = ["HAND_EFFECT_NOISE", "LearningSettings", "SettingsRecord", "resolve_settings"]
