"""The iCub MJCF: generated from icub-models, faithful limits, postures, no self-collision."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from icub_aff_sim.models import assets
from icub_aff_sim.models import robot as build_model
from icub_aff_sim.models.postures import (
    ARM_JOINTS,
    FINGER_JOINTS,
    NECK_JOINTS,
    POSTURES,
    TORSO_JOINTS,
)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(assets.icub_mjcf_dir() / "icub_left_arm.xml"))
    spec.meshdir = str(assets.icub_mesh_dir())
    return spec.compile()


def test_committed_assets_match_the_generator():
    assert build_model.main(["--check"]) == 0


def test_joints_and_actuators(model):
    names = {model.joint(i).name for i in range(model.njnt)}
    assert names == set(TORSO_JOINTS + NECK_JOINTS + ARM_JOINTS + FINGER_JOINTS)
    assert model.nu == 3 + 3 + 7 + 11
    for i in range(model.nu):
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_gainprm[i, 0] > 0  # position servo


@pytest.mark.parametrize(
    "joint, lo, hi",
    [
        ("torso_pitch", -20, 70), ("torso_roll", -30, 30), ("torso_yaw", -50, 50),
        ("l_shoulder_pitch", -95.5, 10), ("l_shoulder_roll", 0, 160.8),
        ("l_shoulder_yaw", -37, 80), ("l_elbow", 15, 106), ("l_wrist_prosup", -60, 60),
        ("l_wrist_pitch", -80, 25), ("l_wrist_yaw", -20, 25),
    ],
)
def test_joint_limits_are_icub_v2_5(model, joint, lo, hi):
    rng = np.degrees(model.jnt_range[model.joint(joint).id])
    assert rng == pytest.approx([lo, hi], abs=0.6)


def test_keyframes_hold_without_self_collision(model):
    data = mujoco.MjData(model)
    for key in ("home", "straight", "arched", "bent", "grasp"):
        mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
        mujoco.mj_forward(model, data)
        assert data.ncon == 0, f"{key}: robot geoms collide with each other"
        q0 = data.qpos.copy()
        for _ in range(250):
            mujoco.mj_step(model, data)
        assert not any(w.number for w in data.warning)
        assert np.max(np.abs(data.qpos - q0)) < math.radians(2.0), key


def test_postures_map_flexion_onto_the_mk3_fingers():
    straight, arched, bent = (POSTURES[n].finger_targets_deg() for n in ("straight", "arched", "bent"))
    for finger in ("index", "medium"):
        prox, dist = f"l_hand_{finger}_proximal_joint", f"l_hand_{finger}_distal_joint"
        assert straight[prox] <= 10 and straight[dist] <= 10
        assert arched[prox] > 70 and arched[dist] > 35  # proximal and distal flexed
        assert bent[prox] > 70  # proximal flexed
    assert bent["l_hand_index_distal_joint"] == pytest.approx(10)  # distal straight: an L
    assert arched["l_hand_pinky_proximal_joint"] == pytest.approx(82, abs=0.5)


def test_hand_frame_is_fingers_forward_palm_out(model):
    """The palm site's x runs toward the fingertips; fingers curl toward its -z (the palm)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("straight").id)
    mujoco.mj_forward(model, data)
    palm = data.site("palm")
    tips = data.body("l_hand_medium_fingertip_link").xpos
    towards_tips = (tips - palm.xpos) / np.linalg.norm(tips - palm.xpos)
    assert towards_tips @ palm.xmat.reshape(3, 3)[:, 0] > 0.9
    out_of_palm = -(tips - palm.xpos) @ palm.xmat.reshape(3, 3)[:, 2]
    mujoco.mj_resetDataKeyframe(model, data, model.key("bent").id)
    mujoco.mj_forward(model, data)
    tips = data.body("l_hand_medium_fingertip_link").xpos
    # bent fingers curl to the palm side, by more than 1.5 cm at the distal joint
    assert -(tips - palm.xpos) @ palm.xmat.reshape(3, 3)[:, 2] - out_of_palm > 0.015


def test_the_assets_folder_is_the_package_s_unless_the_environment_names_one(tmp_path, monkeypatch):
    import shutil

    from icub_aff_sim.core.errors import AssetError

    monkeypatch.delenv("ICUB_AFF_SIM_ASSETS", raising=False)
    package = Path(assets.__file__).resolve().parents[1]
    assert assets.assets_dir() == package / "assets"
    assert (assets.assets_dir() / "icub_mjcf" / "icub_left_arm.xml").resolve() == (
        package.parents[1] / "assets" / "icub_mjcf" / "icub_left_arm.xml")  # the checkout's link
    shutil.copytree(package / "assets", tmp_path / "mine")
    monkeypatch.setenv("ICUB_AFF_SIM_ASSETS", str(tmp_path / "mine"))
    assert assets.assets_dir() == tmp_path / "mine"
    monkeypatch.setenv("ICUB_AFF_SIM_ASSETS", str(tmp_path / "none"))
    with pytest.raises(AssetError, match="ICUB_AFF_SIM_ASSETS"):
        assets.assets_dir()
