"""Every value a user gives has a range, checked before anything is written: a config
section given as a value, NaN or infinity, a size that would take days or exhaust memory,
an integer written as a float or a boolean; and every numeric option of the commands."""

import re
from pathlib import Path

import pytest

from configs import campaign_toml
from icub_aff_sim.cli import main
from icub_aff_sim.config import (
    MAX_BINS,
    MAX_TRIALS,
    MAX_VIEWS,
    MAX_WORKERS,
    TABLE_LIMITS,
    campaign_size,
    load_config,
    parse_config,
)
from icub_aff_sim.core.errors import ConfigError, FeatureError

BASE = campaign_toml("bounds", 3, ["straight", "rake"], ["pear"], ["draw", "push"], 2)


def _with(section: str, line: str) -> str:
    """BASE with ``line`` in ``[section]`` (a new section after the campaign)."""
    if section == "campaign":
        return BASE.replace("repetitions = 2\n", line + "\n") if line.startswith("repetitions") \
            else BASE + line + "\n"
    if section == "experiment":
        return BASE.replace("seed = 3\n", line + "\n")
    return BASE + f"[{section}]\n{line}\n"


def _campaign() -> str:
    return BASE[BASE.index("[campaign]"):]


# (config text, the message the one line holds)
BAD_CONFIGS = {
    # a section given as a value
    "experiment = 5": ("experiment = 5\n" + _campaign(),
                       "[experiment] must be a table (a TOML section), got an integer"),
    "top-level noise = 5": ("noise = 5\n" + BASE,
                            "[noise] must be a table (a TOML section), got an integer"),
    "campaign = 5": ('campaign = 5\n[experiment]\nname = "x"\n',
                     "[campaign] must be a table (a TOML section), got an integer"),
    "imagination = 'x'": ("imagination = 'x'\n" + BASE,
                          "[imagination] must be a table (a TOML section), got a string"),
    "learning = [1]": ("learning = [1]\n" + BASE,
                       "[learning] must be a table (a TOML section), got an array"),
    "tool_family = true": ("tool_family = true\n" + BASE,
                           "[tool_family] must be a table (a TOML section), got a boolean"),
    "noise = 0.5": ("noise = 0.5\n" + BASE, "[noise] must be a table (a TOML section), got a float"),
    # NaN and infinity (TOML literals)
    "hand_region nan": (_with("noise", "hand_region = [nan, nan, -0.26, -0.14]"),
                        "[noise] hand_region must be finite numbers, got [nan, nan, -0.26, -0.14]"),
    "tool_region inf": (_with("noise", "tool_region = [-0.52, inf, -0.24, -0.14]"),
                        "[noise] tool_region must be finite numbers"),
    "friction_range inf": (_with("noise", "friction_range = [0.8, inf]"),
                           "[noise] friction_range must be finite numbers, got [0.8, inf]"),
    "mass_range -inf": (_with("noise", "mass_range = [-inf, 1.2]"),
                        "[noise] mass_range must be finite numbers"),
    "vision_sd nan": (_with("noise", "vision_sd = [nan, 0.03]"),
                      "[noise] vision_sd must be [hand, tool]: two numbers in [0, 1) m, got [nan, 0.03]"),
    "offset_sd nan": (_with("noise", "offset_sd = nan"),
                      "[noise] offset_sd must be a number in [0, 1), got nan"),
    "timing_jitter inf": (_with("noise", "timing_jitter = inf"),
                          "[noise] timing_jitter must be a number in [0, 1), got inf"),
    "finger_sd nan": (_with("noise", "finger_sd = nan"),
                      "[noise] finger_sd must be a number of degrees in [0, 45), got nan"),
    "grasp_compliance inf": (_with("noise", "grasp_compliance = inf"),
                             "[noise] grasp_compliance must be a number in [0, 10] rad/(N m), got inf"),
    "learning noise nan": (_with("learning", "hand_effect_noise = nan"),
                           "[learning] hand_effect_noise must be a number in [0, 1) m, got nan"),
    "train_fraction nan": (_with("learning", "train_fraction = nan"),
                           "[learning] train_fraction must be a number in [0, 1), got nan"),
    "effect_edges inf": (_with("learning", "effect_edges = [-0.06, -0.025, 0.025, inf]"),
                         "[learning] effect_edges must be finite numbers"),
    "shaft_length nan": (_with("tool_family", "shaft_length = [0.2, nan]"),
                         "[tool_family] shaft_length must be finite numbers"),
    "head_weights inf": (_with("tool_family", "head_weights = [1, 1, 1, inf]"),
                         "[tool_family] head_weights must be finite numbers"),
    # sizes that would take days or exhaust memory
    "repetitions 1e9": (_with("campaign", "repetitions = 1000000000"),
                        f"[campaign] repetitions must be at most {MAX_TRIALS:,} (a campaign has at "
                        f"most {MAX_TRIALS:,} trials"),
    "tool_repetitions 1e9": (_with("campaign", "tool_repetitions = 1000000000"),
                             f"[campaign] tool_repetitions must be at most {MAX_TRIALS:,}"),
    "trials beyond the limit": (_with("campaign", "repetitions = 600000"),
                                f"[campaign] has 2,400,000 trials, more than {MAX_TRIALS:,} (about "
                                "3 days on 2 cores): lower repetitions, or split it"),
    "views 1e9": (_with("imagination", "views = 1000000000"),
                  f"[imagination] views must be at most {MAX_VIEWS:,} (each view is rendered"),
    "bins 1e9": (_with("learning", "bins = 1000000000"),
                 f"[learning] bins must be at most {MAX_BINS} (each bin needs training rows"),
    "parent configurations": (_with("learning", "components = 12"),
                              "[learning] bins 2 and components 12 give 16,777,216 parent "
                              "configurations (bins ** (2 components)), more than 160,000"),
    "seed beyond 64 bits": (_with("experiment", "seed = 9223372036854775808"),
                            "[experiment] seed must be at most 9,223,372,036,854,775,807 (a 64-bit"),
    "learning seed negative": (_with("learning", "seed = -1"),
                               "[learning] seed must be at least 0, got -1"),
    "family seed beyond": (_with("tool_family", "seed = 99999999999999999999"),
                           "[tool_family] seed must be at most"),
    # integers written as floats or booleans
    "repetitions 2.0": (_with("campaign", "repetitions = 2.0"),
                        "[campaign] repetitions must be an integer, got 2.0"),
    "repetitions true": (_with("campaign", "repetitions = true"),
                         "[campaign] repetitions must be an integer, got true (a boolean)"),
    "views true": (_with("imagination", "views = true"),
                   "[imagination] views must be an integer, got true (a boolean)"),
    "views 3.0": (_with("imagination", "views = 3.0"),
                  "[imagination] views must be an integer, got 3.0"),
    "seed false": (_with("experiment", "seed = false"),
                   "[experiment] seed must be an integer, got false (a boolean)"),
    "bins 2.0": (_with("learning", "bins = 2.0"), "[learning] bins must be an integer, got 2.0"),
    "count true": (_with("tool_family", "count = true"),
                   "[tool_family] count must be an integer, got true (a boolean)"),
    "size an integer": (_with("imagination", "size = 320"),
                        "[imagination] size must be a string WIDTHxHEIGHT such as \"320x240\", got 320"),
    "offset_sd true": (_with("noise", "offset_sd = true"),
                       "[noise] offset_sd must be a number in [0, 1), got true (a boolean)"),
    "yaw 1": (_with("noise", "yaw = 1"), "[noise] yaw must be true or false, got 1"),
    # ranges beyond the physical
    "region off the table": (_with("noise", "hand_region = [-2.0, -0.3, -0.26, -0.14]"),
                             "[noise] hand_region: x must lie on the table, within [-1.25, -0.05] m "
                             "of the root frame, got [-2, -0.3]"),
    "mass factor 1e6": (_with("noise", "mass_range = [0.8, 1e6]"),
                        "[noise] mass_range: scale factors must lie within [0.01, 10], got [0.8, 1000000.0]"),
    "friction factor 0": (_with("noise", "friction_range = [0, 1.2]"),
                          "[noise] friction_range: scale factors must lie within [0.01, 10]"),
    "effect_edges of 1 km": (_with("learning", "effect_edges = [-1000, -0.025, 0.025, 0.06]"),
                             "[learning] effect_edges must lie within (-1, 1) m"),
    # a physics step that is not a whole number of steps in the control period, or unmeasured
    "timestep 3 ms": (_with("physics", "timestep = 0.003"),
                      "[physics] timestep must be one of 0.001, 0.002, 0.004 s"),
    "timestep 10 ms": (_with("physics", "timestep = 0.01"),
                       "[physics] timestep must be one of 0.001, 0.002, 0.004 s"),
    "timestep as text": (_with("physics", 'timestep = "2ms"'),
                         "[physics] timestep must be one of 0.001, 0.002, 0.004 s (a whole number "
                         "of steps in the 40 ms control period, each measured), got '2ms'"),
    "physics key typo": (_with("physics", "time_step = 0.004"), "[physics]"),
    "sleep as text": (_with("physics", 'sleep = "no"'),
                      "[physics] sleep must be true or false, got 'no'"),
    "sleep as a number": (_with("physics", "sleep = 0"), "[physics] sleep must be true or false, got 0"),
    "rest step 3 ms": (_with("physics", "rest_timestep = 0.003"),
                       "[physics] rest_timestep must be one of 0.001, 0.002, 0.004, 0.008 s, got 0.003"),
    "rest step without sleep": (_with("physics", "sleep = false\nrest_timestep = 0.008"),
                                "[physics] rest_timestep is the step while the object sleeps"),
}


@pytest.mark.parametrize("name", list(BAD_CONFIGS))
def test_a_bad_value_is_one_line_and_nothing_is_written(name, tmp_path, capsys):
    text, message = BAD_CONFIGS[name]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    run = tmp_path / "RUN"
    assert main(["collect", "--config", str(config), "--out", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("icub-aff-sim collect: error: ")
    assert message in err, err
    assert not run.exists()  # no manifest.json, no config.toml, no .lock


@pytest.mark.parametrize("name", ["top-level noise = 5", "hand_region nan", "bins 1e9",
                                  "repetitions 1e9"])
def test_reproduce_refuses_them_before_its_run_exists(name, tmp_path, capsys):
    text, message = BAD_CONFIGS[name]
    config = tmp_path / "bad.toml"
    config.write_text(text)
    assert main(["reproduce", "--config", str(config), "--out", str(tmp_path / "RUN"),
                 "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "RUN").exists()


def test_the_limits_admit_what_they_name():
    at_limit = parse_config(_with("campaign", "repetitions = 250000"))  # 4 cells: 1,000,000
    assert campaign_size(at_limit.campaign, at_limit.tool_family) == MAX_TRIALS
    assert parse_config(_with("imagination", f"views = {MAX_VIEWS}")).views == MAX_VIEWS
    assert parse_config(_with("learning", f"bins = {MAX_BINS}")).learning.bins == MAX_BINS
    assert parse_config(_with("learning", "components = 8")).learning.components == 8  # 2^16
    with pytest.raises(ConfigError, match="bins 3 and components 6 give 531,441"):
        parse_config(_with("learning", "bins = 3\ncomponents = 6"))
    with pytest.raises(ConfigError, match=re.escape("has 1,000,004 trials")):
        parse_config(_with("campaign", "repetitions = 250001"))


def test_campaign_size_counts_what_trial_specs_lists():
    from icub_aff_sim.pipeline.campaign import trial_specs

    text = (campaign_toml("count", 1, ["straight", "rake", "hook"], ["pear", "ylego"], ["draw"], 3,
                          "[tool_family]\ncount = 2\n")
            .replace("repetitions = 3", "repetitions = 3\ntool_repetitions = 2"))
    config = parse_config(text)
    # straight: 3 reps; rake, hook and the 2 generated tools: 2 reps; x 2 objects x 1 action
    assert campaign_size(config.campaign, config.tool_family) == len(trial_specs(config)) == 22


def test_the_table_limits_are_the_scenes_table():
    from icub_aff_sim.sim.scene import TABLE_X, TABLE_Y

    assert TABLE_LIMITS == {"x": TABLE_X, "y": TABLE_Y}


def test_the_shipped_experiments_are_within_the_limits():
    for name in ("smoke", "paper", "soak", "tools"):
        config = load_config(f"experiments/{name}.toml")
        assert campaign_size(config.campaign, config.tool_family) <= MAX_TRIALS


# (argv, the message) with RUN and OUT never created
BAD_OPTIONS = [
    (["imagine", "pear", "--views", "100000", "--out", "OUT"],
     f"--views must be at most {MAX_VIEWS:,} (per shape"),
    (["imagine", "pear", "--views", "1", "--seed", "-1", "--out", "OUT"],
     "--seed must be within 0..9223372036854775807 (64 bits), got -1"),
    (["describe", "m.png", "--smooth", "100001"],
     "--smooth must be 0 (off) or a kernel size in px of at most 81"),
    (["describe", "m.png", "--smooth", "-1"], "--smooth must be 0 (off)"),
    (["collect", "--config", "CONFIG", "--out", "RUN", "--workers", "0"],
     "--workers must be at least 1, got 0"),
    (["collect", "--config", "CONFIG", "--out", "RUN", "--workers", "100000"],
     f"--workers must be at most {MAX_WORKERS} (each worker holds its own MuJoCo scene"),
    (["collect", "--config", "CONFIG", "--out", "RUN", "--limit", "-1"],
     "--limit must be 0 or more, got -1"),
    (["reproduce", "--config", "CONFIG", "--out", "RUN", "--workers", "0"],
     "--workers must be at least 1, got 0"),
    (["regress", "RUN", "--golden", "G.json", "--tolerance", "nan"],
     "--tolerance must be within [0, 1] (a change of a probability), got nan"),
    (["regress", "RUN", "--golden", "G.json", "--tolerance", "inf"], "--tolerance must be within"),
    (["regress", "RUN", "--golden", "G.json", "--update", "--workers", "0"],
     "--workers must be at least 1"),
    (["regress", "RUN", "--golden", "G.json", "--update", "--seed", "-2"],
     "--seed must be at least 0, got -2"),
    (["evaluate", "RUN", "--train-fraction", "nan"],
     "--train-fraction must be a number in [0, 1), got nan"),
    (["evaluate", "RUN", "--train-fraction", "0"], "--train-fraction must be within (0, 1), got 0"),
    (["evaluate", "RUN", "--seed", "-1"], "--seed must be at least 0, got -1"),
    (["evaluate", "RUN", "--seed", "99999999999999999999"], "--seed must be at most"),
    (["predict", "RUN", "--manipulator", "rake", "--object", "pear", "--action", "draw",
      "--seed", "-1"], "--seed must be at least 0"),
    (["select", "RUN", "--action", "draw", "--seed", "-1"], "--seed must be at least 0"),
    (["transfer", "--train", "RUN", "--test", "RUN2", "--seed", "-1"], "--seed must be at least 0"),
    (["view", "--manipulator", "rake", "--seconds", "nan"], "--seconds must be a time > 0 s"),
    (["view", "--manipulator", "rake", "--seconds", "-1"], "--seconds must be a time > 0 s"),
]


@pytest.mark.parametrize(("argv", "message"), BAD_OPTIONS, ids=lambda v: " ".join(v)
                         if isinstance(v, list) else None)
def test_a_bad_option_is_one_line_before_anything_is_written(argv, message, tmp_path, capsys,
                                                             monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "CONFIG").write_text(BASE)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err, err
    assert not (tmp_path / "RUN").exists() and not (tmp_path / "OUT").exists()
    assert not (tmp_path / "G.json").exists()


@pytest.mark.parametrize("flag", ["--hand-noise", "--tool-noise"])
@pytest.mark.parametrize("value", ["nan", "inf", "-0.1"])
def test_noise_options_are_refused_by_the_parser(flag, value, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", str(tmp_path / "RUN"), flag, value])
    assert exc.value.code == 2
    assert f"argument {flag}: noise must be within [0, 1) m, got {value}" in capsys.readouterr().err


def test_the_library_checks_the_same_limits(tmp_path):
    from icub_aff_sim.vision.features import MAX_SMOOTH, load_mask
    from icub_aff_sim.vision.view_plan import check_views

    assert check_views(MAX_VIEWS) == MAX_VIEWS
    with pytest.raises(ConfigError, match=f"--views must be at most {MAX_VIEWS:,}"):
        check_views(MAX_VIEWS + 1)
    with pytest.raises(FeatureError, match=f"smooth must be within 0..{MAX_SMOOTH} px, got 100001"):
        load_mask(tmp_path / "m.png", smooth=100001)


@pytest.mark.parametrize(("value", "said"), [("0", "'0'"), ("nan", "'nan'"), ("x", "'x'"),
                                             ("100000", "'100000'")])
def test_environment_numbers_are_checked(value, said, monkeypatch):
    from icub_aff_sim.config import env_number

    monkeypatch.setenv("ICUB_AFF_SIM_FLUSH_EVERY", value)
    with pytest.raises(ConfigError, match=re.escape(
            f"ICUB_AFF_SIM_FLUSH_EVERY must be an integer in (0, 10000], got {said}")):
        env_number("ICUB_AFF_SIM_FLUSH_EVERY", 24, int, 10_000)
    monkeypatch.setenv("ICUB_AFF_SIM_FLUSH_EVERY", "12")
    assert env_number("ICUB_AFF_SIM_FLUSH_EVERY", 24, int, 10_000) == 12


def test_collect_checks_the_flush_count_before_the_run_exists(tmp_path, capsys, monkeypatch):
    (tmp_path / "c.toml").write_text(BASE)
    monkeypatch.setenv("ICUB_AFF_SIM_FLUSH_EVERY", "-5")
    argv = ["collect", "--config", str(tmp_path / "c.toml"), "--out", str(tmp_path / "RUN")]
    assert main(argv) == 2
    assert ("ICUB_AFF_SIM_FLUSH_EVERY must be an integer in (0, 10000], got '-5'"
            in capsys.readouterr().err)
    assert not (tmp_path / "RUN").exists()  # not even a .lock


def test_a_config_is_a_file_or_a_built_in_experiment_by_name(tmp_path, monkeypatch):
    """`--config paper` and the docs' `--config experiments/paper.toml` work in any folder:
    a path that is no file names the package's own config; a file of that name wins."""
    from icub_aff_sim.config import builtin_experiments, config_path, load_config

    assert {"paper", "smoke", "tools", "tools2016"} <= set(builtin_experiments())
    monkeypatch.chdir(tmp_path)
    by_name, by_path = load_config("smoke"), load_config("experiments/smoke.toml")
    assert by_name == by_path and campaign_size(by_name.campaign, None) == 8
    assert config_path("smoke.toml").name == "smoke.toml"
    (tmp_path / "smoke.toml").write_text(campaign_toml("mine", 1, ["rake"], ["ylego"], ["draw"]))
    assert config_path("smoke.toml") == Path("smoke.toml")
    assert campaign_size(load_config("smoke.toml").campaign, None) == 1
    for wrong in ("papr", "runs/paper.toml", "papr.toml"):
        with pytest.raises(ConfigError, match="neither a file nor a built-in experiment "
                                              r"\(paper, smoke"):
            load_config(wrong)
