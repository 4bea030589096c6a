"""Head gaze: the head joint angles that point the head camera at a point.

The camera's optical axis is ``-z`` of the robot's head camera frame
(``RobotModel.camera("head")``), at ``c`` with orientation ``R = [x y z]``. For a
point ``p`` the gaze error is the component of the unit direction ``u = (p - c) /
|p - c|`` orthogonal to the axis, expressed in the camera's x and y axes::

    e(h) = [x . u, y . u]

zero when the camera looks at ``p`` (``h``: the two head joint angles).

**The camera pose in closed form.** The chain of bodies from the world to the
camera's body is read from the ``MjModel`` once (``body_pos``/``body_quat``,
``jnt_axis``/``jnt_pos``/``qpos0``, ``cam_pos``/``cam_quat``) and evaluated as
``mj_kinematics`` does: a body at ``(x, R)`` puts its child at ``(x + R p_b, R
R_b)``; then each of the child's joints in order, with local axis ``a_l``, anchor
``s_l`` and value ``q``: a slide adds ``(q - q_0) R a_l`` to ``x``; a hinge turns
``R <- R Rot(a_l, q - q_0)`` about the world anchor ``s = x + R s_l``, which stays
put (``x <- s - R s_l``). The camera is fixed to the last body: ``c = x + R
p_cam``, ``R_cam = R R_c``. Joints of the chain outside the controlled set read 0.

**The Jacobian, analytic.** A hinge at world anchor ``s`` with world axis ``a``
turns everything after it: ``dR/dθ = [a]_x R`` and ``dc/dθ = a x (c - s)``, so::

    dx/dθ = a x x,   dy/dθ = a x y,   du/dθ = -(I - u u^T) (dc/dθ) / |p - c|
    de/dθ = [(a x x) . u + x . du/dθ,  (a x y) . u + y . du/dθ]

**The solve.** ``iterations`` Gauss-Newton steps from the head's current angles
clipped to their limits, ``h <- clip(h - J^+ e, lower, upper)``; ``J^+ e`` is the
least-squares solution of least norm (NumPy's ``lstsq`` with ``rcond=None``: a
singular value below ``2 eps s_max`` counts as zero). One chain evaluation per step;
the result becomes the head's posture target in the QP (the optional head gaze of
docs/how_it_works.md). The kernels (:mod:`.gaze_kernels`) are compiled with numba.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ConfigError
from ..robot import RobotModel
from .gaze_kernels import camera_pose, error_jacobian, solve_head

__all__ = ["CAMERA_ROLE", "HeadChain", "HeadGaze", "head_chain"]

CAMERA_ROLE = "head"

_SLIDE, _HINGE = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)


@dataclass(frozen=True)
class HeadChain:
    """The bodies from the world to the head camera's body, root first.

    Body ``b`` sits at ``body_pos[b], body_rot[b]`` (3, 3) in its parent and
    carries the joints ``jnt_start[b] .. jnt_start[b + 1] - 1``: type (slide or hinge),
    local axis and anchor, ``qpos0`` and ``source``, the controlled-joint index whose
    value it reads (-1: none, it reads 0). ``head`` holds the chain-joint indices of
    the two head joints; ``cam_pos, cam_rot``: the camera in the last body.
    """

    body_pos: np.ndarray
    body_rot: np.ndarray
    jnt_start: np.ndarray
    jnt_type: np.ndarray
    jnt_axis: np.ndarray
    jnt_pos: np.ndarray
    jnt_qpos0: np.ndarray
    source: np.ndarray
    head: np.ndarray
    cam_pos: np.ndarray
    cam_rot: np.ndarray


def _quat_mat(quat: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, dtype=float))
    return out


def head_chain(robot: RobotModel, model: mujoco.MjModel, role: str = CAMERA_ROLE) -> HeadChain:
    """The chain of ``robot``'s ``role`` camera in ``model``; ConfigError where the
    closed form does not apply (a ball or free joint, a mocap body, a camera that is
    not fixed to its body, head joints outside the chain or not hinges)."""
    camera = model.camera(robot.camera(role)).id
    if model.cam_mode[camera] != mujoco.mjtCamLight.mjCAMLIGHT_FIXED:
        raise ConfigError(f"camera {robot.camera(role)!r} is not fixed to its body: no closed-form pose")
    bodies = []
    b = int(model.cam_bodyid[camera])
    while b > 0:
        if model.body_mocapid[b] >= 0:
            raise ConfigError(f"body {model.body(b).name!r} of the gaze chain is a mocap body")
        bodies.append(b)
        b = int(model.body_parentid[b])
    bodies.reverse()
    qidx = robot.mujoco_indices_joints_only(model)
    controlled = {int(adr): i for i, adr in enumerate(qidx)}
    head_adr = [int(a) for a in qidx[robot.group_index("head")]]
    starts, types, axes, anchors, qpos0, source, head = [0], [], [], [], [], [], {}
    for b in bodies:
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            kind = int(model.jnt_type[j])
            if kind not in (_SLIDE, _HINGE):
                raise ConfigError(f"joint {model.joint(j).name!r} of the gaze chain is neither a hinge nor a slide")
            adr = int(model.jnt_qposadr[j])
            if adr in head_adr:
                if kind != _HINGE:
                    raise ConfigError(f"head joint {model.joint(j).name!r} is not a hinge")
                head[head_adr.index(adr)] = len(types)
            types.append(kind)
            axes.append(model.jnt_axis[j])
            anchors.append(model.jnt_pos[j])
            qpos0.append(model.qpos0[adr])
            source.append(controlled.get(adr, -1))
        starts.append(len(types))
    if sorted(head) != [0, 1]:
        raise ConfigError(f"the head joints are not both on the chain of camera {robot.camera(role)!r}")
    return HeadChain(
        body_pos=np.array([model.body_pos[b] for b in bodies], dtype=float),
        body_rot=np.array([_quat_mat(model.body_quat[b]).reshape(3, 3) for b in bodies]),
        jnt_start=np.array(starts, dtype=np.int64),
        jnt_type=np.array(types, dtype=np.int64),
        jnt_axis=np.array(axes, dtype=float).reshape(-1, 3),
        jnt_pos=np.array(anchors, dtype=float).reshape(-1, 3),
        jnt_qpos0=np.array(qpos0, dtype=float),
        source=np.array(source, dtype=np.int64),
        head=np.array([head[0], head[1]], dtype=np.int64),
        cam_pos=np.array(model.cam_pos[camera], dtype=float),
        cam_rot=_quat_mat(model.cam_quat[camera]).reshape(3, 3),
    )


class HeadGaze:
    """Solves head angles towards a world point, the camera chain read from ``model``."""

    def __init__(self, robot: RobotModel, model: mujoco.MjModel, iterations: int = 3):
        self.chain = head_chain(robot, model)
        self.head = robot.group_index("head")
        self.lower = np.ascontiguousarray(robot.limits.lower[self.head], dtype=float)
        self.upper = np.ascontiguousarray(robot.limits.upper[self.head], dtype=float)
        self.iterations = int(iterations)
        ch = self.chain
        self._kinematics = (
            ch.body_pos,
            ch.body_rot,
            ch.jnt_start,
            ch.jnt_type,
            ch.jnt_axis,
            ch.jnt_pos,
            ch.jnt_qpos0,
            ch.head,
            ch.cam_pos,
            ch.cam_rot,
        )

    def _values(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        src = self.chain.source
        return np.where(src >= 0, q[np.maximum(src, 0)], 0.0)

    def camera_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The camera's position (3,), orientation (3, 3), and the head joints' world
        axes and anchors (2, 3) at controlled joints ``q``."""
        c, R, T, axes, anchors = np.empty(3), np.empty((3, 3)), np.empty((3, 3)), np.empty((2, 3)), np.empty((2, 3))
        camera_pose(self._values(q), *self._kinematics, c, R, axes, anchors, T)
        return c, R, axes, anchors

    def error(self, q: np.ndarray, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The gaze error ``e`` (2,) at ``q`` towards ``point`` and its Jacobian (2, 2)
        in the head angles."""
        c, R, axes, anchors = self.camera_pose(q)
        e, J = np.empty(2), np.empty((2, 2))
        error_jacobian(c, R, axes, anchors, np.asarray(point, dtype=float), e, J)
        return e, J

    def angles(self, q: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Head angles (2,) that look at ``point`` from configuration ``q``."""
        return solve_head(
            np.asarray(q, dtype=float),
            np.asarray(point, dtype=float),
            self.lower,
            self.upper,
            self.iterations,
            self.chain.source,
            *self._kinematics,
        )
