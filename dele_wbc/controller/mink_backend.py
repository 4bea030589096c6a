"""mink backend: the whole-body QP on the project's MJCF.

Per solve (mink's differential IK, DESIGN section 6):

    min_dq  sum_arms ||W_ee (J_ee dq - e_ee)||^2 + ||W_post (dq - (q_home - q))||^2
            + ||W_base dq_base||^2 + mu ||dq||^2
    s.t.    q_min <= q + dq <= q_max                  (ConfigurationLimit)
            |dq_i| <= v_max,i * dt                    (VelocityLimit)
            d_ij + n_ij^T (J_i - J_j) dq >= d_min     (CollisionAvoidanceLimit, per pair)

The controller's model is the robot MJCF with the finger joints removed
(fingers welded open: the gripper is commanded directly, never by the QP, and an
open hand is the conservative shape for collision avoidance).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import qpsolvers

from ..robot import RobotModel
from .backend import StepResult
from .config import ControllerConfig


def controller_model(robot: RobotModel) -> mujoco.MjModel:
    """The robot's MJCF without finger joints, actuators and their equalities."""
    spec = robot.build_mujoco_spec()
    for eq in list(spec.equalities):
        spec.delete(eq)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    for name in (*robot.gripper_joints, *robot.gripper_mirror_joints):
        spec.delete(spec.joint(name))
    return spec.compile()


def posture_costs(robot: RobotModel, config: ControllerConfig) -> np.ndarray:
    """Per-joint posture cost in controlled-joint order."""
    cost = np.zeros(robot.nq)
    for group, value in config.posture_cost.items():
        cost[robot.group_index(group)] = value
    return cost


def collision_limit(robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel):
    """mink's collision limit over the self-collision and environment pairs, or None."""
    pairs = list(robot.collision_pairs) if config.collision_avoidance else []
    pairs += list(config.environment_pairs)
    if not pairs:
        return None
    return mink.CollisionAvoidanceLimit(
        model, pairs,
        minimum_distance_from_collisions=config.collision_margin,
        collision_detection_distance=config.collision_detection,
    )


class MinkBackend:
    """Whole-body IK with mink tasks and limits; see the module docstring."""

    name = "mink"

    def __init__(self, robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel | None = None):
        self.robot = robot
        self.config = config
        self.model = controller_model(robot) if model is None else model
        self.configuration = mink.Configuration(self.model)
        ix = robot.mujoco_indices_joints_only(self.model)
        self._qidx = ix  # controlled joint i lives at qpos[_qidx[i]] (= dof index, 1-dof joints)
        nv = self.model.nv
        self.frame_tasks = [
            mink.FrameTask(site, "site", position_cost=config.position_cost,
                           orientation_cost=config.orientation_cost, lm_damping=0.0)
            for site in robot.ee_sites
        ]
        cost = np.zeros(nv)
        cost[ix] = posture_costs(robot, config)
        self.posture_task = mink.PostureTask(self.model, cost=cost)
        home = np.zeros(self.model.nq)
        home[ix] = robot.home
        self.posture_task.set_target(home)
        damping = np.zeros(nv)
        damping[ix[robot.group_index("chassis")]] = config.chassis_damping
        self.tasks = [*self.frame_tasks, self.posture_task]
        if config.chassis_damping > 0:
            self.tasks.append(mink.DampingTask(self.model, damping))
        self.velocity = np.zeros(nv)
        self.velocity[ix] = robot.limits.velocity
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, dict(zip(robot.joint_names, robot.limits.velocity))),
        ]
        self.collision_limit = collision_limit(robot, config, self.model)
        self._lower = np.where(np.isfinite(robot.limits.lower), robot.limits.lower, -np.inf)
        self._upper = np.where(np.isfinite(robot.limits.upper), robot.limits.upper, np.inf)
        self._ee_sites = [self.model.site(s).id for s in robot.ee_sites]

    def reset(self, q: np.ndarray) -> None:
        full = np.zeros(self.model.nq)
        full[self._qidx] = q
        self.configuration.update(full)

    @property
    def q(self) -> np.ndarray:
        return self.configuration.q[self._qidx].copy()

    def ee_poses(self) -> np.ndarray:
        data = self.configuration.data
        out = np.zeros((2, 4, 4))
        for a, sid in enumerate(self._ee_sites):
            out[a, :3, :3] = data.site_xmat[sid].reshape(3, 3)
            out[a, :3, 3] = data.site_xpos[sid]
            out[a, 3, 3] = 1.0
        return out

    def step(self, targets: np.ndarray, dt: float) -> StepResult:
        for task, target in zip(self.frame_tasks, targets):
            task.set_target(mink.SE3.from_matrix(target))
        problem = mink.build_ik(self.configuration, self.tasks, dt, self.config.damping, limits=[])
        G_parts, h_parts = [], []
        for limit in self.limits:
            G, h = limit.compute_qp_inequalities(self.configuration, dt)
            if G is not None:
                G_parts.append(G)
                h_parts.append(h)
        n_joint_rows = sum(len(h) for h in h_parts)
        if self.collision_limit is not None:
            G, h = self.collision_limit.compute_qp_inequalities(self.configuration, dt)
            if G is not None and len(h):
                G_parts.append(G)
                h_parts.append(h)
        problem.G, problem.h = np.vstack(G_parts), np.concatenate(h_parts)
        result = qpsolvers.solve_problem(problem, solver=self.config.solver)
        if not result.found or result.x is None or not np.all(np.isfinite(result.x)):
            return StepResult(joint_limited=False, collision_limited=False, infeasible=True)
        dq = result.x
        slack = problem.h - problem.G @ dq
        active = slack < 1e-6 * np.maximum(1.0, np.abs(problem.h))
        self.configuration.integrate_inplace(dq / dt, dt)
        return StepResult(
            joint_limited=bool(np.any(active[:n_joint_rows])),
            collision_limited=bool(np.any(active[n_joint_rows:])),
            infeasible=False,
        )
