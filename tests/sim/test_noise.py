"""The robot's own noise: each source changes what it should and nothing else."""

import dataclasses
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from icub_aff_sim.analysis.fidelity import CellEffect, FidelityRow, spread_ratios, spread_summary
from icub_aff_sim.config import NoiseConfig, parse_config
from icub_aff_sim.core import numerics
from icub_aff_sim.core.errors import ConfigError
from icub_aff_sim.sim.noise import (
    NOISY_FINGER_JOINTS,
    Grasp,
    draw_noise,
    grasp_rotation,
    place_tool,
    tool_pose,
    trial_plan,
)
from icub_aff_sim.sim.scene import build_scene
from icub_aff_sim.sim.spec import TrialSpec
from icub_aff_sim.sim.trial import TrialRunner

DATA = Path(__file__).parents[1] / "data"
#: the paper's noise without the robot's own: every robot-noise source at zero
QUIET = NoiseConfig().without_robot_noise()
ONE_AT_A_TIME = {
    "vision_sd": (0.02, 0.03),
    "vision_lateral_sd": (0.01, 0.005),
    "tracking_sd": (0.01, 0.015),
    "speed_sd": (0.2, 0.3),
    "finger_sd": 8.0,
    "grasp_slide_sd": 0.02,
    "grasp_yaw_sd": 10.0,
    "grasp_tilt_sd": 3.0,
    "grasp_roll_sd": 10.0,
    "grasp_slide_mean": 0.04,
    "tool_roll_extra": 0.06,
}
#: which fields of TrialNoise each source may change, for hands and for tools
CHANGES = {
    "vision_sd": ({"vision_error"}, {"vision_error"}),
    "vision_lateral_sd": ({"vision_error"}, {"vision_error"}),
    "tracking_sd": ({"approach_error", "roll_error"}, {"approach_error", "roll_error"}),
    "speed_sd": ({"speed_scale"}, {"speed_scale"}),
    "finger_sd": ({"finger_offsets_deg"}, set()),
    "grasp_slide_sd": (set(), {"grasp"}),
    "grasp_yaw_sd": (set(), {"grasp"}),
    "grasp_tilt_sd": (set(), {"grasp"}),
    "grasp_roll_sd": (set(), {"grasp"}),
    "grasp_slide_mean": (set(), {"grasp"}),
    "tool_roll_extra": (set(), {"roll_extra"}),
}


def spec(man, obj, action, seed=11, rep=0):
    return TrialSpec(f"{man}-{obj}-{action}-{rep:03d}", man, obj, action, rep, seed)


def changed(a, b) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


@pytest.mark.parametrize("source", list(ONE_AT_A_TIME))
@pytest.mark.parametrize("man", ["bent", "rake"])
def test_each_source_alone_draws_only_its_own_values(source, man):
    s = spec(man, "pear", "push", seed=3)
    quiet = draw_noise(s, QUIET)
    noisy = draw_noise(s, dataclasses.replace(QUIET, **{source: ONE_AT_A_TIME[source]}))
    assert changed(quiet, noisy) == CHANGES[source][int(man == "rake")]
    assert draw_noise(s, QUIET) == quiet  # a pure function of the seed and the config


def test_draws_scale_with_their_magnitude_and_kind():
    s_hand, s_tool = spec("straight", "ylego", "push", seed=4), spec("hook", "ylego", "push", seed=4)
    sds = np.array([[draw_noise(dataclasses.replace(s_hand, seed=i), dataclasses.replace(QUIET, vision_sd=(0.01, 0.04), vision_lateral_sd=(0.01, 0.04)))
                     .vision_error for i in range(400)],
                    [draw_noise(dataclasses.replace(s_tool, seed=i), dataclasses.replace(QUIET, vision_sd=(0.01, 0.04), vision_lateral_sd=(0.01, 0.04)))
                     .vision_error for i in range(400)]]).std(axis=1)
    assert sds[0] == pytest.approx([0.01, 0.01], rel=0.15)
    assert sds[1] == pytest.approx([0.04, 0.04], rel=0.15)


def test_vision_error_moves_the_plan_not_the_object():
    s = spec("straight", "ylego", "tapFromLeft", seed=5)
    quiet = draw_noise(s, QUIET)
    seen = draw_noise(s, dataclasses.replace(QUIET, vision_sd=(0.02, 0.0), vision_lateral_sd=(0.01, 0.0)))
    assert (seen.x, seen.y) == (quiet.x, quiet.y)  # the object's true position
    shift = np.array(trial_plan(s, seen).final_approach) - np.array(trial_plan(s, quiet).final_approach)
    assert shift == pytest.approx([*seen.vision_error, 0.0], abs=1e-12)
    assert np.linalg.norm(shift) > 0.005
    runner = TrialRunner()
    a, b = runner.execute(s, quiet), runner.execute(s, seen)
    assert a.status == b.status == "ok"
    assert a.init == b.init  # the object starts where it was put, bit for bit
    assert a.effect != b.effect


def test_tracking_error_moves_the_waypoints_after_the_safety_check():
    s = spec("arched", "pear", "push", seed=6)
    quiet = draw_noise(s, QUIET)
    off = draw_noise(s, dataclasses.replace(QUIET, tracking_sd=(0.01, 0.0)))
    p0, p1 = trial_plan(s, quiet), trial_plan(s, off)
    assert p1.final_approach == p0.final_approach  # what the robot commanded and checked
    approach = np.array(p1.segments[1].target) - np.array(p0.segments[1].target)
    roll_end = np.array(p1.segments[-1].target) - np.array(p0.segments[-1].target)
    assert approach == pytest.approx(off.approach_error, abs=1e-12)
    assert roll_end == pytest.approx(np.add(off.approach_error, off.roll_error), abs=1e-12)
    assert approach[2] == roll_end[2] == 0.0  # horizontal: the plans sit on the safety floor


def test_finger_noise_moves_the_fingers_only():
    s = spec("arched", "ylego", "draw", seed=7)
    runner = TrialRunner()
    quiet = draw_noise(s, QUIET)
    bent = draw_noise(s, dataclasses.replace(QUIET, finger_sd=8.0))
    assert [j for j, _ in bent.finger_offsets_deg] == list(NOISY_FINGER_JOINTS)
    assert trial_plan(s, bent) == trial_plan(s, quiet)
    a = runner.execute(s, quiet)
    scene = runner.scene("arched", "ylego")[0]
    fingers_a = scene.data.ctrl[[scene.actuator_id(j) for j in NOISY_FINGER_JOINTS]].copy()
    b = runner.execute(s, bent)
    fingers_b = scene.data.ctrl[[scene.actuator_id(j) for j in NOISY_FINGER_JOINTS]].copy()
    assert a.init == b.init
    assert np.degrees(np.abs(fingers_b - fingers_a)).max() > 1.0


def _tool_and_site(scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World positions of the tool's geoms, and the effector site's pose, at qpos0."""
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    site = d.site(scene.effector_site)
    return d.geom_xpos[scene.tool_geoms].copy(), site.xpos.copy(), site.xmat.copy()


def test_grasp_moves_the_tool_not_the_controllers_belief():
    s = spec("rake", "ylego", "draw", seed=8)
    runner = TrialRunner()
    quiet = draw_noise(s, QUIET)
    loose = draw_noise(s, dataclasses.replace(QUIET, grasp_slide_sd=0.02, grasp_yaw_sd=10.0))
    assert trial_plan(s, loose) == trial_plan(s, quiet)  # the robot plans with the nominal tool
    scene, _, _ = runner.scene("rake", "ylego")
    a = runner.execute(s, quiet)
    geoms_a, site_a, rot_a = _tool_and_site(scene)
    b = runner.execute(s, loose)
    geoms_b, site_b, rot_b = _tool_and_site(scene)
    assert a.init == b.init
    assert np.abs(geoms_b - geoms_a).max() > 0.005
    assert site_b == pytest.approx(site_a, abs=1e-12)
    assert rot_b == pytest.approx(rot_a, abs=1e-12)
    runner.execute(s, quiet)  # the nominal grasp comes back exactly
    geoms_c, site_c, _ = _tool_and_site(scene)
    assert (geoms_c == geoms_a).all() and (site_c == site_a).all()


def test_a_tool_slid_and_turned_in_the_hand_strikes_with_its_end():
    # MuJoCo prunes collisions with boxes kept in each body's frame: a grasp that moved
    # the geoms inside their body left the stick's last centimetres outside its box, and
    # a tap struck with them passed through the brick. The tap must give the same trial
    # as a collision without that pruning, and move the brick.
    s = spec("stick", "ylego", "tapFromRight", seed=5)
    runner = TrialRunner()
    drawn = dataclasses.replace(draw_noise(s, QUIET),
                                grasp=Grasp(slide=0.045, yaw=np.radians(12.0)))
    scene, _, _ = runner.scene("stick", "ylego")
    pruned = runner.execute(s, drawn)
    m = scene.model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    try:
        exhaustive = runner.execute(s, drawn)
    finally:
        m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    assert pruned.status.value == "ok" and pruned.touched
    assert pruned.final == pytest.approx(exhaustive.final, abs=1e-6)
    assert pruned.final[1] - pruned.init[1] < -0.08  # struck from the right: moved 8 cm or more


def test_grasp_rotation_axes():
    # tool frame: z along the shaft (tip at -z), -y up while acting, x horizontal
    tip = np.array([0.0, 0.0, -0.26])
    yawed = grasp_rotation(Grasp(yaw=np.radians(10))) @ tip
    assert yawed[1] == pytest.approx(0.0) and abs(yawed[0]) > 0.04  # swings in the table plane
    tilted = grasp_rotation(Grasp(tilt=np.radians(5))) @ tip
    assert tilted[0] == pytest.approx(0.0) and tilted[1] > 0.02  # +y is down: the tip goes down
    assert grasp_rotation(Grasp(roll=1.0)) @ tip == pytest.approx(tip)


@pytest.mark.parametrize("tool", ["stick", "rake", "hook"])
def test_a_turned_grasp_turns_every_part_of_the_tool(tool):
    # MuJoCo gives a geom compiled in its body's orientation the body's own and ignores
    # its geom_quat; a grasp's yaw must still turn each part, and the hook's tip must stay
    # on the end of its shaft
    scene = build_scene(tool, "pear")
    m, d = scene.model, scene.data
    pose = tool_pose(scene)

    def world() -> tuple[np.ndarray, np.ndarray]:
        mujoco.mj_forward(m, d)
        return d.geom_xpos[pose["geoms"]].copy(), d.geom_xmat[pose["geoms"]].reshape(-1, 3, 3).copy()

    pos0, rot0 = world()
    yaw = np.radians(10)
    place_tool(m, pose, Grasp(yaw=yaw))
    pos1, rot1 = world()
    for k in range(len(pose["geoms"])):
        turn = rot1[k] @ rot0[k].T  # each part's rotation in the world
        angle = np.arccos(np.clip((np.trace(turn) - 1) / 2, -1, 1))
        assert angle == pytest.approx(yaw, abs=1e-9)
    # the parts keep their distances: the tool turns as one rigid body
    gap0 = np.linalg.norm(pos0[:, None] - pos0[None], axis=-1)
    gap1 = np.linalg.norm(pos1[:, None] - pos1[None], axis=-1)
    assert gap1 == pytest.approx(gap0, abs=1e-9)
    place_tool(m, pose, Grasp())  # the nominal grasp comes back exactly
    pos2, rot2 = world()
    assert (pos2 == pos0).all() and (rot2 == rot0).all()


#: Beyond the pinned numerics (not x86-64, or kernels the process was started with) a
#: stored trial is matched within this [m]: the largest difference the CPU's own kernels
#: made to a paper trial here (glibc's FMA libm: 16.9 cm on 48 trials; OpenBLAS's
#: kernels alone: 3.1 cm), since contacts amplify last-bit differences.
UNPINNED_EFFECT_TOLERANCE = 0.17


def test_zero_new_noise_gives_the_noise_free_trials_bit_for_bit():
    golden = json.loads((DATA / "trials_before_noise.json").read_text())["rows"]
    runner = TrialRunner(QUIET)
    pinned = numerics.status().tested  # pinned, with the MuJoCo the rows were made with
    for row in golden:
        s = TrialSpec(row["trial_id"], row["manipulator"], row["object"], row["action"],
                      row["repetition"], row["seed"])
        got = runner.run(s).row()
        if pinned:
            assert got == row
            continue
        assert {k: got[k] for k in ("trial_id", "status", "init_x", "init_y")} == {
            k: row[k] for k in ("trial_id", "status", "init_x", "init_y")}
        assert abs(got["dx"] - row["dx"]) < UNPINNED_EFFECT_TOLERANCE
        assert abs(got["dy"] - row["dy"]) < UNPINNED_EFFECT_TOLERANCE
        assert runner.run(s).row() == got  # and the same machine twice: bit for bit


def test_noise_keys_are_validated():
    base = "[campaign]\nmanipulators=['rake']\nobjects=['pear']\nactions=['draw']\nrepetitions=1\n[noise]\n"
    cfg = parse_config(base + "vision_sd = [0.01, 0.03]\ngrasp_yaw_sd = 7\n")
    assert cfg.noise.vision_sd == (0.01, 0.03) and cfg.noise.grasp_yaw_sd == 7.0
    with pytest.raises(ConfigError, match=r"vision_sd must be \[hand, tool\]"):
        parse_config(base + "vision_sd = 0.01\n")
    with pytest.raises(ConfigError, match=r"tracking_sd must be \[hand, tool\]"):
        parse_config(base + "tracking_sd = [0.01, -0.1]\n")
    with pytest.raises(ConfigError, match=r"grasp_tilt_sd must be a number of degrees"):
        parse_config(base + "grasp_tilt_sd = 90\n")
    assert parse_config(base).noise != parse_config(base + "finger_sd = 3\n").noise


def test_spread_ratio_is_population_sd_over_the_real_one():
    real = CellEffect(0.0, 0.02, 0.0, 0.04)
    sim = CellEffect(0.0, 0.03, 0.0, 0.02, n=10)  # sample sds
    ratio = spread_ratios(FidelityRow(("straight", "pear", "push"), sim, real, True))
    k = np.sqrt(9 / 10)
    assert ratio == pytest.approx((1.5 * k, 0.5 * k))
    rows = [FidelityRow(("straight", "pear", "push"), sim, real, True),
            FidelityRow(("rake", "pear", "push"), CellEffect(0, 0.02, 0, 0.04, n=10), real, True),
            FidelityRow(("rake", "pear", "draw"), None, real, None)]
    hands, tools = spread_summary(rows)
    assert (hands.kind, hands.cells, hands.median) == ("hands", 1, pytest.approx(k))
    assert (tools.kind, tools.cells, tools.median) == ("tools", 1, pytest.approx(k))


def test_a_compliant_grasp_adds_springs_at_the_grasp_and_changes_no_draw():
    s = spec("stick", "pear", "tapFromLeft", seed=9)
    soft = dataclasses.replace(QUIET, grasp_compliance=0.5)
    assert draw_noise(s, soft) == draw_noise(s, QUIET)
    scene = TrialRunner(soft).scene("stick", "pear")[0]
    m = scene.model
    names = {m.joint(j).name for j in range(m.njnt)}
    assert {"icub/stick/grasp_yaw/", "icub/stick/grasp_tilt/"} <= names
    assert m.jnt_stiffness[m.joint("icub/stick/grasp_yaw/").id] == pytest.approx(2.0)
    rigid = TrialRunner(QUIET).scene("stick", "pear")[0]
    assert rigid.model.njnt == m.njnt - 2
    assert TrialRunner(soft).scene("bent", "pear")[0].model.njnt == rigid.model.njnt


def test_where_the_tool_acts_slide_mean_and_roll_extra():
    """grasp_slide_mean shifts every tool trial's slide by itself; tool_roll_extra carries
    a tool's tap and push roll further along its way at its speed, not the draw's, not a
    hand's."""
    base = dataclasses.replace(QUIET, grasp_slide_sd=0.02)
    moved = dataclasses.replace(base, grasp_slide_mean=0.04)
    s = spec("stick", "pear", "push", seed=5)
    assert draw_noise(s, moved).grasp.slide == pytest.approx(draw_noise(s, base).grasp.slide + 0.04)
    assert draw_noise(spec("bent", "pear", "push"), moved).grasp == Grasp()
    extra = dataclasses.replace(QUIET, tool_roll_extra=0.06)
    for man, action, axis, sign in [("stick", "tapFromRight", 1, -1), ("hook", "tapFromLeft", 1, 1),
                                    ("rake", "push", 0, -1)]:
        t = spec(man, "ylego", action, seed=3)
        a, b = trial_plan(t, draw_noise(t, QUIET)), trial_plan(t, draw_noise(t, extra))
        ra, rb = np.array(a.segments[-1].target), np.array(b.segments[-1].target)
        step = rb - ra
        assert step[axis] == pytest.approx(sign * 0.06, abs=1e-9)
        assert abs(np.delete(step, axis)).max() < 1e-9
        assert a.segments[:-1] == b.segments[:-1]  # the approach is the same
        # at the roll's own speed: the 12 cm roll and its 6 cm carry-through take 1.5 times as long
        assert b.segments[-1].duration == pytest.approx(1.5 * a.segments[-1].duration, rel=1e-12)
    for man, action in [("rake", "draw"), ("bent", "tapFromRight")]:
        t = spec(man, "ylego", action, seed=3)
        assert trial_plan(t, draw_noise(t, QUIET)) == trial_plan(t, draw_noise(t, extra))
