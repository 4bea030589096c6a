"""One set of unsafe rules for every task: strikes, slams, and the scene's free objects.

Every task's monitor ends a trial as unsafe when one instant of physics breaks a
rule (the figures and their reasons: ``docs/decisions.md``, "Unsafe rules"):

1. **strike**: a robot geom that is not a hand (``RobotModel.hand_geoms`` and the
   gripper's bodies) presses on a geom of the scene with a normal force, summed
   over the pair's contact points, above ``strike_force``. The floor is not the
   scene's geometry (the chassis stands on it); a task names the parts a link may
   push (``pushable``, the door's leaf), bounded by its own ``max_contact_force``;
2. **slam**: a hand presses on a geom of the scene (pushable or not, a free object
   included) with a pair force above ``slam_force``;
3. **on the floor**: a free object of the scene (a body with a free joint that is
   not the robot's) touches a floor plane;
4. **off its support**: a free object that no robot geom touches lies with its
   centre more than ``drop_distance`` below where the scene put it (a can fallen
   to a lower shelf; a package dropped off the counter);
5. **tipped**: a free object that no robot geom touches has its body z axis (every
   task builds its free objects standing along it) more than ``tip_angle`` from
   the world's up (a can lying on its side on its shelf).

An object a hand holds or touches may be tilted and carried below its start:
rules 4 and 5 read only objects left to themselves. :func:`safety_reading` digests
the contacts and the objects' poses once (physics only, no thresholds);
:func:`unsafe_reason` applies a :class:`SafetyConfig` to it, the objects' rules
(3, 4, 5) before the forces' (1, 2), so that a can knocked over is named as such
even while the link that knocked it is still pressing on it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import ConfigError
from ..robot import RobotModel
from .contacts import active_contacts, geoms_with_prefix
from .params import check_fields, param

__all__ = [
    "SAFE",
    "FreeObject",
    "SafetyConfig",
    "SafetyIds",
    "SafetyReading",
    "check_below_max_force",
    "safety_ids",
    "safety_reading",
    "unsafe_reason",
]

SIDES = ("left", "right")


@dataclass(frozen=True)
class SafetyConfig:
    """Thresholds of the unsafe rules (module docstring), each a
    :func:`~dele_wbc.tasks.params.param`; override with
    :func:`~dele_wbc.tasks.params.override_config`.

    Attributes:
        strike_force: largest pair force of a link that is not a hand on the scene [N]
            (50 N: a link may graze a jamb while the robot follows the door; an arm, the
            torso or the chassis driven into the frame at 0.1 m/s exceeds it).
        slam_force: largest pair force of a hand on the scene [N] (200 N: above the
            pushes and grasps of the experts, and far above a pad's 30 N squeeze; below
            a hand driven into a door at half a metre per second).
        tip_angle: largest tilt of a free object left to itself [rad] (45 degrees: past
            the tipping angle of the cans and the package, so beyond it an object is
            falling or lying against something).
        drop_distance: how far a free object left to itself may lie below its start [m]
            (5 cm: far more than an object settles, less than any shelf's pitch).

    Raises:
        ConfigError: a threshold is not a number in its range.
    """

    strike_force: float = param(50.0, 0.0, 5000.0, "N")
    slam_force: float = param(200.0, 0.0, 5000.0, "N")
    tip_angle: float = param(math.radians(45.0), 0.0, math.pi, "rad")
    drop_distance: float = param(0.05, 0.0, 2.0, "m")

    def __post_init__(self) -> None:
        check_fields(self)


def check_below_max_force(owner: str, safety: SafetyConfig, max_contact_force: float) -> None:
    """Raise ConfigError when a force of ``safety`` exceeds a monitor's ``max_contact_force``
    (that rule would then end every trial the strike or slam rule is meant to end)."""
    for name in ("strike_force", "slam_force"):
        if getattr(safety, name) > max_contact_force:
            raise ConfigError(
                f"{owner}.safety.{name} ({getattr(safety, name)}) exceeds max_contact_force ({max_contact_force})"
            )


@dataclass(frozen=True)
class FreeObject:
    """A free body of the scene: its name, body id, geom ids and start height [m]."""

    name: str
    body: int
    geoms: frozenset[int]
    start_height: float


@dataclass(frozen=True, eq=False)
class SafetyIds:
    """The geom sets and free objects of one compiled scene (:func:`safety_ids`)."""

    robot: frozenset[int]
    hands: frozenset[int]
    scene: frozenset[int]
    pushable: frozenset[int]
    floor: frozenset[int]
    objects: tuple[FreeObject, ...]


def safety_ids(model: mujoco.MjModel, robot: RobotModel, pushable: Sequence[str] = ()) -> SafetyIds:
    """Resolve the rules' geom sets in ``model`` once.

    Args:
        pushable: name prefixes (:func:`~dele_wbc.tasks.contacts.geoms_with_prefix`)
            of the scene's parts a link other than a hand may push.
    """
    robot_geoms = robot.geom_ids(model)
    names = {g for s in SIDES for g in robot.hand_geoms(s)}
    bodies = {b for s in SIDES for b in robot.hand_bodies(s)}
    hands = frozenset(
        g for g in robot_geoms if model.geom(g).name in names or model.body(model.geom_bodyid[g]).name in bodies
    )
    floor = frozenset(g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE)
    collides = {g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]}
    scene = frozenset(collides - robot_geoms - floor)
    objects = []
    for j in range(model.njnt):
        body = int(model.jnt_bodyid[j])
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE or model.body(body).name.startswith(robot.geom_prefix):
            continue
        geoms = frozenset(g for g in scene if model.geom_bodyid[g] == body)
        z = float(model.qpos0[model.jnt_qposadr[j] + 2])
        objects.append(FreeObject(model.body(body).name, body, geoms, z))
    return SafetyIds(
        robot=robot_geoms,
        hands=hands,
        scene=scene,
        pushable=frozenset(g for p in pushable for g in geoms_with_prefix(model, p)) & scene,
        floor=floor,
        objects=tuple(objects),
    )


@dataclass(frozen=True)
class SafetyReading:
    """What the rules read at one instant; each entry the worst case, None if none.

    Attributes:
        strike: ``(robot geom, scene geom, pair force [N])`` of the strongest contact
            of a link that is not a hand on the scene (pushable parts left out).
        slam: the same for a hand on the scene.
        on_floor: the name of a free object touching the floor.
        drop: ``(object, depth [m])``: the free object left to itself lying
            deepest below its start.
        tilt: ``(object, angle [rad])``: the most tilted free object left to itself.
    """

    strike: tuple[str, str, float] | None = None
    slam: tuple[str, str, float] | None = None
    on_floor: str | None = None
    drop: tuple[str, float] | None = None
    tilt: tuple[str, float] | None = None


SAFE = SafetyReading()
"""A reading in which nothing touches and every object stands where it was put."""


def safety_reading(model: mujoco.MjModel, data: mujoco.MjData, ids: SafetyIds) -> SafetyReading:
    """The rules' reading of ``data`` as the last ``mj_forward``/``mj_step`` left it."""
    body_of = {g: o.body for o in ids.objects for g in o.geoms}
    pairs: dict[tuple[int, int], float] = {}
    touched: set[int] = set()
    on_floor: str | None = None
    for g1, g2, force, _ in active_contacts(model, data):
        for r, o in ((g1, g2), (g2, g1)):
            if r in ids.robot and o in ids.scene:
                pairs[(r, o)] = pairs.get((r, o), 0.0) + force
                if o in body_of:
                    touched.add(body_of[o])
            elif r in body_of and o in ids.floor and on_floor is None:
                on_floor = model.body(body_of[r]).name
    strike = slam = None
    for (r, o), force in pairs.items():
        if r in ids.hands:
            if slam is None or force > slam[2]:
                slam = (_name(model, r), _name(model, o), force)
        elif o not in ids.pushable and (strike is None or force > strike[2]):
            strike = (_name(model, r), _name(model, o), force)
    drop = tilt = None
    for obj in ids.objects:
        if obj.body in touched:
            continue
        depth = obj.start_height - float(data.xpos[obj.body][2])
        angle = math.acos(float(np.clip(data.xmat[obj.body][8], -1.0, 1.0)))  # body z against world z
        if drop is None or depth > drop[1]:
            drop = (obj.name, depth)
        if tilt is None or angle > tilt[1]:
            tilt = (obj.name, angle)
    return SafetyReading(strike, slam, on_floor, drop, tilt)


def unsafe_reason(reading: SafetyReading, config: SafetyConfig) -> str | None:
    """Why ``reading`` breaks a rule (naming the rule, the geoms or the object), or None."""
    if reading.on_floor is not None:
        return f"object on the floor: {reading.on_floor} fell to the floor"
    if reading.drop is not None and reading.drop[1] > config.drop_distance:
        name, depth = reading.drop
        return (
            f"object off its support: {name} lies {1e3 * depth:.0f} mm below where it stood "
            f"(drop_distance {1e3 * config.drop_distance:.0f} mm)"
        )
    if reading.tilt is not None and reading.tilt[1] > config.tip_angle:
        name, angle = reading.tilt
        return (
            f"object tipped over: {name} stands {math.degrees(angle):.0f} deg from upright "
            f"(tip_angle {math.degrees(config.tip_angle):.0f} deg)"
        )
    if reading.strike is not None and reading.strike[2] > config.strike_force:
        a, b, force = reading.strike
        return f"robot struck the scene: {a} hit {b} with {force:.0f} N (strike_force {config.strike_force:.0f} N)"
    if reading.slam is not None and reading.slam[2] > config.slam_force:
        a, b, force = reading.slam
        return f"hand slammed into the scene: {a} hit {b} with {force:.0f} N (slam_force {config.slam_force:.0f} N)"
    return None


def _name(model: mujoco.MjModel, g: int) -> str:
    return model.geom(g).name or f"{model.body(model.geom_bodyid[g]).name}#{g}"
