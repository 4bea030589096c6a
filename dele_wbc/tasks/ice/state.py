"""Read the add-ice scene's state (lid, scoop, cup, ice, grasps) from MuJoCo data.

Ids are resolved once per model (:func:`ice_ids`); :func:`ice_state` then makes
one pass over the contacts (forces only for those a robot, scoop, cup or lid
geom takes part in) and a few array reads, so it can run at every monitored
physics step with the cubes in the scene.

What the stage predicates need, from physics only:

- grasps: the shared rule (:func:`~dele_wbc.tasks.grasp.held_between_pads`):
  held when both pads of one gripper push on the part with at least
  ``GRASP_FORCE`` from opposite sides (normals within ``GRASP_MAX_ANGLE`` of
  opposed): the scoop by its handle, the cup by its walls, the lid by its bar;
- *lifted* (the scoop, the cup): its origin (under its floor) at least
  ``LIFT_HEIGHT`` above the counter's top and no contact with the counter;
- the cubes *in the bowl*: centres inside the bowl's walls, above its floor and
  below the side walls' tops (in the scoop's frame); *above the rim*: also
  higher than the bin's rim;
- the cubes *in the cup*: centres inside its walls, above its floor, below its
  rim (in the cup's frame);
- the cubes *spilled*: in none of the bin, the bowl and the cup, and lower than
  one cube's edge above the counter's top (lying on the counter, or on the floor);
- the lid's *stop torque*: the moment its open stop (the hinge's upper limit)
  bears, from the limit's constraint force;
- the cubes are not free objects of the shared rules (:mod:`~dele_wbc.tasks.safety`):
  a cube may lie anywhere lower than it started; the spill count is their rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from ...errors import DeleWbcError
from ...robot import RobotModel
from ..contacts import active_contacts, equal_by_value, geoms_with_prefix, watched_pairs
from ..grasp import PadLoad, held_between_pads
from ..safety import SAFE, SafetyIds, SafetyReading, safety_ids, safety_reading
from .config import IceConfig
from .scene import (
    BIN_INNER,
    BIN_OUTER,
    BIN_WALL,
    BOWL_INNER,
    BOWL_SIDE,
    BOWL_WALL,
    CUBE_COUNT,
    CUP_INNER,
    LID_STOP,
    bin_origin,
    cube_name,
)

__all__ = [
    "GRASP_FORCE",
    "GRASP_MAX_ANGLE",
    "LIFT_HEIGHT",
    "IceIds",
    "IceModelError",
    "IceState",
    "cube_counts",
    "ice_ids",
    "ice_state",
    "tilt_of",
]

GRASP_FORCE = 5.0
"""Least normal force of each pad on a held part [N] (every task's threshold; 30 N per pad squeeze)."""
GRASP_MAX_ANGLE = math.radians(20.0)
"""Largest angle between the pads' mean normals and exact opposition [rad]."""
LIFT_HEIGHT = 0.01
"""How far the scoop's or the cup's origin must be above the counter to count as lifted [m]."""
SIDES = ("left", "right")
PARTS = ("scoop", "cup", "bar")


class IceModelError(DeleWbcError, LookupError):
    """A model lacks an element of the ice scene or of the robot."""


@dataclass(frozen=True, eq=False)
class IceIds:
    """Addresses in one compiled model, and the scene's fixed figures."""

    lid_joint: int
    lid_qpos: int
    lid_dof: int
    scoop_body: int
    cup_body: int
    cube_bodies: np.ndarray
    part_geoms: dict[str, frozenset[int]]
    scoop_geoms: frozenset[int]
    cup_geoms: frozenset[int]
    lid_geoms: frozenset[int]
    ice_geoms: frozenset[int]
    counter_geom: int
    pads: tuple[tuple[int, int], tuple[int, int]]
    robot_geoms: frozenset[int]
    gripper_qpos: tuple[int, int]
    counter_height: float
    cube_size: float
    rim_height: float
    bin_inner: tuple[tuple[float, float], tuple[float, float]]
    scoop_start: np.ndarray
    safety: SafetyIds
    watched: np.ndarray
    """``(ngeom, ngeom)`` bool: the pairs a stage reads (robot on a part, scoop or cup on the counter)."""


@dataclass(frozen=True, eq=False)
class IceState:
    """The task's state at one instant (what the stage predicates read).

    Attributes:
        lid_angle: the lid's hinge angle [rad]; 0 shut, positive open.
        lid_velocity: [rad/s].
        lid_stop_torque: the moment the lid's open stop bears [N m], 0 off it.
        lid_bar_held: ``(left, right)``: the lid's bar held between that gripper's pads.
        lid_touched: some robot geom touches the lid.
        scoop_pose: 4x4 world pose of the scoop (origin under its bowl's floor, x to the lip, z up).
        scoop_held: ``(left, right)``: the scoop's handle held between that gripper's pads.
        scoop_lifted: the scoop ``LIFT_HEIGHT`` above the counter, not touching it.
        scoop_touched: some robot geom touches the scoop.
        scoop_on_counter: the scoop touches the counter.
        scoop_offset: the scoop's horizontal distance from where it started [m].
        scoop_tilt: angle of the scoop's z from the world's up [rad].
        cup_pose: 4x4 world pose of the cup (origin at its bottom's centre, z up).
        cup_held: ``(left, right)``: the cup held between that gripper's pads.
        cup_lifted: the cup ``LIFT_HEIGHT`` above the counter, not touching it.
        cup_touched: some robot geom touches the cup.
        cup_on_counter: the cup touches the counter.
        cup_tilt: angle of the cup's axis from the world's up [rad].
        cup_fall_speed: the cup's downward speed [m/s] (0 when rising).
        cubes_in_bowl: cubes inside the bowl's volume and above the bin's rim.
        cubes_in_cup: cubes inside the cup's volume.
        cubes_spilled: cubes on the counter or the floor, outside the bin, bowl and cup.
        gripper_closure: ``(left, right)`` finger closure [m], 0 open.
        robot_force: largest robot-scene contact force, summed per geom pair [N].
        safety: the shared unsafe rules' reading (:func:`~dele_wbc.tasks.safety.safety_reading`).
    """

    lid_angle: float
    lid_velocity: float
    lid_stop_torque: float
    lid_bar_held: tuple[bool, bool]
    lid_touched: bool
    scoop_pose: np.ndarray
    scoop_held: tuple[bool, bool]
    scoop_lifted: bool
    scoop_touched: bool
    scoop_on_counter: bool
    scoop_offset: float
    scoop_tilt: float
    cup_pose: np.ndarray
    cup_held: tuple[bool, bool]
    cup_lifted: bool
    cup_touched: bool
    cup_on_counter: bool
    cup_tilt: float
    cup_fall_speed: float
    cubes_in_bowl: int
    cubes_in_cup: int
    cubes_spilled: int
    gripper_closure: tuple[float, float]
    robot_force: float
    safety: SafetyReading = SAFE

    __eq__ = equal_by_value  # arrays compare by value (gymnasium's determinism check)


def ice_ids(model: mujoco.MjModel, robot: RobotModel, config: IceConfig) -> IceIds:
    """Resolve the scene's and the robot's ids in ``model`` once.

    Raises:
        IceModelError: an ice or robot element is missing.
    """

    def find(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise IceModelError(f"the model has no {kind.name[6:].lower()} {name!r}")
        return i

    J, B, G = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM
    lid = find(J, "ice_lid_hinge")
    cubes = np.array([find(B, cube_name(i)) for i in range(CUBE_COUNT)], dtype=int)
    gripper = [model.jnt_qposadr[find(J, j)] for j in robot.gripper_joints]
    scoop, cup = find(B, "ice_scoop"), find(B, "ice_cup")
    scoop_geoms = frozenset(int(g) for g in np.flatnonzero(model.geom_bodyid == scoop))
    cup_geoms = frozenset(int(g) for g in np.flatnonzero(model.geom_bodyid == cup))
    origin = bin_origin(config)
    inner_x = (float(origin[0] + BIN_WALL), float(origin[0] + BIN_WALL + BIN_INNER[0]))
    inner_y = (float(origin[1] - BIN_INNER[1] / 2), float(origin[1] + BIN_INNER[1] / 2))
    shared = safety_ids(model, robot)
    robot_geoms, ice_geoms, counter = robot.geom_ids(model), geoms_with_prefix(model, "ice_"), find(G, "ice_counter")
    cube_set = {int(b) for b in cubes}
    start = np.eye(4)
    adr = model.jnt_qposadr[model.body_jntadr[scoop]]
    start[:3, 3] = model.qpos0[adr : adr + 3]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.qpos0[adr + 3 : adr + 7])
    start[:3, :3] = rot.reshape(3, 3)
    return IceIds(
        lid_joint=lid,
        lid_qpos=int(model.jnt_qposadr[lid]),
        lid_dof=int(model.jnt_dofadr[lid]),
        scoop_body=scoop,
        cup_body=cup,
        cube_bodies=cubes,
        part_geoms={
            "scoop": frozenset({find(G, "ice_scoop_handle")}),
            "cup": cup_geoms,
            "bar": frozenset({find(G, "ice_lid_bar")}),
        },
        scoop_geoms=scoop_geoms,
        cup_geoms=cup_geoms,
        lid_geoms=geoms_with_prefix(model, "ice_lid"),
        ice_geoms=ice_geoms,
        counter_geom=counter,
        pads=tuple(tuple(find(G, g) for g in robot.pad_geoms(s)) for s in SIDES),
        robot_geoms=robot_geoms,
        gripper_qpos=(int(gripper[0]), int(gripper[1])),
        counter_height=float(config.counter_height),
        cube_size=float(config.cube_size),
        rim_height=float(origin[2] + BIN_OUTER[2]),
        bin_inner=(inner_x, inner_y),
        scoop_start=start,
        # the cubes are the spill rule's, not the shared free-object rules'
        safety=replace(shared, objects=tuple(o for o in shared.objects if o.body not in cube_set)),
        watched=watched_pairs(model, (robot_geoms, ice_geoms), (scoop_geoms | cup_geoms, (counter,))),
    )


def tilt_of(rotation: np.ndarray) -> float:
    """Angle [rad] between a frame's z axis (the 3x3 ``rotation``'s last column) and the world's up."""
    return math.acos(float(np.clip(rotation[2, 2], -1.0, 1.0)))


def _pose(data: mujoco.MjData, body: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.xmat[body].reshape(3, 3)
    T[:3, 3] = data.xpos[body]
    return T


def _in_box(local: np.ndarray, half_x: float, half_y: float, z_lo: float, z_hi: float) -> np.ndarray:
    return (np.abs(local[:, 0]) < half_x) & (np.abs(local[:, 1]) < half_y) & (local[:, 2] > z_lo) & (local[:, 2] < z_hi)


def cube_counts(centres: np.ndarray, scoop: np.ndarray, cup: np.ndarray, ids: IceIds) -> tuple[int, int, int]:
    """``(in the bowl above the rim, in the cup, spilled)`` for cube ``centres`` (N, 3) [m],
    with the scoop's and the cup's 4x4 world poses (the module docstring's volumes)."""
    in_bowl = _in_box((centres - scoop[:3, 3]) @ scoop[:3, :3], *(np.asarray(BOWL_INNER) / 2), BOWL_WALL, BOWL_SIDE)
    half, floor, rim = CUP_INNER
    in_cup = _in_box((centres - cup[:3, 3]) @ cup[:3, :3], half, half, floor, rim)
    (x0, x1), (y0, y1) = ids.bin_inner
    x, y, z = centres.T
    in_bin = (x > x0) & (x < x1) & (y > y0) & (y < y1) & (z < ids.rim_height + ids.cube_size)
    low = z < ids.counter_height + ids.cube_size
    above_rim = z > ids.rim_height
    spilled = low & ~in_bin & ~in_bowl & ~in_cup
    return int(np.sum(in_bowl & above_rim)), int(np.sum(in_cup)), int(np.sum(spilled))


def _stop_torque(data: mujoco.MjData, ids: IceIds) -> float:
    """The moment the lid's open stop bears now [N m]: the hinge's limit row while the
    lid is in the upper half of its range (in the lower half the active limit is the
    shut stop, which carries the lid's weight)."""
    if float(data.qpos[ids.lid_qpos]) < LID_STOP / 2:
        return 0.0
    start = data.ne + data.nf  # MuJoCo orders the rows: equality, friction, limit, contact
    limits = slice(start, start + data.nl)
    rows = (data.efc_type[limits] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT) & (data.efc_id[limits] == ids.lid_joint)
    return float(np.abs(data.efc_force[limits][rows]).sum())


def ice_state(model: mujoco.MjModel, data: mujoco.MjData, ids: IceIds) -> IceState:
    """The task's state in ``data`` (see the module docstring)."""
    loads = {(s, k, p): PadLoad() for s in range(2) for k in PARTS for p in range(2)}
    pad_of = {g: (s, p) for s in range(2) for p, g in enumerate(ids.pads[s])}
    part_of = {g: k for k, gs in ids.part_geoms.items() for g in gs}
    touched = {"scoop": False, "cup": False, "lid": False}
    on_counter = {"scoop": False, "cup": False}
    pair_force: dict[tuple[int, int], float] = {}
    for g1, g2, force, normal in active_contacts(model, data, ids.watched):  # normal from g1 into g2
        for obj, geoms in (("scoop", ids.scoop_geoms), ("cup", ids.cup_geoms)):
            if (g1 in geoms and g2 == ids.counter_geom) or (g2 in geoms and g1 == ids.counter_geom):
                on_counter[obj] = True
        robot_1, robot_2 = g1 in ids.robot_geoms, g2 in ids.robot_geoms
        if robot_1 == robot_2:
            continue
        r, o, sign = (g1, g2, 1.0) if robot_1 else (g2, g1, -1.0)
        if o not in ids.ice_geoms:
            continue
        normal = sign * normal  # from the robot geom into the part
        pair_force[(r, o)] = pair_force.get((r, o), 0.0) + force
        touched["scoop"] |= o in ids.scoop_geoms
        touched["cup"] |= o in ids.cup_geoms
        touched["lid"] |= o in ids.lid_geoms
        if r in pad_of and o in part_of:
            s, p = pad_of[r]
            loads[(s, part_of[o], p)].add(normal, force)

    def held(kind: str) -> tuple[bool, bool]:
        return tuple(
            held_between_pads(loads[(s, kind, 0)], loads[(s, kind, 1)], GRASP_FORCE, GRASP_MAX_ANGLE) for s in range(2)
        )

    scoop, cup = _pose(data, ids.scoop_body), _pose(data, ids.cup_body)
    in_bowl, in_cup, spilled = cube_counts(np.asarray(data.xpos[ids.cube_bodies]), scoop, cup, ids)
    lift = ids.counter_height + LIFT_HEIGHT
    cup_velocity = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, ids.cup_body, cup_velocity, 0)
    return IceState(
        lid_angle=float(data.qpos[ids.lid_qpos]),
        lid_velocity=float(data.qvel[ids.lid_dof]),
        lid_stop_torque=_stop_torque(data, ids),
        lid_bar_held=held("bar"),
        lid_touched=touched["lid"],
        scoop_pose=scoop,
        scoop_held=held("scoop"),
        scoop_lifted=bool(scoop[2, 3] >= lift and not on_counter["scoop"]),
        scoop_touched=touched["scoop"],
        scoop_on_counter=on_counter["scoop"],
        scoop_offset=float(np.linalg.norm(scoop[:2, 3] - ids.scoop_start[:2, 3])),
        scoop_tilt=tilt_of(scoop[:3, :3]),
        cup_pose=cup,
        cup_held=held("cup"),
        cup_lifted=bool(cup[2, 3] >= lift and not on_counter["cup"]),
        cup_touched=touched["cup"],
        cup_on_counter=on_counter["cup"],
        cup_tilt=tilt_of(cup[:3, :3]),
        cup_fall_speed=max(0.0, -float(cup_velocity[5])),
        cubes_in_bowl=in_bowl,
        cubes_in_cup=in_cup,
        cubes_spilled=spilled,
        gripper_closure=(float(data.qpos[ids.gripper_qpos[0]]), float(data.qpos[ids.gripper_qpos[1]])),
        robot_force=max(pair_force.values(), default=0.0),
        safety=safety_reading(model, data, ids.safety),
    )
