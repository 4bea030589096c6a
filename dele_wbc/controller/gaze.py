"""Head gaze: the head joint angles that point the head camera at a point.

The camera's optical axis is ``f(q_head) = -z`` of the robot's head camera
frame (``RobotModel.camera("head")``). For a point ``p`` the gaze error is the component of the unit direction
``u = (p - c) / |p - c|`` orthogonal to the axis, expressed in the camera's x and
y axes: ``e = [x_cam . u, y_cam . u]``, zero when the camera looks at ``p``.
A few Gauss-Newton steps on the two head joints, with a finite-difference
Jacobian, solve ``e(q_head) = 0`` within the joint limits; the result becomes
the head's posture target in the QP (the optional head gaze of docs/how_it_works.md).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..robot import RobotModel

CAMERA_ROLE = "head"


class HeadGaze:
    """Solves head angles towards a world point on a scratch MjData of ``model``."""

    def __init__(self, robot: RobotModel, model: mujoco.MjModel, iterations: int = 3):
        self.model = model
        self.data = mujoco.MjData(model)
        self.qidx = robot.mujoco_indices_joints_only(model)
        self.head = robot.group_index("head")
        self.lower = robot.limits.lower[self.head]
        self.upper = robot.limits.upper[self.head]
        self.camera = model.camera(robot.camera(CAMERA_ROLE)).id
        self.iterations = iterations

    def _error(self, point: np.ndarray) -> np.ndarray:
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        R = self.data.cam_xmat[self.camera].reshape(3, 3)
        u = point - self.data.cam_xpos[self.camera]
        u = u / max(np.linalg.norm(u), 1e-9)
        return np.array([R[:, 0] @ u, R[:, 1] @ u])

    def angles(self, q: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Head angles (2,) that look at ``point`` from configuration ``q``."""
        qpos = self.data.qpos
        qpos[:] = 0.0
        qpos[self.qidx] = q
        head_adr = self.qidx[self.head]
        h = np.clip(np.asarray(q)[self.head], self.lower, self.upper)
        eps = 1e-4
        for _ in range(self.iterations):
            qpos[head_adr] = h
            e = self._error(point)
            J = np.empty((2, 2))
            for j in range(2):
                qpos[head_adr] = h
                qpos[head_adr[j]] += eps
                J[:, j] = (self._error(point) - e) / eps
            h = np.clip(h - np.linalg.lstsq(J, e, rcond=None)[0], self.lower, self.upper)
        return h
