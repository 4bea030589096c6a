"""Head gaze: the head camera ends up looking at the active hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.actions import ActionChunk
from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.controller.gaze import HeadGaze
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.robot import load_robot
from dele_wbc.state import RobotState

HEAD_CAMERA = load_robot().camera("head")


def _camera_angle_to(model, data, qidx, q, point) -> float:
    data.qpos[qidx] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    cam = model.camera(HEAD_CAMERA).id
    axis = -data.cam_xmat[cam].reshape(3, 3)[:, 2]
    u = point - data.cam_xpos[cam]
    return float(np.degrees(np.arccos(np.clip(axis @ u / np.linalg.norm(u), -1, 1))))


def test_head_angles_look_at_a_point(robot):
    model = controller_model(robot)
    gaze = HeadGaze(robot, model)
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    for point in ([0.6, -0.3, 0.9], [0.5, 0.35, 1.1], [0.8, 0.0, 0.7]):
        q = robot.home.copy()
        q[robot.group_index("head")] = gaze.angles(robot.home, np.array(point))
        assert _camera_angle_to(model, data, qidx, q, np.array(point)) < 1.0, point


@pytest.mark.parametrize("backend", ["mink", "placo"])
def test_gaze_follows_the_working_hand(robot, backend):
    ctrl = WholeBodyController(robot, backend=backend, config=ControllerConfig(gaze=True))
    a = np.zeros((60, 14))
    a[:, 7 + 0] = 0.0025  # the right hand reaches 15 cm forward: it is the working one
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))
    plan = ctrl.plan(ActionChunk.from_array(a), state)
    assert plan.all_reached
    model = controller_model(robot)
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    hands = ctrl.ee_poses(plan.q[-1])[:, :3, 3]
    hand = hands[1]
    # the weighted gaze point: reaches are world x here (the base sits at the origin)
    w = np.exp((hands[:, 0] - hands[:, 0].max()) / ctrl.config.gaze_spread)
    w /= w.sum()
    assert w[1] > 0.8  # the right hand reaching 15 cm farther holds the view
    beyond = w @ hands + ctrl.config.gaze_lead * np.array([1.0, 0.0, 0.0])
    start = _camera_angle_to(model, data, qidx, plan.q[0], beyond)
    end = _camera_angle_to(model, data, qidx, plan.q[-1], beyond)
    assert end < 3.0 < start, (start, end)
    assert _camera_angle_to(model, data, qidx, plan.q[-1], hand) < 25.0  # the hand in view (fovy 60)
    # without gaze the head holds its posture
    still = WholeBodyController(robot, backend=backend).plan(ActionChunk.from_array(a), state)
    head = robot.group_index("head")
    assert np.allclose(still.q[-1, head], robot.home[head], atol=1e-3)
