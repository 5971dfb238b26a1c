"""The experiment's config: TOML -> frozen, validated dataclasses, and the bounds they keep.

settings.py holds the dataclasses, bounds.py the limits and the checked counts of the
command line and environment, parse.py the validation of a TOML file; their public
names are the package's.
"""

from .bounds import (
    FAMILY_LIMITS,
    MAX_BINS,
    MAX_PARENT_CONFIGS,
    MAX_SEED,
    MAX_TRIALS,
    MAX_VIEWS,
    MAX_WORKERS,
    SCALE_LIMITS,
    TABLE_LIMITS,
    check_limit,
    check_workers,
    count_within,
    env_number,
    flush_every,
)
from .parse import (
    config_from_table,
    learning_value,
    load_config,
    parse_config,
    parse_learning,
    parse_noise,
    parse_tool_family,
)
from .settings import (
    HEAD_KINDS,
    CampaignConfig,
    ExperimentConfig,
    LearningConfig,
    NoiseConfig,
    ToolFamilyConfig,
    campaign_size,
)

__all__ = [
    "FAMILY_LIMITS",
    "HEAD_KINDS",
    "MAX_BINS",
    "MAX_PARENT_CONFIGS",
    "MAX_SEED",
    "MAX_TRIALS",
    "MAX_VIEWS",
    "MAX_WORKERS",
    "SCALE_LIMITS",
    "TABLE_LIMITS",
    "CampaignConfig",
    "ExperimentConfig",
    "LearningConfig",
    "NoiseConfig",
    "ToolFamilyConfig",
    "campaign_size",
    "check_limit",
    "check_workers",
    "config_from_table",
    "count_within",
    "env_number",
    "flush_every",
    "learning_value",
    "load_config",
    "parse_config",
    "parse_learning",
    "parse_noise",
    "parse_tool_family",
]
