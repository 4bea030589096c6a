"""Readers of the description's TOML tables: typed fields, and one spec per table.

Every reader takes the table and ``where``, the table's place in the file
(``"astribot_s1.toml: body[3].joint"``), and raises
:class:`~dele_wbc.errors.RobotDescriptionError` naming it and the field: a
missing required field, a list of the wrong length, a non-number or non-finite
value, a value out of its range (a joint's range reversed, a non-positive limit,
a gripper force range that does not straddle zero).
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import RobotDescriptionError
from .specs import GeomSpec, GripperSpec, JointSpec

__all__ = ["floats", "geom_spec", "gripper_spec", "group_of", "joint_spec", "require"]


def floats(value: Any, n: int | None, where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or (n is not None and len(value) != n):
        raise RobotDescriptionError(f"{where}: expected a list of {n} numbers, got {value!r}")
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{where}: expected numbers, got {value!r}") from exc
    if not all(math.isfinite(v) for v in out):
        raise RobotDescriptionError(f"{where}: non-finite value in {value!r}")
    return out


def require(table: dict, key: str, where: str) -> Any:
    if key not in table:
        raise RobotDescriptionError(f"{where}: missing required field {key!r}")
    return table[key]


def group_of(body_name: str) -> str:
    for group in ("torso", "head", "arm_left", "arm_right", "gripper_left", "gripper_right"):
        if body_name.startswith(f"astribot_{group}"):
            return group
    return "chassis"


def geom_spec(table: dict, where: str) -> GeomSpec:
    gtype = require(table, "type", where)
    if gtype not in ("box", "sphere", "capsule"):
        raise RobotDescriptionError(f"{where}: geom type {gtype!r} is not box, sphere or capsule")
    fromto = table.get("fromto")
    return GeomSpec(
        name=str(require(table, "name", where)),
        type=gtype,
        size=floats(require(table, "size", where), None, f"{where}.size"),
        pos=floats(table.get("pos", [0.0, 0.0, 0.0]), 3, f"{where}.pos"),
        fromto=None if fromto is None else floats(fromto, 6, f"{where}.fromto"),
    )


def joint_spec(table: dict, where: str, group: str) -> JointSpec:
    lower, upper = floats(require(table, "range", where), 2, f"{where}.range")
    if lower > upper:
        raise RobotDescriptionError(f"{where}: range lower {lower} > upper {upper}")
    jtype = table.get("type", "hinge")
    if jtype not in ("hinge", "slide"):
        raise RobotDescriptionError(f"{where}: joint type {jtype!r} is not hinge or slide")
    velocity = float(require(table, "velocity", where))
    acceleration = float(require(table, "acceleration", where))
    if velocity <= 0 or acceleration <= 0:
        raise RobotDescriptionError(f"{where}: velocity and acceleration limits must be positive")
    return JointSpec(
        name=str(require(table, "name", where)),
        type=jtype,
        axis=floats(require(table, "axis", where), 3, f"{where}.axis"),
        range=(lower, upper),
        velocity=velocity,
        acceleration=acceleration,
        effort=None if "effort" not in table else float(table["effort"]),
        kp=float(require(table, "kp", where)),
        kv=float(require(table, "kv", where)),
        group=str(table.get("group", group)),
        armature=float(table.get("armature", _default_armature(group))),
    )


def _default_armature(group: str) -> float:
    # Reflected rotor inertia, chosen: it keeps the stiff torso servos stable at 2 ms.
    return {"torso": 0.5, "head": 0.01, "chassis": 0.0}.get(group, 0.05)


def gripper_spec(table: dict) -> GripperSpec:
    w = "[gripper]"
    spec = GripperSpec(
        stroke=float(require(table, "stroke", w)),
        half_opening=float(require(table, "half_opening", w)),
        pad_size=floats(require(table, "pad_size", w), 3, f"{w}.pad_size"),
        pad_friction=floats(require(table, "pad_friction", w), 3, f"{w}.pad_friction"),
        finger_mass=float(require(table, "finger_mass", w)),
        kp=float(require(table, "kp", w)),
        kv=float(require(table, "kv", w)),
        forcerange=floats(require(table, "forcerange", w), 2, f"{w}.forcerange"),
        damping=float(require(table, "damping", w)),
        armature=float(require(table, "armature", w)),
        pad_solref=floats(require(table, "pad_solref", w), 2, f"{w}.pad_solref"),
        pad_solimp=floats(require(table, "pad_solimp", w), 5, f"{w}.pad_solimp"),
        pad_priority=int(require(table, "pad_priority", w)),
        limit_solref=floats(require(table, "limit_solref", w), 2, f"{w}.limit_solref"),
        mirror_solref=floats(require(table, "mirror_solref", w), 2, f"{w}.mirror_solref"),
        mirror_solimp=floats(require(table, "mirror_solimp", w), 5, f"{w}.mirror_solimp"),
        base_pos=floats(require(table, "base_pos", w), 3, f"{w}.base_pos"),
        base_rpy=floats(require(table, "base_rpy", w), 3, f"{w}.base_rpy"),
        pad_depth=float(require(table, "pad_depth", w)),
    )
    lo, hi = spec.forcerange
    if not (lo < 0 < hi):
        raise RobotDescriptionError(f"{w}: forcerange must be [negative, positive], got {spec.forcerange}")
    if spec.damping <= 0 or spec.armature < 0:
        raise RobotDescriptionError(f"{w}: damping must be positive and armature non-negative")
    return spec
