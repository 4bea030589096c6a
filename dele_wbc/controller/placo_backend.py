"""placo backend: the same whole-body QP on the project's URDF (pinocchio underneath).

Task weights are mink's costs squared (placo weighs squared residuals, mink the
residuals), so both backends minimise the same objective:

    min_dq  sum_arms w_ee ||J_ee dq - e_ee||^2 + sum_groups w_g ||q + dq - q_home||_g^2
            + w_base ||dq_base||^2 + mu ||dq||^2
    s.t.    joint position limits, |dq| <= v_max dt, and placo's self-collision
            constraint d_ij + J_d dq >= margin for the link pairs in collisions.json.

placo's robot has a floating base; it is masked, the planar chassis joints carry
the base motion as in the MJCF.
"""

from __future__ import annotations

import mujoco
import numpy as np
import placo

from ..robot import RobotModel
from .backend import StepResult, pose_errors
from .config import ControllerConfig
from .obstacles import set_scene_poses


def use_capsules(wrapper, robot: RobotModel, geom_pairs: set[frozenset[str]]) -> int:
    """Give placo's collision model the MJCF's shapes and pairs.

    URDF has no capsule, so the export writes each as a cylinder and two end spheres
    (pinocchio names a link's collision objects ``<link>_<k>`` in file order). Here the
    cylinder becomes a ``coal.Capsule`` on the same axis, the spheres leave every pair,
    and only the pairs of ``geom_pairs`` (MJCF geom names, the ones mink constrains)
    are kept: placo otherwise pairs every object under two moving joints, 462 pairs
    instead of the MJCF's 122, and its constraint measures them all on every solve.
    Returns the number of pairs kept.
    """
    import coal
    import pinocchio as pin

    model = wrapper.collision_model
    object_of = {}  # MJCF geom name -> pinocchio geometry object id
    for body in robot.description.bodies:
        k = 0
        for geom in body.geoms:
            object_of[geom.name] = model.getGeometryId(f"{body.name}_{k}")
            if geom.type == "capsule":
                cylinder = model.geometryObjects[object_of[geom.name]]
                cylinder.geometry = coal.Capsule(geom.size[0], 2.0 * cylinder.geometry.halfLength)
                k += 3
            else:
                k += 1
    wanted = {frozenset(object_of[name] for name in pair) for pair in geom_pairs}
    # copy the ids first: the vector's Python proxies shift as pairs are removed
    for first, second in [(pair.first, pair.second) for pair in model.collisionPairs]:
        if frozenset((first, second)) not in wanted:
            model.removeCollisionPair(pin.CollisionPair(first, second))
    return len(model.collisionPairs)


class PlacoBackend:
    """Whole-body IK with placo's KinematicsSolver; see the module docstring."""

    name = "placo"

    def __init__(self, robot: RobotModel, config: ControllerConfig):
        self.robot = robot
        self.config = config
        flags = 0 if config.collision_avoidance else placo.Flags.ignore_collisions
        self.wrapper = placo.RobotWrapper(str(robot.urdf_path), flags)
        self._qidx = np.array([self.wrapper.get_joint_offset(n) for n in robot.joint_names])
        self.solver = placo.KinematicsSolver(self.wrapper)
        self.solver.mask_fbase(True)
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)
        for name, vmax in zip(robot.joint_names, robot.limits.velocity, strict=False):
            self.wrapper.set_velocity_limit(name, float(vmax))
        self.frame_tasks = []
        for side, frame in zip(("left", "right"), robot.ee_bodies, strict=False):
            task = self.solver.add_frame_task(frame, np.eye(4))
            task.configure(f"ee_{side}", "soft", config.position_cost**2, config.orientation_cost**2)
            self.frame_tasks.append(task)
        self._posture = {}
        for group, cost in config.posture_cost.items():
            if group == "head" and config.gaze:
                cost = config.gaze_cost
            if cost <= 0:
                continue
            task = self.solver.add_joints_task()
            home = dict(zip(robot.joint_names, robot.home.tolist(), strict=True))
            task.set_joints({n: home[n] for n in robot.groups[group]})
            task.configure(f"posture_{group}", "soft", cost**2)
            self._posture[group] = task
        if config.gaze and "head" not in self._posture:
            task = self.solver.add_joints_task()
            task.configure("posture_head", "soft", config.gaze_cost**2)
            self._posture["head"] = task
        reg = self.solver.add_regularization_task(max(config.damping, 1e-9))
        for name in robot.groups["chassis"]:
            reg.set_joint_weight(name, config.damping + config.chassis_damping**2)
        self.collision = None
        self.guard = None
        if config.collision_avoidance or config.obstacles:
            # placo does not report active constraints, and its constraint, like mink's,
            # linearises each pair at one witness point: the same pairs are measured on
            # the MJCF after each solve, for the flag and for the guard (see mink_backend).
            # placo knows no obstacles: for it, the guard alone keeps them at bay.
            from .collision import collision_pairs
            from .mink_backend import BACKTRACK, controller_model

            model = controller_model(robot, config.obstacles)
            self._mj_data = mujoco.MjData(model)
            self._mj_qidx = robot.mujoco_indices_joints_only(model)
            self.guard = collision_pairs(robot, config, model)
            pairs = self.guard.pairs
            self._backtrack = BACKTRACK
        if config.collision_avoidance:
            robot_geoms = set(robot.geom_names(("chassis", "torso", "head", "arm_left", "arm_right")))
            self_pairs = {
                frozenset((model.geom(a).name, model.geom(b).name))
                for a, b in pairs
                if model.geom(a).name in robot_geoms and model.geom(b).name in robot_geoms
            }
            use_capsules(self.wrapper, robot, self_pairs)
            self.collision = self.solver.add_avoid_self_collisions_constraint()
            self.collision.self_collisions_margin = config.collision_margin
            self.collision.self_collisions_trigger = config.collision_detection
            self.collision.configure("self_collisions", "hard")
        self._distances = None
        self._sides = None
        self._lower = robot.limits.lower
        self._upper = robot.limits.upper
        self._vmax = robot.limits.velocity

    def set_head_target(self, angles: np.ndarray) -> None:
        """Posture target of the two head joints (the gaze)."""
        self._posture["head"].set_joints({n: float(a) for n, a in zip(self.robot.groups["head"], angles, strict=False)})

    def set_scene(self, scene) -> None:
        """The moving obstacles where ``scene`` measured them (the guard's model; the next
        ``reset`` measures from there)."""
        if self.guard is not None:
            set_scene_poses(self.guard.model, self._mj_data, scene)

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        # placo's own collision constraints know no velocity, and its guard keeps the plain
        # margin: ``qd`` (the braking margin of mink's rows) does not apply here
        self._set_q(q)
        if self.guard is not None:
            scan = self._measure(q)
            self._distances = scan[0]  # where the guard's slack is measured from
            self._sides = self.guard.sides(scan)

    def _set_q(self, q: np.ndarray) -> None:
        state_q = self.wrapper.state.q
        state_q[self._qidx] = q
        self.wrapper.state.q = state_q
        self.wrapper.update_kinematics()

    @property
    def q(self) -> np.ndarray:
        return self.wrapper.state.q[self._qidx].copy()

    def _measure(self, q: np.ndarray):
        """The guard's scan at ``q`` (distances, pairs in range, witnesses), on the MJCF."""
        data = self._mj_data
        data.qpos[self._mj_qidx] = q
        mujoco.mj_kinematics(self.guard.model, data)
        return self.guard.scan(data, self.guard.guard_reach)

    def _safe(self, q: np.ndarray):
        """The guard at ``q`` (see mink_backend), the pairs' distances and sides there."""
        scan = self._measure(q)
        sides = self.guard.sides(scan)
        safe = self.guard.allows(self._distances, scan[0]) and not self.guard.crossed(self._sides, sides, self._mj_data)
        return safe, scan[0], sides

    def ee_poses(self) -> np.ndarray:
        return np.stack([self.wrapper.get_T_world_frame(f) for f in self.robot.ee_bodies])

    def pose_errors(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return pose_errors(self.ee_poses(), targets)

    def step(self, targets: np.ndarray, dt: float) -> StepResult:
        for task, target in zip(self.frame_tasks, targets, strict=False):
            task.T_world_frame = target
        self.solver.dt = dt
        q_before = self.q
        try:
            self.solver.solve(True)
        except RuntimeError:  # placo raises QPError (a RuntimeError) when infeasible
            self._set_q(q_before)
            return StepResult(joint_limited=False, collision_limited=False, infeasible=True)
        self.wrapper.update_kinematics()
        q = self.q
        if not np.all(np.isfinite(q)):
            self._set_q(q_before)
            return StepResult(joint_limited=False, collision_limited=False, infeasible=True)
        dq = q - q_before
        at_limit = (q <= self._lower + 1e-6) | (q >= self._upper - 1e-6)
        at_speed = np.abs(dq) >= 0.999 * self._vmax * dt
        collision_limited = False
        if self.guard is not None:
            safe, after, sides = self._safe(q)
            if not safe:
                collision_limited = True
                for fraction in self._backtrack:
                    if fraction == 0.0:
                        self._set_q(q_before)
                        after, sides = self._measure(q_before)[0], self._sides
                        break
                    safe, after, sides = self._safe(q_before + fraction * dq)
                    if safe:
                        self._set_q(q_before + fraction * dq)
                        break
            self._sides = sides
            # a pair within 1 mm of the margin counts as limited
            near = np.min(after, initial=np.inf) < self.config.collision_margin + 1e-3
            collision_limited |= bool(near)
        return StepResult(
            joint_limited=bool(np.any(at_limit | at_speed)),
            collision_limited=collision_limited,
            infeasible=False,
        )
