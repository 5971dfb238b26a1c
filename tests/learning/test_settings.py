"""The one resolver of the learning settings: the run's [learning], overrides, the record."""

from __future__ import annotations

import pytest

from icub_aff_sim.config import LearningConfig
from icub_aff_sim.core.errors import ConfigError
from icub_aff_sim.learning.settings import resolve_settings

CONFIG = """
[campaign]
manipulators = ["straight", "rake"]
objects = ["pear"]
actions = ["draw"]
repetitions = 1

[learning]
seed = 3
components = 3
"""


def test_a_run_without_a_config_learns_with_the_papers_values(tmp_path):
    s = resolve_settings(tmp_path)
    assert s.config == LearningConfig() and s.overridden == {}
    assert s.source.startswith("the paper's values")
    assert s.network_args == LearningConfig().network_args()


def test_the_runs_own_settings_with_overrides_recorded(tmp_path):
    (tmp_path / "config.toml").write_text(CONFIG)
    s = resolve_settings(tmp_path, seed=None, hand_effect_noise=0.0)
    assert (s.config.seed, s.config.components, s.config.hand_effect_noise) == (3, 3, 0.0)
    assert s.overridden == {"hand_effect_noise": 0.0}  # None: not an override
    assert s.source.endswith("config.toml [learning]")
    record = s.record(with_train_fraction=True).to_json()
    assert list(record) == ["hand_effect_noise", "tool_effect_noise", "seed", "train_fraction",
                            "network", "from", "overridden"]
    assert record["network"]["n_components"] == 3
    assert "train_fraction" not in s.record().to_json()


def test_given_settings_and_network_arguments(tmp_path):
    args = {"n_components": 1, "component_bins": 2, "effect_edges": (-0.05, 0.0, 0.05, 0.1)}
    s = resolve_settings(tmp_path, LearningConfig(seed=9), args)
    assert s.source == "given by the caller" and s.config.seed == 9
    assert s.network_args == args and s.overridden == {"network": args}
    assert s.hyperparameters["n_components"] == 1


def test_a_bad_override_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="train_fraction"):
        resolve_settings(tmp_path, train_fraction=1.5)
