"""Read the Pepsi scene's state (door, seal, handle, cans, grasps) from MuJoCo data.

Ids are resolved once per model (:func:`pepsi_ids`); :func:`pepsi_state` then
makes one pass over the active contacts and a few array reads, so it can run at
every monitored physics step. It reads ``mjData`` as the last
``mj_forward``/``mj_step`` left it.

What the stage predicates need, from physics only:

- grasps: the door's rule (:func:`~dele_wbc.tasks.grasp.held_between_pads`):
  a part is held by a gripper when both of its pads push on it with at least
  ``GRASP_FORCE`` from opposite sides (force-weighted normals within
  ``GRASP_MAX_ANGLE`` of opposed). The gripper's close bit plays no part;
- the target can *outside* the cabinet's interior: the can's world-aligned
  bounding box (exact for a tilted cylinder: half extent ``h |a_i| + r
  sqrt(1 - a_i^2)`` along world axis i, for the unit axis a) does not overlap
  :func:`~.scene.interior_box`;
- the can *touching nothing else*: no active contact between the target can
  and any geom but those of the named hand;
- the seal engaged: the door within
  :data:`~dele_wbc.tasks.articulated.seal.ENGAGED_ANGLE` of closed;
- a gripper *open*: its finger closure below ``OPEN_CLOSURE`` (the 66 mm can
  meets the pads at 17 mm of closure), and *off* the can: no contact of its
  hand geoms with the can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import DeleWbcError
from ...robot import RobotModel
from ..articulated.seal import seal_engaged
from ..contacts import active_contacts, equal_by_value
from ..grasp import PadLoad, held_between_pads
from ..safety import SAFE, SafetyIds, SafetyReading, safety_ids, safety_reading
from .config import CAN_HALF_HEIGHT, CAN_RADIUS, PepsiConfig
from .scene import CAN_NAMES, interior_box

__all__ = [
    "GRASP_FORCE",
    "GRASP_MAX_ANGLE",
    "OPEN_CLOSURE",
    "PepsiIds",
    "PepsiModelError",
    "PepsiState",
    "can_outside",
    "pepsi_ids",
    "pepsi_state",
]

GRASP_FORCE = 5.0
"""Least normal force of each pad on a held part [N] (the door's grasp threshold;
the gripper squeezes with 30 N per pad)."""
GRASP_MAX_ANGLE = math.radians(20.0)
"""Largest angle between the two pads' mean normals and exact opposition [rad]."""
OPEN_CLOSURE = 0.012
"""A gripper whose finger closure [m] is below this is open (stroke 45 mm; the can
is met at 17 mm)."""
SIDES = ("left", "right")


class PepsiModelError(DeleWbcError, LookupError):
    """A model lacks an element of the Pepsi scene or of the robot."""


@dataclass(frozen=True, eq=False)
class PepsiIds:
    """Addresses in one compiled model: the door, the cans, the robot's pads and hands."""

    hinge_qpos: int
    hinge_dof: int
    handle_site: int
    handle_geoms: frozenset[int]
    fridge_geoms: frozenset[int]
    can_bodies: tuple[int, ...]
    can_geoms: tuple[int, ...]
    pads: tuple[tuple[int, int], tuple[int, int]]
    hand_geoms: tuple[frozenset[int], frozenset[int]]
    robot_geoms: frozenset[int]
    gripper_qpos: tuple[int, int]
    interior: tuple[np.ndarray, np.ndarray]
    safety: SafetyIds


@dataclass(frozen=True, eq=False)
class PepsiState:
    """The task's state at one instant (what the stage predicates read).

    Attributes:
        door_angle: hinge angle [rad]; 0 closed, positive open (towards the robot).
        door_velocity: hinge angular velocity [rad/s].
        seal_engaged: the door sits on its seal (within 0.5 degree of closed).
        handle_held: ``(left, right)``: the pull bar held between that gripper's pads.
        can_held: ``(left, right)``: the target can held between that gripper's pads.
        can_touch: ``(left, right)``: a geom of that hand touches the target can.
        can_other_contact: the target can touches a geom that is not the right hand's.
        can_outside: the target can lies wholly outside the cabinet's interior.
        gripper_closure: ``(left, right)`` finger closure [m], 0 open.
        can_positions: (3, 3) world centres of the target, back and right cans [m].
        fridge_force: largest robot-fridge contact force, summed per geom pair [N].
        handle_pose: 4x4 world pose of ``pepsi_handle_site`` (x up the bar, z out of the door).
        safety: the shared unsafe rules' reading (:func:`~dele_wbc.tasks.safety.safety_reading`).
    """

    door_angle: float
    door_velocity: float
    seal_engaged: bool
    handle_held: tuple[bool, bool]
    can_held: tuple[bool, bool]
    can_touch: tuple[bool, bool]
    can_other_contact: bool
    can_outside: bool
    gripper_closure: tuple[float, float]
    can_positions: np.ndarray
    fridge_force: float
    handle_pose: np.ndarray
    safety: SafetyReading = SAFE

    __eq__ = equal_by_value

    def gripper_open(self, side: int) -> bool:
        """Whether gripper ``side`` (0 left, 1 right) is open (closure below ``OPEN_CLOSURE``)."""
        return self.gripper_closure[side] < OPEN_CLOSURE


def pepsi_ids(model: mujoco.MjModel, robot: RobotModel, config: PepsiConfig) -> PepsiIds:
    """Resolve the scene's and the robot's ids in ``model`` once.

    Raises:
        PepsiModelError: a fridge, can or robot element is missing.
    """

    def find(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise PepsiModelError(f"the model has no {kind.name[6:].lower()} {name!r}")
        return i

    def geoms(prefix: str) -> frozenset[int]:
        return frozenset(
            g
            for g in range(model.ngeom)
            if model.geom(g).name.startswith(prefix) or model.body(model.geom_bodyid[g]).name.startswith(prefix)
        )

    hinge = find(mujoco.mjtObj.mjOBJ_JOINT, "pepsi_door_hinge")
    gripper = [model.jnt_qposadr[find(mujoco.mjtObj.mjOBJ_JOINT, j)] for j in robot.gripper_joints]
    pads = tuple(tuple(find(mujoco.mjtObj.mjOBJ_GEOM, g) for g in robot.pad_geoms(s)) for s in SIDES)
    hands = tuple(frozenset(find(mujoco.mjtObj.mjOBJ_GEOM, g) for g in robot.hand_geoms(s)) for s in SIDES)
    return PepsiIds(
        hinge_qpos=int(model.jnt_qposadr[hinge]),
        hinge_dof=int(model.jnt_dofadr[hinge]),
        handle_site=find(mujoco.mjtObj.mjOBJ_SITE, "pepsi_handle_site"),
        handle_geoms=geoms("pepsi_handle"),
        fridge_geoms=geoms("pepsi_fridge") | geoms("pepsi_door") | geoms("pepsi_handle"),
        can_bodies=tuple(find(mujoco.mjtObj.mjOBJ_BODY, n) for n in CAN_NAMES),
        can_geoms=tuple(find(mujoco.mjtObj.mjOBJ_GEOM, f"{n}_body") for n in CAN_NAMES),
        pads=pads,
        hand_geoms=hands,
        robot_geoms=robot.geom_ids(model),
        gripper_qpos=(int(gripper[0]), int(gripper[1])),
        interior=interior_box(config),
        safety=safety_ids(model, robot),
    )


def can_outside(pos: np.ndarray, axis: np.ndarray, interior: tuple[np.ndarray, np.ndarray]) -> bool:
    """Whether a can (centre ``pos``, unit axis ``axis``) lies wholly outside the box
    ``interior`` = (low, high): its world-aligned bounding box does not overlap it."""
    a = np.abs(np.asarray(axis, float))
    half = CAN_HALF_HEIGHT * a + CAN_RADIUS * np.sqrt(np.clip(1.0 - a * a, 0.0, 1.0))
    lo, hi = interior
    return bool(np.any(pos + half <= lo) or np.any(pos - half >= hi))


def pepsi_state(model: mujoco.MjModel, data: mujoco.MjData, ids: PepsiIds) -> PepsiState:
    """The task's state in ``data`` (see the module docstring)."""
    target = ids.can_geoms[0]
    loads = {(s, k, p): PadLoad() for s in range(2) for k in ("handle", "can") for p in range(2)}
    can_touch = [False, False]
    other = False
    pair_force: dict[tuple[int, int], float] = {}
    for g1, g2, force, normal in active_contacts(model, data):  # normal from g1 into g2
        if target in (g1, g2):
            g, sign = (g2, -1.0) if g1 == target else (g1, 1.0)  # g: the other geom; normal from g into the can
            in_hand = [g in ids.hand_geoms[s] for s in range(2)]
            for s in range(2):
                can_touch[s] |= in_hand[s]
            if not in_hand[1]:
                other = True
            _add_pad(loads, ids, "can", g, sign * normal, force)
        if g1 in ids.handle_geoms or g2 in ids.handle_geoms:
            g, sign = (g2, -1.0) if g1 in ids.handle_geoms else (g1, 1.0)
            _add_pad(loads, ids, "handle", g, sign * normal, force)
        if (g1 in ids.robot_geoms and g2 in ids.fridge_geoms) or (g2 in ids.robot_geoms and g1 in ids.fridge_geoms):
            key = (min(g1, g2), max(g1, g2))
            pair_force[key] = pair_force.get(key, 0.0) + force

    def held(kind: str, s: int) -> bool:
        return held_between_pads(loads[(s, kind, 0)], loads[(s, kind, 1)], GRASP_FORCE, GRASP_MAX_ANGLE)

    positions = np.array([data.xpos[b] for b in ids.can_bodies])
    axis = data.xmat[ids.can_bodies[0]].reshape(3, 3)[:, 2]
    angle = float(data.qpos[ids.hinge_qpos])
    pose = np.eye(4)
    pose[:3, :3] = data.site_xmat[ids.handle_site].reshape(3, 3)
    pose[:3, 3] = data.site_xpos[ids.handle_site]
    return PepsiState(
        door_angle=angle,
        door_velocity=float(data.qvel[ids.hinge_dof]),
        seal_engaged=seal_engaged(angle),
        handle_held=(held("handle", 0), held("handle", 1)),
        can_held=(held("can", 0), held("can", 1)),
        can_touch=(can_touch[0], can_touch[1]),
        can_other_contact=other,
        can_outside=can_outside(positions[0], axis, ids.interior),
        gripper_closure=(float(data.qpos[ids.gripper_qpos[0]]), float(data.qpos[ids.gripper_qpos[1]])),
        can_positions=positions,
        fridge_force=max(pair_force.values(), default=0.0),
        handle_pose=pose,
        safety=safety_reading(model, data, ids.safety),
    )


def _add_pad(loads, ids: PepsiIds, kind: str, geom: int, normal: np.ndarray, force: float) -> None:
    """Credit a contact of ``geom`` (normal from the geom into the part) to its pad, if it is one."""
    for s in range(2):
        for p in range(2):
            if geom == ids.pads[s][p]:
                loads[(s, kind, p)].add(normal, force)
