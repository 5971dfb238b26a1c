"""Every manipulator x object scene is stable under noisy commands, objects stay put."""

import mujoco
import numpy as np
import pytest

from icub_aff_sim.core.errors import UnknownNameError
from icub_aff_sim.core.names import MANIPULATORS, OBJECTS
from icub_aff_sim.sim.scene import TABLE_X, TABLE_Y, TABLE_Z, build_scene


@pytest.mark.parametrize("obj", list(OBJECTS))
@pytest.mark.parametrize("man", list(MANIPULATORS))
def test_scene_steps_one_second_with_noisy_commands(man, obj):
    scene = build_scene(man, obj, object_xy=(-0.40, -0.20))
    m, d = scene.model, scene.data
    rng = np.random.default_rng(0)
    ctrl0 = d.ctrl.copy()
    for step in range(500):
        if step % 10 == 0:
            d.ctrl[:] = ctrl0 + rng.normal(0, 0.03, m.nu)
        mujoco.mj_step(m, d)
    assert not any(w.number for w in d.warning), [(i, w.number) for i, w in enumerate(d.warning)]
    assert np.all(np.isfinite(d.qpos))
    x, y, z = scene.object_position()
    assert TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]
    assert abs(z - TABLE_Z) < 0.01
    # nothing touched it: it stays where it was put (within 2 mm)
    assert np.hypot(x + 0.40, y + 0.20) < 0.002


def test_place_object_uses_the_root_frame():
    scene = build_scene("straight", "ylego")
    scene.place_object(-0.30, -0.10, yaw=0.5)
    assert scene.object_position() == pytest.approx([-0.30, -0.10, TABLE_Z])
    # root frame: x backward, so the object is in front of the robot, below the waist
    body = scene.data.body("ylego/").xpos
    assert body[0] < 0 and body[2] < 0


def test_tool_scene_exposes_the_effector_and_tool_geoms():
    scene = build_scene("rake")
    assert scene.effector_site == "icub/rake/effector"
    assert scene.tool_geoms.size == 3 and scene.hand_geoms.size > 10
    hand = build_scene("bent")
    assert hand.effector_site == "icub/palm" and hand.tool_geoms.size == 0


def test_unknown_names_are_refused():
    with pytest.raises(UnknownNameError, match="known manipulators: straight"):
        build_scene("claw")
    with pytest.raises(UnknownNameError, match="known objects: pear"):
        build_scene("straight", "banana")
