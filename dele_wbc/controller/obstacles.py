"""Static obstacles the whole-body QP keeps the robot away from (walls, door frames).

An ``Obstacle`` is a box fixed in the world frame. The controller adds each one
to its kinematic model as a static geom and constrains every pair
(robot geom of the obstacle's ``groups``, or of ``ControllerConfig.obstacle_groups``
when it names none; obstacle) like a self-collision pair:

    d_ij + n_ij^T J_i dq >= d_min.

``obstacles_from_model`` reads them from a scene's compiled model (static box
geoms whose names start with given prefixes), so an environment can hand its
walls to the controller without describing them twice. ``rest_pose_obstacle``
takes a geom that moves (a door leaf) at the model's reference configuration,
for the parts of the robot that should never push it there (the chassis against
a closed door: only the hands open it).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class Obstacle:
    """A static box in the world frame.

    Attributes:
        name: geom name in the controller's model (must not clash with the robot's).
        pos: (3,) box centre [m].
        size: (3,) half sizes [m].
        quat: (4,) orientation, wxyz.
        groups: robot groups kept away from it; None: ``ControllerConfig.obstacle_groups``.
    """

    name: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    groups: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"Obstacle.name must be a non-empty string, got {self.name!r}")
        for field, n in (("pos", 3), ("size", 3), ("quat", 4)):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ConfigError(f"Obstacle {self.name!r}: {field} must be {n} finite numbers, got {value!r}")
            object.__setattr__(self, field, tuple(float(v) for v in value))
        if min(self.size) <= 0:
            raise ConfigError(f"Obstacle {self.name!r}: half sizes must be positive, got {self.size}")
        if self.groups is not None:
            if isinstance(self.groups, str) or not all(isinstance(g, str) for g in self.groups) or not self.groups:
                raise ConfigError(
                    f"Obstacle {self.name!r}: groups must be a non-empty tuple of group names "
                    f"or None, got {self.groups!r}"
                )
            object.__setattr__(self, "groups", tuple(self.groups))


def obstacles_from_model(model: mujoco.MjModel, prefixes: tuple[str, ...]) -> tuple[Obstacle, ...]:
    """Static box geoms of ``model`` whose names start with one of ``prefixes``."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    out = []
    for g in range(model.ngeom):
        name = model.geom(g).name
        if not name.startswith(prefixes) or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        if model.body_weldid[model.geom_bodyid[g]] != 0:  # moves with a joint: not static
            continue
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
        out.append(Obstacle(name=name, pos=tuple(data.geom_xpos[g]), size=tuple(model.geom_size[g]), quat=tuple(quat)))
    return tuple(out)


def rest_pose_obstacle(model: mujoco.MjModel, geom: str, name: str, groups: tuple[str, ...]) -> Obstacle:
    """The box geom ``geom`` where it is at the reference configuration ``qpos0``, as an obstacle.

    For a part that moves (a door leaf, a drawer front) but that some of the robot
    should treat as a wall where it rests: ``groups`` are those robot groups.

    Raises:
        ConfigError: ``geom`` is absent or not a box.
    """
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
    if g < 0 or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
        raise ConfigError(f"rest_pose_obstacle: {geom!r} is not a box geom of the model")
    data = mujoco.MjData(model)  # qpos = qpos0
    mujoco.mj_kinematics(model, data)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, data.geom_xmat[g])
    return Obstacle(
        name=name, pos=tuple(data.geom_xpos[g]), size=tuple(model.geom_size[g]), quat=tuple(quat), groups=tuple(groups)
    )


def add_obstacles(spec: mujoco.MjSpec, obstacles: tuple[Obstacle, ...]) -> None:
    """Add the obstacles to ``spec``'s world body as static geoms.

    The controller's model is never simulated; the geoms keep the default contact
    bits because mink's collision limit drops pairs that could not collide.
    """
    for obstacle in obstacles:
        geom = spec.worldbody.add_geom()
        geom.name = obstacle.name
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.pos = list(obstacle.pos)
        geom.size = list(obstacle.size)
        geom.quat = list(obstacle.quat)
        geom.rgba = [0.8, 0.2, 0.2, 0.2]
