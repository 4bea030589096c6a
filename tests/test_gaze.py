"""Head gaze: the closed-form camera chain and its Jacobian against MuJoCo, the solve, and the head
camera ending up looking at the active hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from float_helpers import float_tol

from dele_wbc.actions import ActionChunk
from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.controller.gaze import HeadGaze
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.errors import ConfigError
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


# --------------------------------------------------------------------------- the closed form against MuJoCo

FD_STEP = 1e-4
"""The forward-difference step of the reference solve below (the step MuJoCo's finite differences took)."""


@pytest.fixture(scope="module")
def model(robot):
    return controller_model(robot)


@pytest.fixture(scope="module")
def gaze(robot, model):
    return HeadGaze(robot, model)


def _random_q(robot, rng) -> np.ndarray:
    """Controlled joints uniform within their limits; the chassis (unbounded) within 2 m and pi."""
    lower = np.where(np.isfinite(robot.limits.lower), robot.limits.lower, -2.0)
    upper = np.where(np.isfinite(robot.limits.upper), robot.limits.upper, 2.0)
    lower[2], upper[2] = -np.pi, np.pi
    return rng.uniform(lower, upper)


def _mujoco_camera(model, data, qidx, q):
    data.qpos[:] = 0.0
    data.qpos[qidx] = q
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    cam = model.camera(HEAD_CAMERA).id
    return data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy()


def _pose_terms(gaze: HeadGaze) -> int:
    """Rounded operations on the longest chain of a camera pose: per body a rotated offset and a
    rotation product (6 and 5 on each entry), per hinge also the anchor there and back, Rodrigues'
    entries and a rotation product (about 20); MuJoCo's quaternion products are as long."""
    return 12 * len(gaze.chain.body_pos) + 20 * len(gaze.chain.jnt_type)


def _error_at(c, R, point) -> np.ndarray:
    u = (point - c) / np.linalg.norm(point - c)
    return np.array([R[:, 0] @ u, R[:, 1] @ u])


def _reachable_point(gaze, robot, rng, q, margin=0.1):
    """A point the camera looks straight at with head angles ``margin`` inside their limits."""
    head = robot.group_index("head")
    aim = q.copy()
    aim[head] = rng.uniform(gaze.lower + margin, gaze.upper - margin)
    c, R, _, _ = gaze.camera_pose(aim)
    dist = rng.uniform(0.4, 2.0)
    return aim[head], c - dist * R[:, 2], dist


def test_camera_pose_is_mujocos(robot, model, gaze):
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = _random_q(robot, rng)
        c_ref, R_ref = _mujoco_camera(model, data, qidx, q)
        c, R, _, _ = gaze.camera_pose(q)
        tol = float_tol(c_ref, R_ref, 1.0, terms=_pose_terms(gaze))
        np.testing.assert_allclose(c, c_ref, atol=tol, rtol=0)
        np.testing.assert_allclose(R, R_ref, atol=tol, rtol=0)


def test_head_axes_and_anchors_are_mujocos(robot, model, gaze):
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    rng = np.random.default_rng(1)
    joints = [model.joint(name).id for name in np.asarray(robot.joint_names)[robot.group_index("head")]]
    for _ in range(10):
        q = _random_q(robot, rng)
        _mujoco_camera(model, data, qidx, q)  # mj_kinematics fills xaxis, xanchor
        _, _, axes, anchors = gaze.camera_pose(q)
        tol = float_tol(data.xanchor[joints], 1.0, terms=_pose_terms(gaze))
        np.testing.assert_allclose(axes, data.xaxis[joints], atol=tol, rtol=0)
        np.testing.assert_allclose(anchors, data.xanchor[joints], atol=tol, rtol=0)


def test_analytic_jacobian_is_the_central_difference(robot, gaze):
    """Central differences at step h err by at most ``h^2 / 6 max|e'''|`` plus the rounding of two
    errors over ``2 h``. Each derivative of ``e`` turns a camera axis (a unit factor) and moves the
    camera on a lever ``L`` seen from ``dist`` (a factor ``L / dist`` through ``u``), so
    ``max|e'''| <= 3! (1 + L / dist)^3``."""
    head = robot.group_index("head")
    rng = np.random.default_rng(2)
    h = FD_STEP
    for _ in range(20):
        q = _random_q(robot, rng)
        _, point, dist = _reachable_point(gaze, robot, rng, q, margin=-0.3)
        q[head] += rng.uniform(-0.3, 0.3, 2)  # off the solution: e and J both general
        e, J = gaze.error(q, point)
        c, _, _, anchors = gaze.camera_pose(q)
        lever = np.linalg.norm(c - anchors, axis=1).max()
        dist = np.linalg.norm(point - c)
        central = np.empty((2, 2))
        for k in range(2):
            up, down = q.copy(), q.copy()
            up[head[k]] += h
            down[head[k]] -= h
            central[:, k] = (gaze.error(up, point)[0] - gaze.error(down, point)[0]) / (2 * h)
        rounding = float_tol(c, point, 1.0, terms=_pose_terms(gaze)) / dist / h
        tol = h**2 * (1 + lever / dist) ** 3 + rounding
        np.testing.assert_allclose(J, central, atol=tol, rtol=0)


# --------------------------------------------------------------------------- the solve


def test_angles_solve_the_gaze_error_where_reachable(robot, model):
    """Gauss-Newton converges quadratically, so from 0.3 rad off 10 steps end at the rounding floor:
    the error, measured on MuJoCo's own camera pose, is the pose's rounding seen from ``dist``."""
    gaze = HeadGaze(robot, model, iterations=10)
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    head = robot.group_index("head")
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = _random_q(robot, rng)
        aim, point, dist = _reachable_point(gaze, robot, rng, q)
        q[head] = np.clip(aim + rng.uniform(-0.3, 0.3, 2), gaze.lower, gaze.upper)
        q[head] = gaze.angles(q, point)
        c, R = _mujoco_camera(model, data, qidx, q)
        tol = float_tol(c, point, 1.0, terms=_pose_terms(gaze)) * (1 + 1 / dist)
        np.testing.assert_allclose(_error_at(c, R, point), 0.0, atol=tol)
        assert np.all((gaze.lower <= q[head]) & (q[head] <= gaze.upper))


def test_angles_clip_at_the_limits_where_unreachable(robot, model, gaze):
    head = robot.group_index("head")
    rng = np.random.default_rng(5)
    for k, bound in ((0, "upper"), (0, "lower"), (1, "upper"), (1, "lower")):
        limit = getattr(gaze, bound)[k]
        q = _random_q(robot, rng)
        aim = q.copy()
        aim[head] = (gaze.lower + gaze.upper) / 2
        aim[head[k]] = limit + np.sign(limit) * 0.3  # 0.3 rad past the limit
        c, R, _, _ = gaze.camera_pose(aim)
        point = c - 1.0 * R[:, 2]
        q[head] = (gaze.lower + gaze.upper) / 2
        q[head[k]] = limit - np.sign(limit) * 0.2
        h = gaze.angles(q, point)
        assert h[k] == limit, (k, bound, h)
        assert np.all((gaze.lower <= h) & (h <= gaze.upper))
        q[head] = h
        assert np.abs(gaze.error(q, point)[0]).max() > 0.1  # it does not see the point


def _finite_difference_angles(robot, model, q, point, iterations=3):
    """The reference: the same Gauss-Newton steps on MuJoCo's camera pose (``mj_kinematics`` +
    ``mj_camlight``) with a forward-difference Jacobian of step ``FD_STEP``."""
    data = mujoco.MjData(model)
    qidx = robot.mujoco_indices_joints_only(model)
    head = robot.group_index("head")
    lower, upper = robot.limits.lower[head], robot.limits.upper[head]
    adr = qidx[head]

    def error():
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        cam = model.camera(HEAD_CAMERA).id
        return _error_at(data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3), point)

    data.qpos[:] = 0.0
    data.qpos[qidx] = q
    h = np.clip(q[head], lower, upper)
    for _ in range(iterations):
        data.qpos[adr] = h
        e = error()
        J = np.empty((2, 2))
        for j in range(2):
            data.qpos[adr] = h
            data.qpos[adr[j]] += FD_STEP
            J[:, j] = (error() - e) / FD_STEP
        h = np.clip(h - np.linalg.lstsq(J, e, rcond=None)[0], lower, upper)
    return h


def test_angles_equal_the_finite_difference_solve(robot, model, gaze):
    """A forward difference errs by ``FD_STEP / 2 max|e''| <= FD_STEP (1 + L / dist)^2`` on each
    Jacobian entry, which changes a step ``J^+ e`` by at most ``|J^+|`` times that, relative; the
    later steps pull both towards the same solution, so the sum over the steps bounds the gap."""
    head = robot.group_index("head")
    rng = np.random.default_rng(6)
    iterates = [HeadGaze(robot, model, iterations=k) for k in range(gaze.iterations + 1)]
    for _ in range(20):
        q = _random_q(robot, rng)
        aim, point, _ = _reachable_point(gaze, robot, rng, q, margin=-0.2)  # some clip
        q[head] = np.clip(aim + rng.uniform(-0.3, 0.3, 2), gaze.lower, gaze.upper)
        path = np.array([it.angles(q, point) for it in iterates])
        reference = _finite_difference_angles(robot, model, q, point)
        c, _, _, anchors = gaze.camera_pose(q)
        lever = np.linalg.norm(c - anchors, axis=1).max()
        dist = np.linalg.norm(point - c)
        J_inv = np.linalg.norm(np.linalg.pinv(gaze.error(q, point)[1]), 2)
        travel = np.abs(np.diff(path, axis=0)).sum()
        tol = FD_STEP * (1 + lever / dist) ** 2 * J_inv * travel + float_tol(path, terms=_pose_terms(gaze))
        np.testing.assert_allclose(path[-1], reference, atol=tol, rtol=0)


def test_a_camera_not_fixed_to_its_body_is_refused(robot):
    spec = robot.build_mujoco_spec()
    spec.camera(HEAD_CAMERA).mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    with pytest.raises(ConfigError, match="not fixed"):
        HeadGaze(robot, spec.compile())
