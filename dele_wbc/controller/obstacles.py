"""The scene's geometry that the whole-body QP keeps the robot away from.

An ``Obstacle`` is a primitive geom (box, capsule, cylinder, sphere) of the
scene. A static one (``body`` None: walls, door frames) is fixed in the world
frame; a moving one (``body``: a door leaf, a lever, a can) is fixed in the frame
of that scene body, whose pose the controller takes from the measured scene at
the start of each plan (:class:`~dele_wbc.state.ScenePoses`) and holds for the
plan. The controller adds each obstacle to its kinematic model (a moving one on
a mocap body named after its scene body) and constrains every pair (robot geom
of the obstacle's ``groups``, or of ``ControllerConfig.obstacle_groups`` when it
names none; obstacle) like a self-collision pair:

    d_ij + n_ij^T J_i dq >= d_min.

What is meant to touch is left out: with ``hands_touch`` the geoms of both hands
(``RobotModel.hand_geoms``: pads and palm) are not paired with the obstacle (the
part a hand grasps, turns or pushes); every other robot geom keeps the margin.

``obstacles_from_model`` reads them from a scene's compiled model (primitive
geoms whose names start with given prefixes), so an environment can hand its
scene to the controller without describing it twice. ``rest_pose_obstacle``
takes a geom that moves (a door leaf) at the model's reference configuration,
as a static obstacle for the parts of the robot that should never push it there
(the chassis against a closed door: only the hands open it).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ConfigError
from ..state import ScenePoses

KINDS = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}
"""The primitive shapes an obstacle may take, by name, and their MuJoCo geom types."""
_KIND_OF_TYPE = {int(t): k for k, t in KINDS.items()}
_SIZES_USED = {"box": 3, "capsule": 2, "cylinder": 2, "sphere": 1}  # MuJoCo's geom_size entries per shape


@dataclass(frozen=True)
class Obstacle:
    """A primitive geom of the scene, static in the world or fixed to a moving scene body.

    Attributes:
        name: geom name in the controller's model (must not clash with the robot's).
        pos: (3,) centre [m], in the world frame, or in ``body``'s frame.
        size: (3,) MuJoCo's geom size: a box's half sizes; a capsule's or cylinder's
            radius and half length (third entry unused); a sphere's radius [m].
        quat: (4,) orientation, wxyz, in the same frame as ``pos``.
        groups: robot groups kept away from it; None: ``ControllerConfig.obstacle_groups``.
        kind: one of :data:`KINDS`.
        body: the scene body it moves with, or None for a static obstacle.
        hands_touch: the hands may touch it (their geoms are not paired with it).
    """

    name: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    groups: tuple[str, ...] | None = None
    kind: str = "box"
    body: str | None = None
    hands_touch: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError(f"Obstacle.name must be a non-empty string, got {self.name!r}")
        if self.kind not in KINDS:
            raise ConfigError(f"Obstacle {self.name!r}: kind must be one of {tuple(KINDS)}, got {self.kind!r}")
        if self.body is not None and (not isinstance(self.body, str) or not self.body):
            raise ConfigError(f"Obstacle {self.name!r}: body must be a non-empty string or None, got {self.body!r}")
        if not isinstance(self.hands_touch, bool):
            raise ConfigError(f"Obstacle {self.name!r}: hands_touch must be a bool, got {self.hands_touch!r}")
        for field, n in (("pos", 3), ("size", 3), ("quat", 4)):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ConfigError(f"Obstacle {self.name!r}: {field} must be {n} finite numbers, got {value!r}")
            object.__setattr__(self, field, tuple(float(v) for v in value))
        if min(self.size[: _SIZES_USED[self.kind]]) <= 0:
            raise ConfigError(f"Obstacle {self.name!r}: a {self.kind}'s sizes must be positive, got {self.size}")
        if self.groups is not None:
            if isinstance(self.groups, str) or not all(isinstance(g, str) for g in self.groups) or not self.groups:
                raise ConfigError(
                    f"Obstacle {self.name!r}: groups must be a non-empty tuple of group names "
                    f"or None, got {self.groups!r}"
                )
            object.__setattr__(self, "groups", tuple(self.groups))


def _quat(xmat: np.ndarray) -> tuple[float, ...]:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, xmat)
    return tuple(quat)


def obstacles_from_model(
    model: mujoco.MjModel, prefixes: tuple[str, ...], hand_contacts: tuple[str, ...] = ()
) -> tuple[Obstacle, ...]:
    """The primitive geoms of ``model`` whose names start with one of ``prefixes``.

    A geom welded to the world is a static obstacle at its place in the model's
    reference configuration; a geom of a body that moves (a joint between it and
    the world) is fixed to that body (``Obstacle.body``), at its pose in the body's
    frame. Geoms whose names start with one of ``hand_contacts`` are the parts the
    hands are meant to touch (``hands_touch``). Other shapes (meshes, planes) are
    left out.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    out = []
    for g in range(model.ngeom):
        name = model.geom(g).name
        kind = _KIND_OF_TYPE.get(int(model.geom_type[g]))
        if not name.startswith(prefixes) or kind is None:
            continue
        touch = bool(hand_contacts) and name.startswith(hand_contacts)
        b = model.geom_bodyid[g]
        if model.body_weldid[b] == 0:
            pos, quat, body = tuple(data.geom_xpos[g]), _quat(data.geom_xmat[g]), None
        else:
            pos, quat, body = tuple(model.geom_pos[g]), tuple(model.geom_quat[g]), model.body(b).name
        out.append(
            Obstacle(
                name=name, pos=pos, size=tuple(model.geom_size[g]), quat=quat, kind=kind, body=body, hands_touch=touch
            )
        )
    return tuple(out)


def rest_pose_obstacle(model: mujoco.MjModel, geom: str, name: str, groups: tuple[str, ...]) -> Obstacle:
    """The box geom ``geom`` where it is at the reference configuration ``qpos0``, as a static obstacle.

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
    return Obstacle(
        name=name,
        pos=tuple(data.geom_xpos[g]),
        size=tuple(model.geom_size[g]),
        quat=_quat(data.geom_xmat[g]),
        groups=tuple(groups),
    )


PARKED = (0.0, 0.0, -1000.0)
"""Where a moving obstacle waits while unmeasured or carried [m]: beyond any pair's reach."""


def set_scene_poses(model: mujoco.MjModel, data: mujoco.MjData, scene: ScenePoses | None) -> None:
    """Put the controller model's mocap bodies where ``scene`` measured them.

    A tracked body that ``scene`` does not name, or names as carried, is parked
    (:data:`PARKED`); with ``scene`` None every one is. ``data`` needs
    ``mj_kinematics`` afterwards.
    """
    data.mocap_pos[:] = PARKED
    data.mocap_quat[:] = (1.0, 0.0, 0.0, 0.0)
    if scene is None:
        return
    for name, pos, quat in zip(scene.bodies, scene.pos, scene.quat, strict=True):
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        mocap = model.body_mocapid[b] if b >= 0 else -1
        if mocap < 0 or name in scene.carried:
            continue
        data.mocap_pos[mocap] = pos
        data.mocap_quat[mocap] = quat


def tracked_bodies(obstacles: tuple[Obstacle, ...]) -> tuple[str, ...]:
    """The scene bodies the moving obstacles are fixed to, each once, in order."""
    return tuple(dict.fromkeys(o.body for o in obstacles if o.body is not None))


def add_obstacles(spec: mujoco.MjSpec, obstacles: tuple[Obstacle, ...]) -> None:
    """Add the obstacles to ``spec``: static ones to the world body, moving ones to one
    mocap body per scene body (named after it, so :func:`set_scene_poses` finds it).

    The controller's model is never simulated; the geoms keep the default contact
    bits because mink's collision limit drops pairs that could not collide.
    """
    mocap = {}
    for body in tracked_bodies(obstacles):
        mocap[body] = spec.worldbody.add_body()
        mocap[body].name = body
        mocap[body].mocap = True
        mocap[body].pos = list(PARKED)
    for obstacle in obstacles:
        parent = spec.worldbody if obstacle.body is None else mocap[obstacle.body]
        geom = parent.add_geom()
        geom.name = obstacle.name
        geom.type = KINDS[obstacle.kind]
        geom.pos = list(obstacle.pos)
        geom.size = list(obstacle.size)
        geom.quat = list(obstacle.quat)
        geom.rgba = [0.8, 0.2, 0.2, 0.2]
