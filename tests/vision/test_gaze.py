"""The left eye and the gaze: iKin's eye chain in the scene, the head turned to look at a shape."""

import math

import mujoco
import numpy as np
import pytest

from icub_aff_sim.models import eye
from icub_aff_sim.sim.scene import EYE_CAMERA, build_scene
from icub_aff_sim.vision.gaze import gaze_at
from icub_aff_sim.vision.silhouette import Imaginer
from icub_aff_sim.vision.view_plan import view_plan


def test_eye_pose_is_iKin_chain_and_follows_neck_yaw():
    sc = build_scene("straight", table=False)
    m, d = sc.model, sc.data
    cam = m.camera(EYE_CAMERA).id
    flip = np.diag([1.0, -1.0, -1.0])
    for neck in ((-30.0, 0.0, 30.0), (-30.0, 0.0, 0.0), (-20.0, 0.0, -20.0)):
        sc.set_posture(neck_deg=neck)
        pose = eye.left_eye_pose(neck_deg=neck)
        # within 5 mm of iKin's left eye (V2_5's head and iKin's v2 chain differ by 3 mm)
        assert np.linalg.norm(d.cam_xpos[cam] - pose[:3, 3]) < 0.005
        assert np.allclose(d.cam_xmat[cam].reshape(3, 3), pose[:3, :3] @ flip, atol=0.02)
    # neck yaw +30 turns the eye toward the robot's left (-y), 30 deg about the vertical
    sc.set_posture(neck_deg=(-30.0, 0.0, 0.0))
    ahead = -d.cam_xmat[cam].reshape(3, 3)[:, 2].copy()
    sc.set_posture(neck_deg=(-30.0, 0.0, 30.0))
    turned = -d.cam_xmat[cam].reshape(3, 3)[:, 2]
    # the optical axis is square to the neck's yaw axis: it turns by the full 30 deg
    assert math.degrees(math.acos(np.clip(ahead @ turned, -1, 1))) == pytest.approx(30.0, abs=0.5)
    assert turned[1] < ahead[1] - 0.4
    assert m.cam_fovy[cam] == pytest.approx(2 * math.degrees(math.atan(120 / 219.028)), abs=1e-3)


def test_moving_neck_yaw_moves_the_view():
    im = Imaginer("straight")
    view = view_plan("straight", "published", seed=0)[0]
    base = im.render(view)
    centre = im._centre()
    im.scene.set_posture(arm_deg=view.arm_deg, neck_deg=(-30.0, 0.0, 20.0))
    im.renderer.update_scene(im.scene.data, camera=im.camera)
    seg = im.renderer.render()
    moved = np.isin(seg[..., 0], im.geoms) & (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM))
    im.close()

    def u(neck):  # the hand's centre projected by the pinhole eye [px]
        pose = eye.left_eye_pose(neck_deg=neck)
        p = pose[:3, :3].T @ (centre - pose[:3, 3])
        return eye.EYE_FX * p[0] / p[2]

    shift = np.nonzero(moved)[1].mean() - np.nonzero(base)[1].mean()
    # the head turned 10 deg back to the right: the hand moves left in the image, as far
    # as the projection through iKin's eye chain says
    expected = u((-30.0, 0.0, 20.0)) - u((-30.0, 0.0, 30.0))
    assert expected < -30
    assert shift == pytest.approx(expected, abs=5)


def test_gaze_puts_the_target_on_the_optical_axis():
    target = np.array([-0.37, -0.20, -0.13])
    g = gaze_at(target)
    pose = eye.left_eye_pose(neck_deg=g.neck_deg, eyes_deg=(g.tilt_deg, 0.0, 0.0))
    p = pose[:3, :3].T @ (target - pose[:3, 3])
    assert np.hypot(p[0], p[1]) / p[2] < 1e-3
    assert -40.0 <= g.neck_deg[0] <= 30.0 and -35.0 <= g.tilt_deg <= 15.0


def test_an_object_is_seen_where_the_eye_looks():
    im = Imaginer("wball")
    mask = im.render(view_plan("wball", 1, seed=0)[0])
    im.close()
    ys, xs = np.nonzero(mask)
    # the ball is on the optical axis: at the image centre (320x240), and about
    # fx * 6.5 cm / distance across
    assert abs(xs.mean() - 160) < 3 and abs(ys.mean() - 120) < 3
    assert 15 < xs.max() - xs.min() < 45
