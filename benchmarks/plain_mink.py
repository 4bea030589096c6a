"""The plain mink loop of ``bench_wbc.py``: what a mink user would write for the controller's problem.

Per waypoint it sets both ``FrameTask`` targets, then up to ``max_iterations``
times calls ``mink.solve_ik`` (the configured solver) with ``ConfigurationLimit``,
``VelocityLimit`` and ``CollisionAvoidanceLimit`` and ``integrate_inplace``,
stopping once both arms are within tolerance: the tasks, costs, limits, dt and
stopping rule of the project's mink backend, from ``ControllerConfig`` and the
robot. The collision limit gets ``gain = 0.85 dt``: mink divides its bound by dt
while the QP variable is a displacement, and the backend computes the rows with
dt = 1, so this is the same constraint. What it leaves out of the controller: the
step guard (``CollisionPairs.allows`` and its backtracking), the state checks, and
the flags and residuals of a ``Plan``.
"""

from __future__ import annotations

import mink
import numpy as np

from dele_wbc.actions import ActionChunk, ChunkAnchor
from dele_wbc.controller import ControllerConfig, base_pose
from dele_wbc.controller.collision import collision_pairs
from dele_wbc.controller.gaze import HeadGaze
from dele_wbc.controller.mink_backend import controller_model, posture_costs
from dele_wbc.controller.obstacles import set_scene_poses
from dele_wbc.state import ScenePoses


class PairLimit(mink.CollisionAvoidanceLimit):
    """mink's collision limit over exactly the given geom-id pairs.

    mink's constructor drops the pairs of a parent and its child body, and the
    chassis hangs from the world body by its planar joints, so it would drop every
    chassis/obstacle pair the backend constrains (``collision.collision_pairs``);
    this limit keeps the pair list as given and is otherwise mink's own.
    """

    def __init__(self, model, geom_id_pairs, **kwargs):
        self._given = [(int(a), int(b)) for a, b in geom_id_pairs]
        super().__init__(model, [], **kwargs)

    def _construct_geom_id_pairs(self, geom_pairs):
        return list(self._given)


class RawMink:
    """The plain mink loop, built with the backend's numbers for ``config``.

    Its model is the controller's (``controller_model`` with ``config.obstacles``),
    its collision limit holds the backend's geom pairs (self-collision pairs and
    every robot-geom/obstacle pair). With ``config.gaze`` the head's posture target
    follows the controller's gaze point, solved by the same ``HeadGaze`` each
    waypoint, and the head's posture cost is the gaze cost.
    """

    def __init__(self, robot, config: ControllerConfig):
        self.config = config
        self.model = controller_model(robot, config.obstacles)
        self.configuration = mink.Configuration(self.model)
        self.ix = robot.mujoco_indices_joints_only(self.model)
        self.dt = 1.0 / (config.action_rate * config.max_iterations)
        nv = self.model.nv
        self.frame_tasks = [
            mink.FrameTask(
                site,
                "site",
                position_cost=config.position_cost,
                orientation_cost=config.orientation_cost,
                lm_damping=0.0,
            )
            for site in robot.ee_sites
        ]
        cost = np.zeros(nv)
        cost[self.ix] = posture_costs(robot, config)
        self.posture = mink.PostureTask(self.model, cost=cost)
        self.home = np.zeros(self.model.nq)
        self.home[self.ix] = robot.home
        self.posture.set_target(self.home)
        damping = np.zeros(nv)
        damping[self.ix[robot.group_index("chassis")]] = config.chassis_damping
        self.tasks = [*self.frame_tasks, self.posture, mink.DampingTask(self.model, damping)]
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, dict(zip(robot.joint_names, robot.limits.velocity, strict=True))),
        ]
        pairs = collision_pairs(robot, config, self.model)
        self.n_pairs = 0 if pairs is None else len(pairs)
        if pairs is not None:
            self.limits.append(
                PairLimit(
                    self.model,
                    pairs.pairs,
                    gain=0.85 * self.dt,
                    minimum_distance_from_collisions=config.collision_margin,
                    collision_detection_distance=config.collision_detection,
                )
            )
        self.gaze = HeadGaze(robot, self.model) if config.gaze else None
        self.head = self.ix[robot.group_index("head")]
        self.sites = [self.model.site(s).id for s in robot.ee_sites]
        self.robot = robot

    def plan(self, chunk: ActionChunk, q_start: np.ndarray, scene: ScenePoses | None = None) -> np.ndarray:
        cfg, conf, dt, robot = self.config, self.configuration, self.dt, self.robot
        set_scene_poses(self.model, conf.data, scene)  # the moving obstacles, as the controller's
        full = np.zeros(self.model.nq)
        full[self.ix] = q_start
        conf.update(full)
        data = conf.data
        ee = np.zeros((2, 4, 4))
        ee[:, 3, 3] = 1.0
        for a, sid in enumerate(self.sites):
            ee[a, :3, :3] = data.site_xmat[sid].reshape(3, 3)
            ee[a, :3, 3] = data.site_xpos[sid]
        base = base_pose(robot, q_start)
        targets = chunk.to_targets(ChunkAnchor(ee, base))
        inside = np.clip(q_start, robot.limits.lower, robot.limits.upper)
        if np.any(inside != q_start):  # as the controller: plan from inside the joint limits
            full[self.ix] = inside
            conf.update(full)
        if self.gaze is not None:  # the controller's gaze point: the working hands, looked past
            reach = (np.linalg.inv(base) @ targets[-1])[:, 0, 3]
            w = np.exp((reach - reach.max()) / cfg.gaze_spread)
            w /= w.sum()
            beyond = cfg.gaze_lead * base[:3, 0]
            posture_target = self.home.copy()
        q = np.empty((chunk.horizon + 1, len(self.ix)))
        q[0] = q_start
        for k, target in enumerate(targets):
            for task, T in zip(self.frame_tasks, target, strict=True):
                task.set_target(mink.SE3.from_matrix(T))
            if self.gaze is not None:
                posture_target[self.head] = self.gaze.angles(conf.q[self.ix], w @ target[:, :3, 3] + beyond)
                self.posture.set_target(posture_target)
            for _ in range(cfg.max_iterations):
                try:
                    v = mink.solve_ik(conf, self.tasks, dt, cfg.solver, cfg.damping, limits=self.limits)
                except mink.NoSolutionFound:  # the controller's infeasible step: hold
                    break
                conf.integrate_inplace(v, dt)
                done = True
                for sid, T in zip(self.sites, target, strict=True):
                    dp = np.linalg.norm(data.site_xpos[sid] - T[:3, 3])
                    R = data.site_xmat[sid].reshape(3, 3).T @ T[:3, :3]
                    angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
                    done &= dp < cfg.position_tolerance and angle < cfg.orientation_tolerance
                if done:
                    break
            q[k + 1] = conf.q[self.ix]
        return q
