"""What the unsafe rules read from one instant of physics (:mod:`.safety`): physics only.

:func:`safety_ids` resolves, once per compiled scene, the robot's geoms and hands,
the scene's geoms, those a task lets a link push, the floor and the free objects;
:func:`safety_reading` digests the contacts and the objects' poses at one reading
into a :class:`SafetyReading`: the strongest strike of a link that is not a hand,
every hand-scene contact with its force and normal, the hands' velocities, a free
object on the floor, and the deepest and most tilted of the objects no robot geom
touches. No thresholds and no memory: :mod:`.safety` applies those.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from ..robot import RobotModel
from .contacts import active_contacts, geoms_with_prefix, watched_pairs

__all__ = [
    "SAFE",
    "FreeObject",
    "HandContact",
    "Pair",
    "SafetyIds",
    "SafetyReading",
    "safety_ids",
    "safety_reading",
    "worst",
]

SIDES = ("left", "right")

Pair = tuple[str, str]
"""``(hand geom, scene geom)``, by name."""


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
    watched: np.ndarray
    """``(ngeom, ngeom)`` bool: the pairs a reading reads (robot on scene, object on floor)."""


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
    object_geoms = frozenset(g for o in objects for g in o.geoms)
    return SafetyIds(
        robot=robot_geoms,
        hands=hands,
        scene=scene,
        pushable=frozenset(g for p in pushable for g in geoms_with_prefix(model, p)) & scene,
        floor=floor,
        objects=tuple(objects),
        watched=watched_pairs(model, (robot_geoms, scene), (object_geoms, floor)),
    )


@dataclass(frozen=True)
class HandContact:
    """A hand geom in contact with a geom of the scene at one reading.

    Attributes:
        hand, part: the two geoms' names.
        force: normal force summed over the pair's contact points [N].
        normal: unit normal from the hand into the part, the force-weighted mean
            over the pair's points (the first point's where they carry no force).
    """

    hand: str
    part: str
    force: float
    normal: tuple[float, float, float]

    @property
    def pair(self) -> Pair:
        return (self.hand, self.part)


@dataclass(frozen=True)
class SafetyReading:
    """What the rules read at one instant; each entry the worst case, None if none.

    Attributes:
        time: simulated time of the reading [s].
        strike: ``(robot geom, scene geom, pair force [N])`` of the strongest contact
            of a link that is not a hand on the scene (pushable parts left out).
        hands: every hand-scene pair in contact, in the order MuJoCo lists the contacts.
        hand_velocities: ``(hand geom, world linear velocity of its centre [m/s])`` of
            every hand geom.
        on_floor: the name of a free object touching the floor.
        drop: ``(object, depth [m])``: of the free objects no robot geom touches,
            the one lying deepest below its start.
        tilt: ``(object, angle [rad])``: of the same, the most tilted one.
        loose: ``(object, depth [m], angle [rad])`` of every free object no robot geom
            touches.
        held: the names of the free objects a robot geom touches.
    """

    time: float = 0.0
    strike: tuple[str, str, float] | None = None
    hands: tuple[HandContact, ...] = ()
    hand_velocities: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    on_floor: str | None = None
    drop: tuple[str, float] | None = None
    tilt: tuple[str, float] | None = None
    loose: tuple[tuple[str, float, float], ...] = ()
    held: tuple[str, ...] = ()


SAFE = SafetyReading()
"""A reading in which nothing touches and every object stands where it was put."""


def safety_reading(model: mujoco.MjModel, data: mujoco.MjData, ids: SafetyIds) -> SafetyReading:
    """The rules' reading of ``data`` as the last ``mj_forward``/``mj_step`` left it."""
    body_of = {g: o.body for o in ids.objects for g in o.geoms}
    pairs: dict[tuple[int, int], list] = {}  # (robot geom, scene geom) -> [force, force-weighted normal]
    touched: set[int] = set()
    on_floor: str | None = None
    for g1, g2, force, normal in active_contacts(model, data, ids.watched):  # normal from g1 into g2
        for r, o, sign in ((g1, g2, 1.0), (g2, g1, -1.0)):
            if r in ids.robot and o in ids.scene:
                entry = pairs.setdefault((r, o), [0.0, np.zeros(3), sign * normal])
                entry[0] += force
                entry[1] += force * sign * normal
                if o in body_of:
                    touched.add(body_of[o])
            elif r in body_of and o in ids.floor and on_floor is None:
                on_floor = model.body(body_of[r]).name
    strike = None
    hands = []
    for (r, o), (force, weighted, first) in pairs.items():
        if r in ids.hands:
            norm = float(np.linalg.norm(weighted))
            n = weighted / norm if norm > 0.0 else first
            hands.append(HandContact(_name(model, r), _name(model, o), force, (float(n[0]), float(n[1]), float(n[2]))))
        elif o not in ids.pushable and (strike is None or force > strike[2]):
            strike = (_name(model, r), _name(model, o), force)
    velocity = np.zeros(6)
    hand_velocities = []
    for g in sorted(ids.hands):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, g, velocity, 0)  # [angular, linear], world
        hand_velocities.append((_name(model, g), (float(velocity[3]), float(velocity[4]), float(velocity[5]))))
    loose = []
    for obj in ids.objects:
        if obj.body not in touched:
            depth = obj.start_height - float(data.xpos[obj.body][2])
            angle = math.acos(float(np.clip(data.xmat[obj.body][8], -1.0, 1.0)))  # body z against world z
            loose.append((obj.name, depth, angle))
    drop, tilt = worst(loose)
    held = tuple(o.name for o in ids.objects if o.body in touched)
    return SafetyReading(
        float(data.time), strike, tuple(hands), tuple(hand_velocities), on_floor, drop, tilt, tuple(loose), held
    )


def worst(loose) -> tuple[tuple[str, float] | None, tuple[str, float] | None]:
    """The deepest and the most tilted of ``(object, depth, angle)`` entries."""
    drop = max(((n, d) for n, d, _ in loose), key=lambda x: x[1], default=None)
    tilt = max(((n, a) for n, _, a in loose), key=lambda x: x[1], default=None)
    return drop, tilt


def _name(model: mujoco.MjModel, g: int) -> str:
    return model.geom(g).name or f"{model.body(model.geom_bodyid[g]).name}#{g}"
