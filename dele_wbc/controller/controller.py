"""``WholeBodyController``: an action chunk to joint waypoints, one QP per waypoint.

For each step k of a chunk the controller converts the chunk to EE targets from
the chunk-start anchor (measured EE poses and chassis frame, fixed for the
chunk), then solves the backend's QP up to ``max_iterations`` times, each solve
with ``dt = 1 / (action_rate * max_iterations)``, so that the per-waypoint joint
motion never exceeds ``velocity_limit / action_rate`` however many solves it
takes. It stops early when both arms are within tolerance. The result is a
``Plan``: waypoints, residuals and flags. A target that is unreachable or a QP
that is infeasible never raises: the waypoint holds the best feasible
configuration and carries a flag. Wrong inputs (a state of the wrong size, a
state from another robot, something that is not an ``ActionChunk``) are
programming errors and raise ``ControllerError`` at once.
"""

from __future__ import annotations

import numpy as np

from ..actions import ActionChunk, ChunkAnchor
from ..errors import ConfigError, ControllerError
from ..plan import Plan
from ..robot import RobotModel
from ..state import RobotState, ScenePoses
from .backend import Backend
from .config import BACKENDS, ControllerConfig
from .obstacles import tracked_bodies


def base_pose(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """World pose (4, 4) of the chassis frame from the planar joints x, y, yaw."""
    return chassis_pose(q[robot.group_index("chassis")])


def chassis_pose(xy_yaw: np.ndarray) -> np.ndarray:
    """World pose (4, 4) of a planar base at (x, y) with heading yaw."""
    x, y, yaw = xy_yaw
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = [x, y]
    return T


def make_backend(robot: RobotModel, name: str, config: ControllerConfig) -> Backend:
    if name == "mink":
        from .mink_backend import MinkBackend

        return MinkBackend(robot, config)
    if name == "placo":
        from .placo_backend import PlacoBackend

        return PlacoBackend(robot, config)
    raise ConfigError(f"unknown controller backend {name!r}; choose one of {BACKENDS}")


class WholeBodyController:
    """Plans whole-body joint waypoints for action chunks; see the module docstring."""

    def __init__(self, robot: RobotModel, backend: str = "mink", config: ControllerConfig | None = None):
        if not isinstance(robot, RobotModel):
            raise ControllerError(f"robot must be a RobotModel from load_robot(), got {type(robot).__name__}")
        if config is None:
            config = ControllerConfig()
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"config must be a ControllerConfig, got {type(config).__name__}")
        self.robot = robot
        self.config = config
        self.backend_name = backend
        self.backend = make_backend(robot, backend, config)
        self.gaze = None
        if config.gaze:
            from .gaze import HeadGaze
            from .mink_backend import controller_model

            self.gaze = HeadGaze(robot, controller_model(robot))

    # ------------------------------------------------------------------ helpers

    def _check_state(self, state: RobotState) -> np.ndarray:
        if not isinstance(state, RobotState):
            raise ControllerError(f"state must be a RobotState, got {type(state).__name__}")
        if state.robot is not None and state.robot != self.robot.name:
            raise ControllerError(
                f"this controller was built for {self.robot.name!r}, the state comes from {state.robot!r}"
            )
        q = np.asarray(state.q, dtype=float)
        if q.shape != (self.robot.nq,):
            raise ControllerError(
                f"state.q has shape {q.shape}, expected ({self.robot.nq},): the controlled joints "
                f"{self.robot.joint_names[0]} .. {self.robot.joint_names[-1]}"
            )
        if not np.all(np.isfinite(q)):
            raise ControllerError("state.q holds non-finite values")
        return q

    def ee_poses(self, q: np.ndarray) -> np.ndarray:
        """(2, 4, 4) world poses of both tool frames at configuration ``q``."""
        self.backend.reset(np.asarray(q, dtype=float))
        return self.backend.ee_poses()

    def anchor(self, state: RobotState) -> ChunkAnchor:
        """The chunk-start anchor: measured EE poses and the chassis frame."""
        q = self._check_state(state)
        return ChunkAnchor(ee_poses=self.ee_poses(q), base_pose=base_pose(self.robot, q))

    # ------------------------------------------------------------------ planning

    @property
    def tracked_bodies(self) -> tuple[str, ...]:
        """The scene bodies whose measured poses :meth:`plan` wants (its moving obstacles)."""
        return tracked_bodies(self.config.obstacles)

    def plan(self, chunk: ActionChunk, state: RobotState, scene: ScenePoses | None = None) -> Plan:
        """Joint waypoints that realise ``chunk`` from ``state``, kept off the obstacles
        (the moving ones where ``scene`` measured them, held there for the plan; none
        of them without a scene)."""
        if not isinstance(chunk, ActionChunk):
            raise ControllerError(
                f"chunk must be an ActionChunk (use ActionChunk.from_array), got {type(chunk).__name__}"
            )
        q_start = self._check_state(state)
        if scene is not None and not isinstance(scene, ScenePoses):
            raise ControllerError(f"scene must be a ScenePoses or None, got {type(scene).__name__}")
        targets = chunk.to_targets(self.anchor(state))
        qd = np.asarray(state.qd, dtype=float)
        if qd.shape != q_start.shape:
            raise ControllerError(f"state.qd has shape {qd.shape}, expected {q_start.shape}, as state.q")
        # a non-finite velocity reading plans as from rest: no braking margin, never a failed plan
        return self.plan_targets(targets, q_start, chunk.gripper, scene, qd if np.all(np.isfinite(qd)) else None)

    def plan_targets(
        self,
        targets: np.ndarray,
        q_start: np.ndarray,
        gripper: np.ndarray,
        scene: ScenePoses | None = None,
        qd_start: np.ndarray | None = None,
    ) -> Plan:
        """Joint waypoints through world-frame EE ``targets`` (H, 2, 4, 4) from ``q_start``,
        the moving obstacles where ``scene`` measured them; ``qd_start``, the robot's
        velocity at the start, keeps the pairs it is closing on farther apart by what the
        retimer's start blend may carry it (``collision.py``, "Braking")."""
        cfg = self.config
        limits = self.robot.limits
        H = targets.shape[0]
        n_iter = cfg.max_iterations
        dt = 1.0 / (cfg.action_rate * n_iter)
        q = np.asarray(q_start, dtype=float)
        waypoints = np.empty((H + 1, self.robot.nq))
        waypoints[0] = q
        pos_err = np.zeros((H, 2))
        rot_err = np.zeros((H, 2))
        # per waypoint: reached, joint-limited, collision-limited, infeasible
        flags = np.zeros((H, 4), dtype=bool)
        tol_p, tol_r = cfg.position_tolerance, cfg.orientation_tolerance
        backend = self.backend
        backend.set_scene(scene)
        # plan from inside the limits: a measured q may sit a hair outside them
        backend.reset(np.clip(q, limits.lower, limits.upper), qd_start)
        if self.gaze is not None:
            # the working hands: weights w = softmax(reach / gaze_spread) of how far each
            # final target reaches forward (chassis x at chunk start), so a tucked or
            # retreating hand is not looked at and two working hands share the view
            base = base_pose(self.robot, q)
            reach = (np.linalg.inv(base) @ targets[-1])[:, 0, 3]
            w = np.exp((reach - reach.max()) / cfg.gaze_spread)
            w /= w.sum()
            # look past the hands, at what they work on: the hands stay in view and the
            # head does not turn into an arm that reaches beside it
            beyond = cfg.gaze_lead * base[:3, 0]
        for k in range(H):
            target = targets[k]
            if self.gaze is not None:
                backend.set_head_target(self.gaze.angles(backend.q, w @ target[:, :3, 3] + beyond))
            joint_limited = collision_limited = infeasible = False
            dp = dr = None
            for _ in range(n_iter):
                result = backend.step(target, dt)
                joint_limited |= result.joint_limited
                collision_limited |= result.collision_limited
                if result.infeasible:  # the configuration is unchanged
                    infeasible = True
                    break
                dp, dr = backend.pose_errors(target)
                if dp.max() < tol_p and dr.max() < tol_r:
                    break
            if dp is None:  # no feasible solve: the errors of the configuration held
                dp, dr = backend.pose_errors(target)
            pos_err[k], rot_err[k] = dp, dr
            flags[k] = (dp.max() < tol_p and dr.max() < tol_r, joint_limited, collision_limited, infeasible)
            waypoints[k + 1] = backend.q
        return Plan(
            joint_names=self.robot.joint_names,
            q=waypoints,
            gripper=np.asarray(gripper, dtype=np.int8),
            position_error=pos_err,
            rotation_error=rot_err,
            reached=flags[:, 0].copy(),
            joint_limited=flags[:, 1].copy(),
            collision_limited=flags[:, 2].copy(),
            infeasible=flags[:, 3].copy(),
        )
