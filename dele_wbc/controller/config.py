"""Configuration of the whole-body controller.

Every field is checked on construction (:mod:`dele_wbc._fields`): a bad one raises
``ConfigError`` naming ``ControllerConfig.field = value`` and what it allows. Body
groups are the robot model's ``CONTROLLED_GROUPS``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .._fields import Choice, Flag, InstanceOf, Integer, MappingOf, Real, TupleOf, check_fields, checked, fail
from ..robot.model import CONTROLLED_GROUPS
from .obstacles import Obstacle

BACKENDS = ("mink", "placo")
SOLVERS = ("daqp", "osqp", "proxqp")
POSITIVE = Real(0.0, open_low=True)
NON_NEGATIVE = Real(0.0)


@dataclass(frozen=True)
class ControllerConfig:
    """Weights, limits and stopping rule of the per-waypoint QP (docs/how_it_works.md).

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
        collision_recovery: how far a pair found inside the margin (pressed there by the
            physics) must move apart per solve, at most [m]; 0 (mink's row) holds it
            where it is.
        collision_braking: the braking margin's allowance for the retimer's start blend,
            its duration as a multiple of the shortest (``collision.py``, "Braking"); 0
            turns the braking margin off.
        obstacles: the scene's geoms (``Obstacle``: a wall, a door leaf that moves)
            that the geoms of ``obstacle_groups`` keep ``collision_margin`` away from.
        obstacle_groups: robot groups checked against the obstacles (among
            ``CONTROLLED_GROUPS``, as are ``posture_cost``'s keys).
        max_iterations: QP solves per waypoint at most.
        position_tolerance, orientation_tolerance: a waypoint counts as reached when
            both arms are within these [m, rad]; iteration stops there.
        solver: QP solver (daqp by default, called directly; osqp or proxqp through
            qpsolvers, where installed: the project installs daqp and osqp).
        action_rate: policy steps per second; a waypoint may move each joint at most
            ``velocity_limit / action_rate``.
    """

    position_cost: float = checked(POSITIVE, 1.0)
    orientation_cost: float = checked(POSITIVE, 0.3)
    posture_cost: dict[str, float] = checked(
        MappingOf(CONTROLLED_GROUPS, NON_NEGATIVE),
        default_factory=lambda: {
            "chassis": 0.0,
            "torso": 0.05,
            "head": 0.05,
            "arm_left": 0.005,
            "arm_right": 0.005,
        },
    )
    chassis_damping: float = checked(NON_NEGATIVE, 0.3)
    damping: float = checked(NON_NEGATIVE, 1e-4)
    gaze: bool = checked(Flag(), False)
    gaze_cost: float = checked(POSITIVE, 0.3)
    gaze_lead: float = checked(Real(), 0.3)
    gaze_spread: float = checked(POSITIVE, 0.1)
    collision_avoidance: bool = checked(Flag(), True)
    collision_margin: float = checked(NON_NEGATIVE, 0.02)
    collision_detection: float = checked(POSITIVE, 0.08)
    collision_recovery: float = checked(NON_NEGATIVE, 5e-4)
    collision_braking: float = checked(NON_NEGATIVE, 2.0)
    obstacles: tuple = checked(TupleOf(InstanceOf(Obstacle)), ())
    obstacle_groups: tuple[str, ...] = checked(TupleOf(Choice(CONTROLLED_GROUPS)), CONTROLLED_GROUPS)
    max_iterations: int = checked(Integer(1), 3)
    position_tolerance: float = checked(POSITIVE, 1e-3)
    orientation_tolerance: float = checked(POSITIVE, float(np.radians(0.5)))
    solver: str = checked(Choice(SOLVERS), "daqp")
    action_rate: float = checked(POSITIVE, 30.0)

    def __post_init__(self) -> None:
        check_fields(self)
        import qpsolvers

        if self.solver not in qpsolvers.available_solvers:
            # fail here, not inside the control loop on the first solve
            raise fail(
                "ControllerConfig.solver", self.solver, f"is not installed; available: {qpsolvers.available_solvers}"
            )
        if self.collision_detection <= self.collision_margin:
            raise fail(
                "ControllerConfig.collision_detection",
                self.collision_detection,
                f"must exceed collision_margin = {self.collision_margin!r}",
            )
        for o in self.obstacles:
            if o.groups is not None and set(o.groups) - set(CONTROLLED_GROUPS):
                raise fail(
                    "ControllerConfig.obstacles",
                    self.obstacles,
                    f"holds obstacle {o.name!r} with unknown groups {sorted(set(o.groups) - set(CONTROLLED_GROUPS))}; "
                    f"known: {CONTROLLED_GROUPS}",
                )

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
