"""The [physics] section: the step a config chooses is the step its trials integrate with,
in the driver and in a spawned worker, and the default keeps every existing run's digest."""

import math

import mujoco
import pytest

from configs import campaign_toml
from icub_aff_sim.config import (
    PHYSICS_TIMESTEPS,
    REST_TIMESTEPS,
    PhysicsConfig,
    config_from_table,
    parse_config,
)
from icub_aff_sim.core.errors import ConfigError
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
    awake = parse_config(TWO + "[physics]\nsleep = false\n")
    assert plain.physics == said.physics == PhysicsConfig(0.002, sleep=True)
    assert plain.digest() == said.digest() != fast.digest()
    assert len({plain.digest(), fast.digest(), awake.digest()}) == 3
    assert "physics" not in plain.as_dict() and fast.as_dict()["physics"] == {"timestep": 0.004}
    assert awake.as_dict()["physics"] == {"sleep": False, "rest_timestep": 0.002}
    for config in (fast, awake):
        assert config_from_table(config.as_dict()).physics == config.physics


def test_every_allowed_step_is_whole_steps_of_the_control_period():
    for step in PHYSICS_TIMESTEPS + REST_TIMESTEPS:
        assert math.isclose(round(CONTROL_DT / step) * step, CONTROL_DT, rel_tol=1e-12)


def test_the_rest_step_is_whole_steps_and_needs_sleep():
    def physics(text: str) -> PhysicsConfig:
        return parse_config(TWO + "[physics]\n" + text).physics

    assert physics("") == PhysicsConfig(0.002, True, 0.004)
    assert physics("timestep = 0.004\nrest_timestep = 0.008").rest_timestep == 0.008
    # without sleep nothing rests: one step throughout
    assert physics("sleep = false").rest_timestep == 0.002
    assert physics("timestep = 0.004\nsleep = false").rest_timestep == 0.004
    for text, said in (("rest_timestep = 0.003", "rest_timestep must be one of"),
                       ("timestep = 0.004\nrest_timestep = 0.002", "whole number of timesteps"),
                       ("sleep = false\nrest_timestep = 0.004", "needs sleep = true")):
        with pytest.raises(ConfigError, match=said):
            physics(text)


def _steps_of(runner: TrialRunner, spec) -> tuple[int, dict]:
    scene, _, _ = runner.scene(spec.manipulator, spec.object)
    timer = scene.data.timer[mujoco.mjtTimer.mjTIMER_STEP]
    row = runner.run(spec).row()
    return timer.number, row


def test_the_arm_takes_the_rest_step_while_the_object_sleeps():
    spec = trial_specs(parse_config(TWO))[0]  # the tap from the left
    steps = {}
    rows = {}
    for rest in (0.002, 0.004):
        runner = TrialRunner(physics=PhysicsConfig(rest_timestep=rest))
        steps[rest], rows[rest] = _steps_of(runner, spec)
        # the scene is left at its own step for whatever comes next
        assert runner.scene(spec.manipulator, spec.object)[0].model.opt.timestep == 0.002
    # the same simulated time (the tap's 4.9 s) in fewer steps: the object sleeps for most
    # of the approach and the pause, about 2.3 s of it
    assert rows[0.002]["sim_time"] == pytest.approx(rows[0.004]["sim_time"], abs=0.05)
    assert steps[0.004] < steps[0.002] - 400
    # the same tap: the block 5-10 cm to the right both times, within a centimetre
    assert 0.05 < rows[0.004]["dy"] < 0.10
    assert abs(rows[0.004]["dy"] - rows[0.002]["dy"]) < 0.01
    assert abs(rows[0.004]["dx"] - rows[0.002]["dx"]) < 0.01


def test_a_scene_integrates_with_the_step_it_is_given():
    # the robot's own file says 2 ms too, and PyMJCF lets an attached file's option win:
    # the scene's step must be the one asked for
    assert build_scene("straight", "pear").model.opt.timestep == 0.002
    assert build_scene("straight", "pear", timestep=0.004).model.opt.timestep == 0.004


def test_a_resting_object_sleeps_until_the_hand_touches_it():
    runner, awake = TrialRunner(), TrialRunner(physics=PhysicsConfig(sleep=False))
    spec = trial_specs(parse_config(TWO))[0]  # the tap from the left
    seen: dict[str, list[bool]] = {}
    row = runner.run(spec, observer=lambda phase, scene: seen.setdefault(phase, []).append(
        scene.object_asleep())).row()
    # just placed it settles awake; at rest it sleeps while the arm comes and waits beside
    # it; the tap wakes it, and once it stops it sleeps again
    assert not seen["settle"][0] and all(seen["approach"]) and all(seen["pause"])
    assert not all(seen["roll"]) and seen["return"][-1]
    never = []
    other = awake.run(spec, observer=lambda phase, scene: never.append(scene.object_asleep()))
    assert not any(never)
    # the same tap either way: the block goes 5-10 cm to the robot's right both times,
    # within a centimetre of each other (asleep, a resting object only stops creeping)
    for r in (row, other.row()):
        assert r["status"] == "ok" and 0.05 < r["dy"] < 0.10
    assert abs(row["dx"] - other.row()["dx"]) < 0.01 and abs(row["dy"] - other.row()["dy"]) < 0.01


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


def test_every_contact_with_the_object_is_stepped_at_the_short_step(monkeypatch):
    """A long step that wakes the object (a touch) is undone and taken again in short steps:
    of the steps a trial keeps, none that ends with the hand on the object is long."""
    spec = trial_specs(parse_config(TWO))[1]  # the push: the fingers land on the block
    runner = TrialRunner()
    scene, _, nominal = runner.scene(spec.manipulator, spec.object)
    m, d = scene.model, scene.data
    hand, block = nominal["toucher_geoms"], nominal["object_geoms"]
    kept: list[tuple[float, bool]] = []
    undone = [0]
    step, put = mujoco.mj_step, mujoco.mj_setState

    def recording_step(model, data):
        step(model, data)
        pairs = data.contact.geom[: data.ncon]
        touching = any((a in hand and b in block) or (a in block and b in hand) for a, b in pairs)
        kept.append((model.opt.timestep, touching))

    def recording_put(model, data, state, spec):
        put(model, data, state, spec)
        kept.pop()  # the long step it undoes
        undone[0] += 1

    monkeypatch.setattr(mujoco, "mj_step", recording_step)
    monkeypatch.setattr(mujoco, "mj_setState", recording_put)
    row = runner.run(spec).row()
    assert row["status"] == "ok" and row["dx"] < -0.025  # pushed away, a moving cell
    touches = [dt for dt, touching in kept if touching]
    assert touches and all(dt == m.opt.timestep == 0.002 for dt in touches)
    assert undone[0] >= 1 and any(dt == 0.004 for dt, _ in kept)
    assert d.time == pytest.approx(sum(dt for dt, _ in kept))
