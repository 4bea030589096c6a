"""The chassis and the grippers, expanded into ordinary bodies of the tree.

The TOML describes the planar chassis (x, y, yaw) and the parallel gripper once
each, by their parameters; the exporters and the loader want bodies. The chassis
becomes the root body with two slide joints and a hinge; each tool link gets a
gripper base and two slide fingers (a box pad each), the right finger mirroring
the left (the equality is written by the exporters).
"""

from __future__ import annotations

import math

from ..errors import RobotDescriptionError
from .specs import BodySpec, GeomSpec, GripperSpec, JointSpec
from .tables import floats, require

__all__ = ["chassis_body", "gripper_bodies"]


def chassis_body(table: dict) -> tuple[BodySpec, tuple[str, ...]]:
    names = tuple(require(table, "joints", "[chassis]"))
    if len(names) != 3:
        raise RobotDescriptionError("[chassis]: expected three joints (x, y, yaw)")
    velocity = floats(require(table, "velocity", "[chassis]"), 3, "[chassis].velocity")
    acceleration = floats(require(table, "acceleration", "[chassis]"), 3, "[chassis].acceleration")
    kp = floats(require(table, "kp", "[chassis]"), 3, "[chassis].kp")
    kv = floats(require(table, "kv", "[chassis]"), 3, "[chassis].kv")
    effort = floats(require(table, "effort", "[chassis]"), 3, "[chassis].effort")
    if not all(e > 0 for e in effort):
        raise RobotDescriptionError("[chassis]: effort (actuator force limits) must be positive")
    axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    types = ("slide", "slide", "hinge")
    joints = tuple(
        JointSpec(
            name=names[i],
            type=types[i],
            axis=axes[i],
            range=(-math.inf, math.inf),
            velocity=velocity[i],
            acceleration=acceleration[i],
            effort=effort[i],
            kp=kp[i],
            kv=kv[i],
            group="chassis",
        )
        for i in range(3)
    )
    box = require(table, "collision_box", "[chassis]")
    diag = floats(require(table, "diaginertia", "[chassis]"), 3, "[chassis].diaginertia")
    body = BodySpec(
        name="astribot_chassis",
        parent=None,
        pos=(0.0, 0.0, 0.0),
        rpy=(0.0, 0.0, 0.0),
        joints=joints,
        group="chassis",
        mass=float(require(table, "mass", "[chassis]")),
        com=floats(require(table, "com", "[chassis]"), 3, "[chassis].com"),
        inertia=(*diag, 0.0, 0.0, 0.0),
        geoms=(
            GeomSpec(
                name="astribot_chassis_collision",
                type="box",
                size=floats(box["size"], 3, "[chassis].collision_box.size"),
                pos=floats(box["pos"], 3, "[chassis].collision_box.pos"),
            ),
        ),
    )
    return body, names


def gripper_bodies(gripper: GripperSpec, side: str) -> tuple[BodySpec, ...]:
    """Gripper base (fixed on the tool link) and its two slide fingers."""
    group = f"gripper_{side}"
    prefix = f"astribot_gripper_{side}"
    base = BodySpec(
        name=f"{prefix}_base",
        parent=f"astribot_arm_{side}_tool_link",
        pos=gripper.base_pos,
        rpy=gripper.base_rpy,
        joints=(),
        group=group,
        fixed_joint=f"{prefix}_base_fixed_joint",
    )
    t, w, length = gripper.pad_size
    offset = gripper.half_opening + t
    # Finger inertia: a solid box of the pad's size and the finger's mass.
    m = gripper.finger_mass
    ixx = m / 3 * (w**2 + length**2)
    iyy = m / 3 * (t**2 + length**2)
    izz = m / 3 * (t**2 + w**2)
    fingers = []
    for label, sign in (("L", 1.0), ("R", -1.0)):
        joint = JointSpec(
            name=f"{prefix}_joint_{label}1",
            type="slide",
            axis=(-sign, 0.0, 0.0),
            range=(0.0, gripper.stroke),
            velocity=gripper.velocity,
            acceleration=2.0,
            effort=gripper.forcerange[1],
            kp=gripper.kp,
            kv=gripper.kv,
            group=group,
            armature=gripper.armature,
            damping=gripper.damping,
            solref_limit=gripper.limit_solref,
        )
        fingers.append(
            BodySpec(
                name=f"{prefix}_finger_{label}",
                parent=base.name,
                pos=(sign * offset, 0.0, gripper.pad_depth),
                rpy=(0.0, 0.0, 0.0),
                joints=(joint,),
                group=group,
                mass=m,
                inertia=(ixx, iyy, izz, 0.0, 0.0, 0.0),
                geoms=(
                    GeomSpec(
                        name=f"{prefix}_pad_{label}",
                        type="box",
                        size=gripper.pad_size,
                        friction=gripper.pad_friction,
                        solref=gripper.pad_solref,
                        solimp=gripper.pad_solimp,
                        priority=gripper.pad_priority,
                    ),
                ),
            )
        )
    return (base, *fingers)
