"""mink backend: the whole-body QP on the project's MJCF.

Per solve (mink's differential IK, DESIGN section 6):

    min_dq  sum_arms ||W_ee (J_ee dq - e_ee)||^2 + ||W_post (dq - (q_home - q))||^2
            + ||W_base dq_base||^2 + mu ||dq||^2
    s.t.    0.95 (q_min - q) <= dq <= 0.95 (q_max - q)   (mink's ConfigurationLimit)
            |dq_i| <= v_max,i * dt                       (mink's VelocityLimit)
            d_ij + n_ij^T (J_i - J_j) dq >= d_min        (CollisionAvoidanceLimit, per pair)

It is mink's problem, assembled for speed: the EE residuals come from mink's
``FrameTask``, the collision rows from its ``CollisionAvoidanceLimit``; the posture
and chassis-damping terms are diagonal and added in closed form; the joint and
velocity limits are boxes on dq and go to daqp as simple bounds instead of rows.
``benchmarks/bench_wbc.py`` checks the waypoints against a plain ``mink.solve_ik``
loop with the same tasks and limits.

The collision rows bound the displacement: a pair at distance d > d_min may
close by at most ``gain (d - d_min)`` per solve. (mink divides that bound by
``dt``, a velocity, while its QP variable is the displacement ``dq``; with this
controller's dt of about 11 ms that let a pair close 76 (d - d_min) per solve,
so the rows are computed with dt = 1.) The rows linearise the distance at one
witness point pair, which misses rotations that bring another corner closer
(two boxes face to face); ``CollisionGuard`` checks every step against the true
distances and shortens a step that would cross the margin.

The controller's model is the robot MJCF with the finger joints removed
(fingers welded open: the gripper is commanded directly, never by the QP, and an
open hand is the conservative shape for collision avoidance).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
import qpsolvers
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian

from ..robot import RobotModel
from .backend import StepResult
from .config import ControllerConfig
from .obstacles import add_obstacles


def controller_model(robot: RobotModel, obstacles: tuple = ()) -> mujoco.MjModel:
    """The robot's MJCF without finger joints, actuators and their equalities, plus
    the static ``obstacles``."""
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


def collision_limit(robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel):
    """mink's collision limit over the self-collision and obstacle pairs, or None."""
    pairs = list(robot.collision_pairs) if config.collision_avoidance else []
    if config.obstacles:
        pairs.append((robot.geom_names(config.obstacle_groups), tuple(o.name for o in config.obstacles)))
    if not pairs:
        return None
    return mink.CollisionAvoidanceLimit(
        model, pairs,
        minimum_distance_from_collisions=config.collision_margin,
        collision_detection_distance=config.collision_detection,
    )


def collision_rows(limit: mink.CollisionAvoidanceLimit, configuration: mink.Configuration):
    """mink's collision rows at dt = 1, and the pair distances they come from.

    ``G, h`` equal ``limit.compute_qp_inequalities(configuration, 1.0)`` (a test holds
    them to it); ``distance`` is each pair's ``mj_geomDistance``, capped at the
    detection distance (pairs the broadphase skips get the cap).
    """
    model, data = limit.model, configuration.data
    n = limit.max_num_contacts
    h = np.full(n, np.inf)
    G = np.zeros((n, model.nv))
    distmax = limit.collision_detection_distance
    distance = np.full(n, distmax)
    min_dist, gain = limit.minimum_distance_from_collisions, limit.gain
    relaxation = limit.bound_relaxation
    fromto, normal, jac1, jac2 = limit._fromto, limit._normal, limit._jac1, limit._jac2
    if limit.broadphase and n >= limit.broadphase_min_pairs:
        indices = limit._broadphase_survivors(data)
    else:
        indices = range(n)
    for idx in indices:
        g1, g2 = limit.geom_id_pairs[idx]
        dist = mujoco.mj_geomDistance(model, data, g1, g2, distmax, fromto)
        if abs(dist - distmax) < 1e-12:
            continue
        distance[idx] = dist
        row = compute_contact_normal_jacobian(model, data, g1, g2, fromto, normal, jac1, jac2)
        h[idx] = gain * (dist - min_dist) + relaxation if dist > min_dist else relaxation
        G[idx] = (-1.0 if dist >= 0 else 1.0) * row
    return G, h, distance


class CollisionGuard:
    """A step's true pair distances (``mj_geomDistance``) against the collision margin.

    A step is allowed when no pair ends below ``min(its distance before, margin -
    tolerance)``: a pair may not cross the margin by more than ``tolerance``, and a
    pair already beyond that (a start state in contact) may not get closer. The mink
    backend takes the distances from ``collision_rows``; ``distances`` measures them
    for a backend without mink rows (placo), capped at ``margin + 0.01`` m, after a
    bounding-sphere test that skips the pairs beyond that.
    """

    def __init__(self, model: mujoco.MjModel, geom_pairs, margin: float, tolerance: float = 1e-3):
        pairs = np.asarray(list(geom_pairs), dtype=int).reshape(-1, 2)
        self.model = model
        self.g1, self.g2 = pairs[:, 0].copy(), pairs[:, 1].copy()
        self._pairs = [(int(a), int(b)) for a, b in pairs]
        rbound = model.geom_rbound
        self._rsum = rbound[self.g1] + rbound[self.g2]
        self._unbounded = (rbound[self.g1] <= 0) | (rbound[self.g2] <= 0)  # planes, height fields
        self.margin = margin
        self.tolerance = tolerance
        self.reach = margin + 0.01
        self._fromto = np.empty(6)

    def distances(self, data: mujoco.MjData) -> np.ndarray:
        """Per-pair distance [m] at ``data``'s kinematics, capped at ``reach``."""
        out = np.full(len(self._pairs), self.reach)
        diff = data.geom_xpos[self.g1] - data.geom_xpos[self.g2]
        bound = self._rsum + self.reach
        near = (np.einsum("ij,ij->i", diff, diff) <= bound * bound) | self._unbounded
        for i in np.flatnonzero(near):
            g1, g2 = self._pairs[i]
            out[i] = mujoco.mj_geomDistance(self.model, data, g1, g2, self.reach, self._fromto)
        return out

    def allows(self, before: np.ndarray, after: np.ndarray) -> bool:
        return bool(np.all(after >= np.minimum(before, self.margin - self.tolerance)))


# fractions of a rejected step tried in turn; 0 holds the configuration
BACKTRACK = (0.5, 0.25, 0.0)


CONFIGURATION_GAIN = 0.95  # mink.ConfigurationLimit's default gain
_NO_LOWER = -1e30


def solve_qp(H, c, G, h, lb, ub, solver: str) -> np.ndarray | None:
    """argmin 1/2 dq^T H dq + c^T dq  s.t.  G dq <= h, lb <= dq <= ub; None if none found.

    daqp is called directly, with the boxes as its simple bounds (qpsolvers' wrapper
    would turn them into rows); other solvers go through qpsolvers.
    """
    if solver == "daqp":
        import daqp

        A = np.zeros((0, len(c))) if G is None else np.ascontiguousarray(G)
        upper = ub if G is None else np.concatenate([ub, h])
        lower = lb if G is None else np.concatenate([lb, np.full(len(h), _NO_LOWER)])
        x, _, exitflag, _ = daqp.solve(np.ascontiguousarray(H), c, A, upper, lower, np.zeros(len(upper), dtype=np.intc))
        return x if exitflag >= 1 and np.all(np.isfinite(x)) else None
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
    """Whole-body IK with mink tasks and limits; see the module docstring."""

    name = "mink"

    def __init__(self, robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel | None = None):
        self.robot = robot
        self.config = config
        self.model = controller_model(robot, config.obstacles) if model is None else model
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
        home = np.zeros(self.model.nq)
        home[ix] = robot.home
        self._posture_target = home
        self._head_qidx = ix[robot.group_index("head")]
        damping = np.zeros(nv)
        damping[ix[robot.group_index("chassis")]] = config.chassis_damping
        self._vmax = np.zeros(nv)  # mink's VelocityLimit, per dof
        self._vmax[ix] = robot.limits.velocity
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
        self.collision_limit = collision_limit(robot, config, self.model)
        self.guard = None
        if self.collision_limit is not None:
            pairs = self.collision_limit.geom_id_pairs
            self.guard = CollisionGuard(self.model, pairs, config.collision_margin)
        self._rows = None  # collision_rows at the current configuration, computed when needed
        self._targets = None  # the frame tasks' current targets
        self._ee_sites = [self.model.site(s).id for s in robot.ee_sites]

    def set_head_target(self, angles: np.ndarray) -> None:
        """Posture target of the two head joints (the gaze)."""
        self._posture_target[self._head_qidx] = angles

    def reset(self, q: np.ndarray) -> None:
        full = np.zeros(self.model.nq)
        full[self._qidx] = q
        self.configuration.update(full)
        self._rows = None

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

    def _collision_rows(self):
        if self._rows is None:
            self._rows = collision_rows(self.collision_limit, self.configuration)
        return self._rows

    def step(self, targets: np.ndarray, dt: float) -> StepResult:
        if self._targets is None or not np.array_equal(targets, self._targets):
            for task, target in zip(self.frame_tasks, targets, strict=True):
                task.set_target(mink.SE3.from_matrix(target))
            self._targets = np.array(targets, dtype=float)
        configuration = self.configuration
        q = configuration.q
        # objective: mink's frame residuals; posture and damping are diagonal (see __init__)
        rows, errors = [], []
        for task in self.frame_tasks:
            weighted_jacobian, weighted_error, _ = task.compute_qp_residual(configuration)
            rows.append(weighted_jacobian)
            errors.append(weighted_error)
        W = np.vstack(rows)
        H = W.T @ W
        H.flat[:: H.shape[0] + 1] += self._diag
        c = self._posture_cost2 * (q - self._posture_target) - np.concatenate(errors) @ W
        # mink's ConfigurationLimit and VelocityLimit are boxes on dq: pass them as bounds
        step_max = self._vmax * dt
        ub = np.minimum(step_max, CONFIGURATION_GAIN * (self._upper_q - q))
        lb = np.maximum(-step_max, CONFIGURATION_GAIN * (self._lower_q - q))
        G = h = None
        if self.collision_limit is not None:
            G_all, h_all, before = self._collision_rows()  # rows at dt = 1, see the module docstring
            near = np.isfinite(h_all)
            G, h = G_all[near], h_all[near]
        dq = solve_qp(H, c, G, h, lb, ub, self.config.solver)
        if dq is None:
            return StepResult(joint_limited=False, collision_limited=False, infeasible=True)
        tol = 1e-6 * np.maximum(1.0, np.abs(ub))
        joint_limited = bool(np.any((dq >= ub - tol) | (dq <= lb + tol)))
        collision_limited = bool(G is not None and len(h) and np.any(h - G @ dq < 1e-6 * np.maximum(1.0, np.abs(h))))
        if self.guard is None:
            configuration.integrate_inplace(dq / dt, dt)
        else:
            q_before = q.copy()
            rows_before = self._rows
            configuration.integrate_inplace(dq / dt, dt)
            rows = collision_rows(self.collision_limit, configuration)
            if not self.guard.allows(before, rows[2]):
                collision_limited = True
                for fraction in BACKTRACK:
                    configuration.update(q_before)
                    if fraction == 0.0:
                        rows = rows_before
                        break
                    configuration.integrate_inplace(fraction * dq / dt, dt)
                    rows = collision_rows(self.collision_limit, configuration)
                    if self.guard.allows(before, rows[2]):
                        break
            self._rows = rows
        return StepResult(joint_limited=joint_limited, collision_limited=collision_limited, infeasible=False)
