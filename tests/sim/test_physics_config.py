"""The [physics] section: the step a config chooses is the step its trials integrate with,
in the driver and in a spawned worker, and the default keeps every existing run's digest."""

import math

from configs import campaign_toml
from icub_aff_sim.config import PHYSICS_TIMESTEPS, PhysicsConfig, config_from_table, parse_config
from icub_aff_sim.pipeline.campaign import run_campaign, trial_specs
from icub_aff_sim.sim.control import CONTROL_DT
from icub_aff_sim.sim.scene import build_scene
from icub_aff_sim.sim.trial import TrialRunner
from icub_aff_sim.storage.tables import read_trials

TWO = campaign_toml("steps", 5, ["straight"], ["ylego"], ["tapFromLeft", "push"])


def test_the_default_step_hashes_as_a_config_without_physics():
    plain = parse_config(TWO)
    said = parse_config(TWO + "[physics]\ntimestep = 0.002\n")
    fast = parse_config(TWO + "[physics]\ntimestep = 0.004\n")
    assert plain.physics == said.physics == PhysicsConfig(0.002)
    assert plain.digest() == said.digest() != fast.digest()
    assert "physics" not in plain.as_dict() and fast.as_dict()["physics"] == {"timestep": 0.004}
    assert config_from_table(fast.as_dict()).physics == fast.physics


def test_every_allowed_step_is_whole_steps_of_the_control_period():
    for step in PHYSICS_TIMESTEPS:
        assert math.isclose(round(CONTROL_DT / step) * step, CONTROL_DT, rel_tol=1e-12)


def test_a_scene_integrates_with_the_step_it_is_given():
    # the robot's own file says 2 ms too, and PyMJCF lets an attached file's option win:
    # the scene's step must be the one asked for
    assert build_scene("straight", "pear").model.opt.timestep == 0.002
    assert build_scene("straight", "pear", timestep=0.004).model.opt.timestep == 0.004


def test_a_campaign_runs_its_configs_step_in_every_worker(tmp_path):
    config = parse_config(TWO + "[physics]\ntimestep = 0.004\n")
    run_campaign(config, tmp_path, workers=2, progress=False)  # one batch in a spawned worker
    rows = {r["trial_id"]: r for r in read_trials(tmp_path).to_pylist()}
    fast, default = TrialRunner(config.noise, physics=config.physics), TrialRunner(config.noise)
    for spec in trial_specs(config):
        row, again = rows[spec.trial_id], fast.run(spec).row()
        assert row["status"] == again["status"] == "ok"
        assert (row["final_x"], row["final_y"]) == (again["final_x"], again["final_y"])
        two_ms = default.run(spec).row()
        assert (row["final_x"], row["final_y"]) != (two_ms["final_x"], two_ms["final_y"])
        # the same physical motion: at both steps the tap moves the block to the right and
        # the push away from the robot, by more than a moving cell's 2.5 cm
        axis, sign = ("dy", 1) if spec.action == "tapFromLeft" else ("dx", -1)
        assert sign * row[axis] > 0.025 and sign * two_ms[axis] > 0.025
