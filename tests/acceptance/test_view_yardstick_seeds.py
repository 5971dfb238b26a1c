"""The tool views' yardstick on the paper's campaign: our tool views make the hand-trained
network choose as the robot's own views make it choose, on the same trials.

A whole `reproduce --real` of experiments/paper.toml per campaign seed (the paper's 2017,
and 2018, 2019: 480 trials each, about 3-4 min with one worker), against the published
dataset beside the checkout (skipped without it): for each of stick, hook and rake the
draw selection with our views within 0.15 of that with the robot's, the accuracy on the
tools within 1.5 points, and 48 of 48 effect cells at the paper's seed.
"""

import re
from pathlib import Path

import pytest

from icub_aff_sim.learning.view_swap import view_yardstick
from icub_aff_sim.pipeline.reproduce import reproduce
from layout2016 import real_dataset

PAPER = Path(__file__).parents[2] / "experiments" / "paper.toml"


@pytest.mark.slow
@pytest.mark.skipif(real_dataset() is None, reason="the published dataset is not beside the checkout")
@pytest.mark.parametrize("seed", [2017, 2018, 2019])
def test_our_tool_views_make_the_network_choose_as_the_robots_do(tmp_path, seed):
    config = tmp_path / "paper.toml"
    text = PAPER.read_text()
    config.write_text(re.sub(r"(?m)^seed = 2017$", f"seed = {seed}", text, count=1))
    out = tmp_path / "run"
    reproduce(config, out, workers=1, progress=False, real=real_dataset())
    result = view_yardstick(out, out / "real")
    for tool in ("stick", "hook", "rake"):
        assert result.draw_gap(tool) <= 0.15, (tool, result.selection)
    assert result.accuracy_gap <= 1.5
    report = (out / "report" / "report.md").read_text()
    assert "## Our tool views against the robot's" in report
    assert "Our views make the network choose as the robot's do." in report
    if seed == 2017:
        assert "48 of 48 cells agree" in report
