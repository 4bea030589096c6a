"""mink backend: the whole-body QP on the project's MJCF.

Per solve (mink's differential IK; the QP of docs/how_it_works.md):

    min_dq  sum_arms ||W_ee (J_ee dq - e_ee)||^2 + ||W_post (dq - (q_home - q))||^2
            + ||W_base dq_base||^2 + mu ||dq||^2
    s.t.    0.95 (q_min - q) <= dq <= 0.95 (q_max - q)   (mink's ConfigurationLimit)
            |dq_i| <= v_max,i * dt                       (mink's VelocityLimit)
            d_ij + n_ij^T (J_i - J_j) dq >= d_min        (CollisionAvoidanceLimit, per pair)

It is mink's problem, assembled for speed. The EE residual is mink's ``FrameTask``
(error ``e = log(T_ee^-1 T_target)``, Jacobian ``-jlog(T_target^-1 T_ee)
Ad(R_ee^T) J_world``), from mink's own compiled SE(3) operations; the collision
rows are mink's ``CollisionAvoidanceLimit`` rows, from ``collision.CollisionPairs``;
the posture and chassis-damping terms are diagonal and added in closed form; the
joint and velocity limits are boxes on dq and go to daqp as simple bounds instead
of rows. Kinematics run on a bare ``MjData`` (``mj_kinematics`` + ``mj_comPos``,
what ``mink.Configuration.update`` runs).

On 23 dof each NumPy call costs more than the arithmetic it does, so the glue of a
solve (``qp_kernels``: ``assemble_qp``, the weighted residuals, H, c and the boxes;
``active_bounds``; ``site_pose_errors``) is compiled with numba; what stays in
Python calls MuJoCo, mink's SE(3) operations and daqp. ``tests/test_mink_backend.py``
holds H, c to the sum of mink's task objectives and the boxes to mink's limits, and
``benchmarks/bench_wbc.py`` the waypoints to a plain ``mink.solve_ik`` loop with the
same tasks and limits (3e-13).

The collision rows bound the displacement: a pair at distance d > d_min may
close by at most ``gain (d - d_min)`` per solve. (mink divides that bound by
``dt``, a velocity, while its QP variable is the displacement ``dq``; with this
controller's dt of about 11 ms that let a pair close 76 (d - d_min) per solve,
so the rows are computed with dt = 1.) The rows linearise the distance at one
witness point pair, which misses rotations that bring another corner closer
(two boxes face to face); ``CollisionPairs.allows`` checks every step against the
true distances, ``CollisionPairs.crossed`` that no pair changed sides, and the step
is shortened (``BACKTRACK``) when it would cross the margin or a part.

The controller's model is the robot MJCF with the finger joints removed
(fingers welded open: the gripper is commanded directly, never by the QP, and an
open hand is the conservative shape for collision avoidance).
"""

from __future__ import annotations

import daqp
import mink
import mujoco
import numpy as np
import qpsolvers

from ..robot import RobotModel
from .backend import StepResult
from .collision import collision_pairs
from .config import ControllerConfig
from .obstacles import add_obstacles, set_scene_poses
from .qp_kernels import CONFIGURATION_GAIN, active_bounds, assemble_qp, site_pose_errors

try:  # mink's compiled SE(3) operations, which its FrameTask uses when present
    from mink.lie import _lie_ops_c as _lie
except ImportError:  # pragma: no cover - mink built without them: its Python SE3
    _lie = None


ACTIVE_TOLERANCE = 1e-6  # a bound this close to the step counts as active


def controller_model(robot: RobotModel, obstacles: tuple = ()) -> mujoco.MjModel:
    """The robot's MJCF without finger joints, actuators and their equalities, plus
    the ``obstacles`` (moving ones on mocap bodies, parked until a scene is set)."""
    spec = robot.build_mujoco_spec()
    add_obstacles(spec, obstacles)
    for eq in list(spec.equalities):
        spec.delete(eq)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for name in (*robot.gripper_joints, *robot.gripper_mirror_joints):
        spec.delete(spec.joint(name))
    return spec.compile()


def posture_costs(robot: RobotModel, config: ControllerConfig) -> np.ndarray:
    """Per-joint posture cost in controlled-joint order (the head's gaze cost when gazing)."""
    cost = np.zeros(robot.nq)
    for group, value in config.posture_cost.items():
        cost[robot.group_index(group)] = value
    if config.gaze:
        cost[robot.group_index("head")] = config.gaze_cost
    return cost


def pose_wxyz_xyz(T: np.ndarray) -> np.ndarray:
    """A (4, 4) pose as mink's SE3 parameters ``(w, x, y, z, x, y, z)``."""
    if _lie is not None:
        return _lie.xmat_xpos_to_wxyz_xyz(np.ascontiguousarray(T[:3, :3]).ravel(), np.ascontiguousarray(T[:3, 3]))
    return mink.SE3.from_matrix(T).wxyz_xyz  # pragma: no cover


def frame_residual(target: np.ndarray, xmat: np.ndarray, xpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """mink ``FrameTask``'s error ``e`` (6,) and ``jlog(T_target^-1 T_ee)`` (6, 6).

    ``target`` is mink's SE3 parameters, ``xmat`` (9,) and ``xpos`` (3,) the frame's
    world pose. The task Jacobian is ``-jlog Ad(R_ee^T) J_world`` with MuJoCo's
    (6, nv) site Jacobian ``J_world`` (linear rows first); :func:`assemble_qp` applies it.
    """
    if _lie is not None:
        frame = _lie.xmat_xpos_to_wxyz_xyz(xmat, xpos)
        return _lie.se3_rminus(target, frame), _lie.se3_jlog(_lie.se3_inverse_multiply(target, frame))
    target_se3 = mink.SE3(wxyz_xyz=target)  # pragma: no cover
    frame_se3 = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(xmat.reshape(3, 3)), xpos)
    return target_se3.minus(frame_se3), (target_se3.inverse() @ frame_se3).jlog()


# fractions of a rejected step tried in turn; 0 holds the configuration
BACKTRACK = (0.5, 0.25, 0.0)


_NO_LOWER = -1e30


def solve_qp(H, c, G, h, lb, ub, solver: str) -> np.ndarray | None:
    """argmin 1/2 dq^T H dq + c^T dq  s.t.  G dq <= h, lb <= dq <= ub through qpsolvers;
    None if none found. (The backend calls daqp itself: ``MinkBackend._solve``.)"""
    if solver == "osqp":  # osqp takes sparse matrices (qpsolvers would convert, and warn, every solve)
        from scipy import sparse

        H = sparse.csc_matrix(H)
        G = None if G is None else sparse.csc_matrix(G)
    problem = qpsolvers.Problem(H, c, G, h, lb=lb, ub=ub)
    result = qpsolvers.solve_problem(problem, solver=solver)
    if not result.found or result.x is None or not np.all(np.isfinite(result.x)):
        return None
    return result.x


class MinkBackend:
    """Whole-body IK with mink's tasks and limits; see the module docstring."""

    name = "mink"

    def __init__(self, robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel | None = None):
        self.robot = robot
        self.config = config
        self.model = controller_model(robot, config.obstacles) if model is None else model
        self.data = mujoco.MjData(self.model)
        ix = robot.mujoco_indices_joints_only(self.model)
        self._qidx = ix  # controlled joint i lives at qpos[_qidx[i]] (= dof index, 1-dof joints)
        nv = self.model.nv
        self._sites = np.array([self.model.site(s).id for s in robot.ee_sites])
        # FrameTask costs per arm: position rows first (mink's tangent order)
        self._neg_task_cost = -np.array([config.position_cost] * 3 + [config.orientation_cost] * 3)
        self._jac = np.zeros((12, nv))  # both arms' world-frame site Jacobians
        self._frame_error = np.zeros((2, 6))  # per arm: FrameTask error, jlog
        self._frame_jlog = np.zeros((2, 6, 6))
        cost = np.zeros(nv)
        cost[ix] = posture_costs(robot, config)
        home = np.zeros(self.model.nq)
        home[ix] = robot.home
        self._posture_target = home
        self._head_qidx = ix[robot.group_index("head")]
        damping = np.zeros(nv)
        damping[ix[robot.group_index("chassis")]] = config.chassis_damping
        self._vmax = np.zeros(nv)  # mink's VelocityLimit, per dof
        self._vmax[ix] = robot.limits.velocity
        self._amax = np.full(nv, np.inf)  # the braking margin's (collision.CollisionPairs.brake)
        self._amax[ix] = robot.limits.acceleration
        # diagonal part of the objective: posture cost^2 + chassis damping^2 + LM damping
        self._posture_cost2 = cost**2
        self._diag = cost**2 + damping**2 + config.damping
        # mink's ConfigurationLimit bounds (limited joints only; the chassis is free)
        limited = self.model.jnt_limited.astype(bool)
        dof = self.model.jnt_dofadr
        self._lower_q = np.full(nv, -np.inf)
        self._upper_q = np.full(nv, np.inf)
        self._lower_q[dof[limited]] = self.model.jnt_range[limited, 0]
        self._upper_q[dof[limited]] = self.model.jnt_range[limited, 1]
        self._upper_step = CONFIGURATION_GAIN * self._upper_q  # ub = min(v dt, gain (q_max - q))
        self._lower_step = CONFIGURATION_GAIN * self._lower_q
        self.collision = collision_pairs(robot, config, self.model)
        # daqp's bounds: the nv boxes, then the collision rows' upper bounds (grown when needed)
        self._upper, self._lower, self._sense = np.empty(nv), np.full(nv, _NO_LOWER), np.zeros(nv, dtype=np.intc)
        self._no_rows, self._no_bounds = np.zeros((0, nv)), np.zeros(0)  # no collision rows
        self._rows = None  # collision rows at the current configuration, computed when needed
        self._scan = None  # the guard's scan of the current configuration, when it took one
        self._start = None
        self._sides = None  # the pairs in range at the step's start and their separating directions
        self._scan_sides = None  # the same of ``_scan``
        self._warm_up()

    def set_head_target(self, angles: np.ndarray) -> None:
        """Posture target of the two head joints (the gaze)."""
        self._posture_target[self._head_qidx] = angles

    def set_scene(self, scene) -> None:
        """The moving obstacles where ``scene`` (a ``ScenePoses`` or None) measured them."""
        set_scene_poses(self.model, self.data, scene)
        self._forward()
        self._rows = self._scan = None

    def _warm_up(self) -> None:
        """One solve at home towards home: numba compiles the kernels (about 2 s, once;
        later processes load them from its cache), so that the first chunk does not."""
        self.reset(self.robot.home)
        poses = self.ee_poses()
        self.step(poses, 1.0 / self.config.action_rate)
        self.pose_errors(poses)
        self.reset(self.robot.home)

    def _forward(self) -> None:
        # what mink.Configuration.update runs: frames, and cdof for the Jacobians
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        self.data.qpos[:] = 0.0
        self.data.qpos[self._qidx] = q
        self._forward()
        self._rows = self._scan = None
        self._start = None  # the pairs' distances here, where the guard's slack is measured from
        if self.collision is not None:
            velocity = None
            if qd is not None:
                velocity = np.zeros(self.model.nv)  # hinges and slides only: a dof per qpos
                velocity[self._qidx] = qd
            self.collision.brake(self.data, velocity, self._amax)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos[self._qidx].copy()

    def ee_poses(self) -> np.ndarray:
        data = self.data
        out = np.zeros((2, 4, 4))
        out[:, :3, :3] = data.site_xmat[self._sites].reshape(2, 3, 3)
        out[:, :3, 3] = data.site_xpos[self._sites]
        out[:, 3, 3] = 1.0
        return out

    def pose_errors(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return site_pose_errors(self.data.site_xpos, self.data.site_xmat, self._sites, targets)

    def _collision_rows(self):
        if self._rows is None:
            if self._scan is None:
                self._scan = self.collision.scan(self.data)
                self._scan_sides = self.collision.sides(self._scan)
            self._sides = self._scan_sides  # where each pair in range lies, before the step
            self._rows = self.collision.rows(self.data, self._scan)
            self._scan = None
        return self._rows

    def _safe(self) -> bool:
        """The step guard at the current configuration: distances from the plan's start, and
        every pair on the side it was before the step."""
        collision = self.collision
        self._scan = collision.scan(self.data)
        self._scan_sides = collision.sides(self._scan)
        return collision.allows(self._start, self._scan[0]) and not collision.crossed(
            self._sides, self._scan_sides, self.data
        )

    def _objective(self, targets: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """H, c, lb, ub of the QP at the current configuration (see the module docstring).

        lb and ub are views into daqp's bound buffers (``_solve`` reads them there).
        """
        model, data, jac = self.model, self.data, self._jac
        error, jlog = self._frame_error, self._frame_jlog
        for a, sid in enumerate(self._sites):
            mujoco.mj_jacSite(model, data, jac[6 * a : 6 * a + 3], jac[6 * a + 3 : 6 * a + 6], sid)
            error[a], jlog[a] = frame_residual(pose_wxyz_xyz(targets[a]), data.site_xmat[sid], data.site_xpos[sid])
        nv = model.nv
        H, c = np.empty((nv, nv)), np.empty(nv)
        lb, ub = self._lower[:nv], self._upper[:nv]
        assemble_qp(
            jac,
            jlog,
            data.site_xmat[self._sites],
            error,
            self._neg_task_cost,
            self._diag,
            self._posture_cost2,
            data.qpos,
            self._posture_target,
            self._vmax * dt,
            self._upper_step,
            self._lower_step,
            H,
            c,
            lb,
            ub,
        )
        return H, c, lb, ub

    def _solve(self, H, c, G, h, lb, ub) -> np.ndarray | None:
        """``solve_qp`` with the configured solver. daqp is called directly, the boxes as
        its simple bounds (qpsolvers would turn them into rows), on preallocated bound
        buffers (building them per solve cost more than daqp's solve)."""
        if self.config.solver != "daqp":
            rows = (G, h) if len(h) else (None, None)
            return solve_qp(H, c, *rows, lb.copy(), ub.copy(), self.config.solver)
        nv, rows = len(c), len(h)
        if len(self._upper) < nv + rows:
            self._grow_bounds(nv + rows)
        upper, lower = self._upper[: nv + rows], self._lower[: nv + rows]
        upper[:nv], lower[:nv] = ub, lb  # no-ops when ub, lb are the buffers' views
        upper[nv:] = h
        x, _, exitflag, _ = daqp.solve(H, c, G, upper, lower, self._sense[: nv + rows])
        return x if exitflag >= 1 and np.isfinite(x).all() else None

    def _grow_bounds(self, size: int) -> None:
        nv = self.model.nv
        upper, lower = np.empty(size), np.full(size, _NO_LOWER)
        upper[:nv], lower[:nv] = self._upper[:nv], self._lower[:nv]
        self._upper, self._lower, self._sense = upper, lower, np.zeros(size, dtype=np.intc)

    def step(self, targets: np.ndarray, dt: float) -> StepResult:
        # mink's ConfigurationLimit and VelocityLimit are boxes on dq: lb, ub
        H, c, lb, ub = self._objective(targets, dt)
        q = self.data.qpos
        if self.collision is not None:
            G, h, before = self._collision_rows()  # rows at dt = 1, see the module docstring
            if self._start is None:
                self._start = before
        else:
            G, h = self._no_rows, self._no_bounds
        dq = self._solve(H, c, G, h, lb, ub)
        if dq is None:
            return StepResult(joint_limited=False, collision_limited=False, infeasible=True)
        # a bound within 1e-6 counts as active (every bound here is a step, well under 1)
        joint_limited, collision_limited = active_bounds(dq, lb, ub, G, h, ACTIVE_TOLERANCE)
        q_before = q.copy()
        q += dq  # mj_integratePos for hinge and slide joints
        self._forward()
        if self.collision is None:
            return StepResult(joint_limited=joint_limited, collision_limited=collision_limited, infeasible=False)
        held_rows = self._rows
        self._rows = None  # the next step's rows come from this scan, once the step stands
        if not self._safe():
            collision_limited = True
            for fraction in BACKTRACK:
                q[:] = q_before + fraction * dq
                self._forward()
                if fraction == 0.0:
                    self._rows, self._scan = held_rows, None
                    break
                if self._safe():
                    break
        return StepResult(joint_limited=joint_limited, collision_limited=collision_limited, infeasible=False)
