"""Configuration of the whole-body controller."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import ConfigError

BACKENDS = ("mink", "placo")
SOLVERS = ("daqp", "osqp", "proxqp")


@dataclass(frozen=True)
class ControllerConfig:
    """Weights, limits and stopping rule of the per-waypoint QP (DESIGN section 6).

    Costs follow mink's convention: a task's residual is multiplied by its cost, so
    the QP minimises ``sum_i ||cost_i * (J_i dq - e_i)||^2``.

    Attributes:
        position_cost: EE position task cost [1/m].
        orientation_cost: EE orientation task cost [1/rad].
        posture_cost: per-group cost of the posture task towards the home posture;
            torso and chassis stiffer than the arms.
        chassis_damping: cost on chassis motion per step, so the arms move first and
            the base only when the arms cannot reach.
        damping: Levenberg-Marquardt damping added to every dof.
        gaze: point the head camera at the working hands: the head's posture
            target follows the mean of both hands' targets, step by step, weighted
            ``w = softmax(x / gaze_spread)`` by how far each hand's final target
            reaches forward (``x``, chunk-start chassis frame), looking
            ``gaze_lead`` beyond it along the chassis x axis.
        gaze_lead: how far beyond the hands the head looks [m].
        gaze_spread: how much farther forward one hand must reach to take the
            view to itself [m] (0.1: 10 cm farther gives it 73 % of the weight).
        gaze_cost: posture cost of the head joints while gazing.
        collision_avoidance: keep the robot's self-collision pairs apart.
        collision_margin: minimum distance kept between collision pairs [m].
        collision_detection: distance below which a pair is constrained [m].
        obstacles: static boxes in the world (``Obstacle``, e.g. a wall) that the
            geoms of ``obstacle_groups`` keep ``collision_margin`` away from.
        obstacle_groups: robot groups checked against the obstacles.
        max_iterations: QP solves per waypoint at most.
        position_tolerance, orientation_tolerance: a waypoint counts as reached when
            both arms are within these [m, rad]; iteration stops there.
        solver: QP solver (daqp by default, called directly; osqp or proxqp through
            qpsolvers, where installed: the project installs daqp and osqp).
        action_rate: policy steps per second; a waypoint may move each joint at most
            ``velocity_limit / action_rate``.
    """

    position_cost: float = 1.0
    orientation_cost: float = 0.3
    posture_cost: dict[str, float] = field(
        default_factory=lambda: {
            "chassis": 0.0,
            "torso": 0.05,
            "head": 0.05,
            "arm_left": 0.005,
            "arm_right": 0.005,
        }
    )
    chassis_damping: float = 0.3
    damping: float = 1e-4
    gaze: bool = False
    gaze_cost: float = 0.3
    gaze_lead: float = 0.3
    gaze_spread: float = 0.1
    collision_avoidance: bool = True
    collision_margin: float = 0.02
    collision_detection: float = 0.08
    obstacles: tuple = ()
    obstacle_groups: tuple[str, ...] = ("chassis", "torso", "head", "arm_left", "arm_right")
    max_iterations: int = 3
    position_tolerance: float = 1e-3
    orientation_tolerance: float = float(np.radians(0.5))
    solver: str = "daqp"
    action_rate: float = 30.0

    def __post_init__(self) -> None:
        positive = (
            "position_cost",
            "orientation_cost",
            "action_rate",
            "position_tolerance",
            "gaze_cost",
            "orientation_tolerance",
            "collision_detection",
            "gaze_spread",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"ControllerConfig.{name} must be a positive number, got {value!r}")
        for name in ("chassis_damping", "damping", "collision_margin"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value >= 0):
                raise ConfigError(f"ControllerConfig.{name} must be a non-negative number, got {value!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise ConfigError(f"ControllerConfig.max_iterations must be an int >= 1, got {self.max_iterations!r}")
        if self.solver not in SOLVERS:
            raise ConfigError(f"ControllerConfig.solver must be one of {SOLVERS}, got {self.solver!r}")
        import qpsolvers

        if self.solver not in qpsolvers.available_solvers:
            # fail here, not inside the control loop on the first solve
            raise ConfigError(
                f"ControllerConfig.solver {self.solver!r} is not installed; available: {qpsolvers.available_solvers}"
            )
        if self.collision_detection <= self.collision_margin:
            raise ConfigError("ControllerConfig.collision_detection must exceed collision_margin")
        from .obstacles import Obstacle

        if not all(isinstance(o, Obstacle) for o in self.obstacles):
            raise ConfigError("ControllerConfig.obstacles must hold Obstacle records")
        known_groups = {"chassis", "torso", "head", "arm_left", "arm_right"}
        bad_groups = set(self.obstacle_groups) - known_groups
        if bad_groups:
            raise ConfigError(f"ControllerConfig.obstacle_groups has unknown groups {sorted(bad_groups)}")
        for o in self.obstacles:
            if o.groups is not None and set(o.groups) - known_groups:
                raise ConfigError(
                    f"ControllerConfig.obstacles: obstacle {o.name!r} has unknown groups "
                    f"{sorted(set(o.groups) - known_groups)}"
                )
        unknown = set(self.posture_cost) - {"chassis", "torso", "head", "arm_left", "arm_right"}
        if unknown:
            raise ConfigError(f"ControllerConfig.posture_cost has unknown groups {sorted(unknown)}")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
