"""A small campaign run for the environments' tests: a posture, a tool and a generated
tool, every action, on the pear (12 trials, ~10 s)."""

import pytest

from configs import campaign_toml
from icub_aff_sim.config import parse_config
from icub_aff_sim.pipeline.campaign import run_campaign

ACTIONS = ("tapFromRight", "tapFromLeft", "draw", "push")


@pytest.fixture(scope="module")
def campaign_run(tmp_path_factory):
    text = campaign_toml("envs", 5, ["straight", "rake"], ["pear"], ACTIONS,
                         extra="[tool_family]\ncount = 1\nseed = 1\n")
    run = tmp_path_factory.mktemp("envs") / "run"
    run_campaign(parse_config(text), run, workers=1, progress=False)
    return run
