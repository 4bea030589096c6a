"""Read the microwave scene's state (door, catch, button, package, grasps) from MuJoCo data.

Ids are resolved once per model (:func:`microwave_ids`); :func:`microwave_state`
then makes one pass over the active contacts and a few array reads, so it can
run at every monitored physics step. ``heating`` is the appliance's own state
(:mod:`.appliance`), passed in by the caller.

What the stage predicates need, from physics only:

- grasps: the door's rule (:func:`~dele_wbc.tasks.grasp.held_between_pads`):
  held when both pads of one gripper push on the part with at least
  ``GRASP_FORCE`` from opposite sides (normals within ``GRASP_MAX_ANGLE`` of
  opposed); the close bit plays no part;
- the package *lifted*: its lowest corner at least ``LIFT_HEIGHT`` above the
  counter's top and no contact between the package and the counter;
- the package *wholly inside the cavity*: all eight corners of its box inside
  :data:`~.scene.CAVITY` (in the cabinet frame);
- *released*: no robot geom touches the package;
- the catch *engaged* (:func:`~dele_wbc.tasks.articulated.catch.catch_engaged`):
  the strike, ``door_angle * strike_radius`` from its closed place, has not
  cleared the plunger, and the plunger stands in its path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import DeleWbcError
from ...robot import RobotModel
from ..articulated.catch import CatchParams, catch_engaged
from ..contacts import active_contacts, equal_by_value, geoms_with_prefix
from ..grasp import PadLoad, held_between_pads
from ..safety import SAFE, SafetyIds, SafetyReading, safety_ids, safety_reading
from .config import MicrowaveConfig
from .scene import CAVITY, PACKAGE_HALF, catch_params

__all__ = [
    "GRASP_FORCE",
    "GRASP_MAX_ANGLE",
    "LIFT_HEIGHT",
    "MicrowaveIds",
    "MicrowaveModelError",
    "MicrowaveState",
    "box_corners",
    "microwave_ids",
    "microwave_state",
    "package_inside",
]

GRASP_FORCE = 5.0
"""Least normal force of each pad on a held part [N] (the door's threshold; 30 N per pad squeeze)."""
GRASP_MAX_ANGLE = math.radians(20.0)
"""Largest angle between the pads' mean normals and exact opposition [rad]."""
LIFT_HEIGHT = 0.01
"""How far the package's lowest corner must be above the counter to count as lifted [m]."""
SIDES = ("left", "right")
_SIGNS = np.array([(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


class MicrowaveModelError(DeleWbcError, LookupError):
    """A model lacks an element of the microwave scene or of the robot."""


@dataclass(frozen=True)
class MicrowaveIds:
    """Addresses in one compiled model, and the scene's fixed figures."""

    hinge_qpos: int
    hinge_dof: int
    plunger_qpos: int
    button_qpos: int
    turntable_dof: int
    cabinet_body: int
    package_body: int
    package_geom: int
    grip_site: int
    button_body: int
    grip_geoms: frozenset[int]
    microwave_geoms: frozenset[int]
    counter_geom: int
    pads: tuple[tuple[int, int], tuple[int, int]]
    hand_geoms: tuple[frozenset[int], frozenset[int]]
    robot_geoms: frozenset[int]
    gripper_qpos: tuple[int, int]
    strike_radius: float
    counter_height: float
    catch: CatchParams
    safety: SafetyIds


@dataclass(frozen=True, eq=False)
class MicrowaveState:
    """The task's state at one instant (what the stage predicates read).

    Attributes:
        door_angle: hinge angle [rad]; 0 closed, positive open (towards the robot).
        door_velocity: [rad/s].
        plunger_travel: the catch plunger pushed back [m], 0 out.
        catch_engaged: the catch holds the door shut.
        button_travel: the start button pressed in [m], 0 at rest.
        heating: the appliance's heating state.
        turntable_speed: [rad/s].
        package_pose: 4x4 world pose of the package's box (x its 150 mm side, z up when standing).
        package_inside: all of the package's corners inside the cavity.
        package_lifted: lowest corner ``LIFT_HEIGHT`` above the counter, not touching it.
        package_held: ``(left, right)``: held between that gripper's pads.
        package_touched: some robot geom touches the package.
        grip_held: ``(left, right)``: the door's grip lip held between that gripper's pads.
        gripper_closure: ``(left, right)`` finger closure [m], 0 open.
        robot_force: largest robot-scene contact force, summed per geom pair [N].
        grip_pose: 4x4 world pose of ``microwave_grip_site`` (x into the door, y across the lip).
        button_pos: world position of the button cap's face centre [m].
        safety: the shared unsafe rules' reading (:func:`~dele_wbc.tasks.safety.safety_reading`).
    """

    door_angle: float
    door_velocity: float
    plunger_travel: float
    catch_engaged: bool
    button_travel: float
    heating: bool
    turntable_speed: float
    package_pose: np.ndarray
    package_inside: bool
    package_lifted: bool
    package_held: tuple[bool, bool]
    package_touched: bool
    grip_held: tuple[bool, bool]
    gripper_closure: tuple[float, float]
    robot_force: float
    grip_pose: np.ndarray
    button_pos: np.ndarray
    safety: SafetyReading = SAFE

    __eq__ = equal_by_value  # arrays compare by value (gymnasium's determinism check)


def microwave_ids(model: mujoco.MjModel, robot: RobotModel, config: MicrowaveConfig) -> MicrowaveIds:
    """Resolve the scene's and the robot's ids in ``model`` once.

    Raises:
        MicrowaveModelError: a microwave or robot element is missing.
    """

    def find(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise MicrowaveModelError(f"the model has no {kind.name[6:].lower()} {name!r}")
        return i

    J, B, G = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM
    hinge = find(J, "microwave_door_hinge")
    strike = find(G, "microwave_catch_strike")
    gripper = [model.jnt_qposadr[find(J, j)] for j in robot.gripper_joints]
    return MicrowaveIds(
        hinge_qpos=int(model.jnt_qposadr[hinge]),
        hinge_dof=int(model.jnt_dofadr[hinge]),
        plunger_qpos=int(model.jnt_qposadr[find(J, "microwave_catch_plunger")]),
        button_qpos=int(model.jnt_qposadr[find(J, "microwave_button_slide")]),
        turntable_dof=int(model.jnt_dofadr[find(J, "microwave_turntable_hinge")]),
        cabinet_body=find(B, "microwave_cabinet"),
        package_body=find(B, "microwave_package"),
        package_geom=find(G, "microwave_package_box"),
        grip_site=find(mujoco.mjtObj.mjOBJ_SITE, "microwave_grip_site"),
        button_body=find(B, "microwave_button"),
        grip_geoms=frozenset({find(G, "microwave_grip_lip")}),
        microwave_geoms=geoms_with_prefix(model, "microwave_"),
        counter_geom=find(G, "microwave_counter"),
        pads=tuple(tuple(find(G, g) for g in robot.pad_geoms(s)) for s in SIDES),
        hand_geoms=tuple(frozenset(find(G, g) for g in robot.hand_geoms(s)) for s in SIDES),
        robot_geoms=robot.geom_ids(model),
        gripper_qpos=(int(gripper[0]), int(gripper[1])),
        # the strike's distance from the hinge axis (the door body's origin lies on it)
        strike_radius=float(np.hypot(*model.geom_pos[strike][:2])),
        counter_height=float(config.counter_height),
        catch=catch_params(config),
        safety=safety_ids(model, robot),
    )


def box_corners(pose: np.ndarray, half=PACKAGE_HALF) -> np.ndarray:
    """(8, 3) corners of a box with half sizes ``half`` at the 4x4 ``pose``."""
    return pose[:3, 3] + (_SIGNS * np.asarray(half)) @ pose[:3, :3].T


def package_inside(corners_in_cabinet: np.ndarray) -> bool:
    """Whether all the corners (in the cabinet frame) lie inside :data:`~.scene.CAVITY`."""
    lo = np.array([iv[0] for iv in CAVITY])
    hi = np.array([iv[1] for iv in CAVITY])
    return bool(np.all((corners_in_cabinet > lo) & (corners_in_cabinet < hi)))


def microwave_state(model: mujoco.MjModel, data: mujoco.MjData, ids: MicrowaveIds, heating: bool) -> MicrowaveState:
    """The task's state in ``data`` (see the module docstring); ``heating`` from the appliance."""
    pkg = ids.package_geom
    loads = {(s, k, p): PadLoad() for s in range(2) for k in ("package", "grip") for p in range(2)}
    touched = on_counter = False
    pair_force: dict[tuple[int, int], float] = {}
    for g1, g2, force, normal in active_contacts(model, data):  # normal from g1 into g2
        if pkg in (g1, g2):
            g, sign = (g2, -1.0) if g1 == pkg else (g1, 1.0)  # normal from g into the package
            touched |= g in ids.robot_geoms
            on_counter |= g == ids.counter_geom
            _add_pad(loads, ids, "package", g, sign * normal, force)
        if g1 in ids.grip_geoms or g2 in ids.grip_geoms:
            g, sign = (g2, -1.0) if g1 in ids.grip_geoms else (g1, 1.0)
            _add_pad(loads, ids, "grip", g, sign * normal, force)
        for r, o in ((g1, g2), (g2, g1)):
            if r in ids.robot_geoms and o in ids.microwave_geoms:
                key = (r, o)
                pair_force[key] = pair_force.get(key, 0.0) + force

    def held(kind: str, s: int) -> bool:
        return held_between_pads(loads[(s, kind, 0)], loads[(s, kind, 1)], GRASP_FORCE, GRASP_MAX_ANGLE)

    pose = np.eye(4)
    pose[:3, :3] = data.xmat[ids.package_body].reshape(3, 3)
    pose[:3, 3] = data.xpos[ids.package_body]
    corners = box_corners(pose)
    cab = data.xpos[ids.cabinet_body]  # the cabinet's axes are the world's
    angle = float(data.qpos[ids.hinge_qpos])
    plunger = float(data.qpos[ids.plunger_qpos])
    grip = np.eye(4)
    grip[:3, :3] = data.site_xmat[ids.grip_site].reshape(3, 3)
    grip[:3, 3] = data.site_xpos[ids.grip_site]
    return MicrowaveState(
        door_angle=angle,
        door_velocity=float(data.qvel[ids.hinge_dof]),
        plunger_travel=plunger,
        catch_engaged=catch_engaged(plunger, angle * ids.strike_radius, ids.catch),
        button_travel=float(data.qpos[ids.button_qpos]),
        heating=bool(heating),
        turntable_speed=float(data.qvel[ids.turntable_dof]),
        package_pose=pose,
        package_inside=package_inside(corners - cab),
        package_lifted=bool(corners[:, 2].min() >= ids.counter_height + LIFT_HEIGHT and not on_counter),
        package_held=(held("package", 0), held("package", 1)),
        package_touched=touched,
        grip_held=(held("grip", 0), held("grip", 1)),
        gripper_closure=(float(data.qpos[ids.gripper_qpos[0]]), float(data.qpos[ids.gripper_qpos[1]])),
        robot_force=max(pair_force.values(), default=0.0),
        grip_pose=grip,
        button_pos=np.array(data.xpos[ids.button_body]),
        safety=safety_reading(model, data, ids.safety),
    )


def _add_pad(loads, ids: MicrowaveIds, kind: str, geom: int, normal: np.ndarray, force: float) -> None:
    """Credit a contact of ``geom`` (normal from the geom into the part) to its pad, if it is one."""
    for s in range(2):
        for p in range(2):
            if geom == ids.pads[s][p]:
                loads[(s, kind, p)].add(normal, force)
