"""The MJCF writer: ``to_mjcf``, the robot's MuJoCo model from one ``Description``.

Robot only (no floor, no lights). Each body carries its joints (the planar
chassis is one body with three), its inertia and primitive geoms (capsules
as ``fromto``); the file adds what the URDF lacks: actuators (position servos,
``gainprm = kp``, ``biasprm = 0 -kp -kv``, every one force-limited: a gripper
by its stall force, the rest by effort), cameras, tool sites, contact
exclusions (``exclusions.py``), the gripper's mirror equality and gravity
compensation of the ``gravcomp_groups``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..errors import RobotDescriptionError
from .conventions import child_bodies, num, rpy_to_quat, vec
from .description import BodySpec, Description, GeomSpec
from .exclusions import excluded_body_pairs

__all__ = ["GROUP_RGBA", "to_mjcf"]

GROUP_RGBA = {
    "chassis": "0.25 0.25 0.28 1",
    "torso": "0.92 0.92 0.94 1",
    "head": "0.15 0.15 0.18 1",
    "arm_left": "0.92 0.92 0.94 1",
    "arm_right": "0.92 0.92 0.94 1",
    "gripper_left": "0.2 0.2 0.22 1",
    "gripper_right": "0.2 0.2 0.22 1",
}


def _mjcf_geom(parent: ET.Element, geom: GeomSpec, rgba: str) -> None:
    attrs = {"name": geom.name, "type": geom.type, "size": vec(geom.size), "rgba": rgba}
    if geom.fromto is not None:
        attrs["fromto"] = vec(geom.fromto)
    else:
        attrs["pos"] = vec(geom.pos)
    if geom.friction is not None:
        attrs["friction"] = vec(geom.friction)
        attrs["condim"] = "4"
    if geom.solref is not None:
        attrs["solref"] = vec(geom.solref)
    if geom.solimp is not None:
        attrs["solimp"] = vec(geom.solimp)
    if geom.priority:
        attrs["priority"] = str(int(geom.priority))
    ET.SubElement(parent, "geom", attrs)


def to_mjcf(desc: Description) -> str:
    """The MJCF text of ``desc`` (robot only: no floor, no lights)."""
    root = ET.Element("mujoco", {"model": desc.name})
    ET.SubElement(root, "compiler", {"angle": "radian", "autolimits": "true"})
    ET.SubElement(
        root,
        "option",
        {
            "timestep": "0.002",
            "integrator": "implicitfast",
            "cone": "elliptic",
            "impratio": "10",
        },
    )
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", {"contype": "1", "conaffinity": "1", "condim": "3", "friction": "0.8 0.02 0.001"})
    world = ET.SubElement(root, "worldbody")
    children = child_bodies(desc)
    sites = {}
    for s in desc.sites:
        sites.setdefault(s.body, []).append(s)
    cameras = {}
    for c in desc.cameras:
        cameras.setdefault(c.body, []).append(c)

    def emit(parent_el: ET.Element, body: BodySpec) -> None:
        attrs = {"name": body.name, "pos": vec(body.pos)}
        if any(body.rpy):
            attrs["quat"] = vec(rpy_to_quat(body.rpy))
        if body.group in desc.gravcomp_groups:
            attrs["gravcomp"] = "1"
        el = ET.SubElement(parent_el, "body", attrs)
        if body.mass > 0:
            ET.SubElement(
                el,
                "inertial",
                {
                    "pos": vec(body.com),
                    "mass": num(body.mass),
                    "fullinertia": vec(body.inertia),
                },
            )
        for joint in body.joints:
            jattrs = {"name": joint.name, "type": joint.type, "axis": vec(joint.axis)}
            if all(math.isfinite(v) for v in joint.range):
                jattrs["range"] = vec(joint.range)
            if joint.armature:
                jattrs["armature"] = num(joint.armature)
            if joint.damping:
                jattrs["damping"] = num(joint.damping)
            if joint.solref_limit is not None:
                jattrs["solreflimit"] = vec(joint.solref_limit)
            ET.SubElement(el, "joint", jattrs)
        for geom in body.geoms:
            _mjcf_geom(el, geom, GROUP_RGBA[body.group])
        for s in sites.get(body.name, []):
            ET.SubElement(
                el,
                "site",
                {
                    "name": s.name,
                    "pos": vec(s.pos),
                    "size": "0.01",
                    "rgba": "1 0.3 0.1 1",
                    "group": "4",
                },
            )
        for c in cameras.get(body.name, []):
            ET.SubElement(
                el,
                "camera",
                {
                    "name": c.name,
                    "pos": vec(c.pos),
                    "quat": vec(c.quat),
                    "fovy": num(c.fovy),
                },
            )
        for child in children.get(body.name, []):
            emit(el, child)

    for body in children[None]:
        emit(world, body)

    contact = ET.SubElement(root, "contact")
    for a, b in excluded_body_pairs(desc):
        ET.SubElement(contact, "exclude", {"body1": a, "body2": b})

    equality = ET.SubElement(root, "equality")
    for side in ("left", "right"):
        lead, mirror = desc.gripper.finger_joints(side)
        ET.SubElement(
            equality,
            "joint",
            {
                "name": f"astribot_gripper_{side}_mirror",
                "joint1": mirror,
                "joint2": lead,
                "polycoef": "0 1 0 0 0",
                "solref": vec(desc.gripper.mirror_solref),
                "solimp": vec(desc.gripper.mirror_solimp),
            },
        )

    actuator = ET.SubElement(root, "actuator")
    mirrored = {desc.gripper.finger_joints(s)[1] for s in ("left", "right")}
    for joint in desc.joints:
        if joint.name in mirrored:
            continue
        attrs = {
            "name": joint.name,
            "joint": joint.name,
            "gaintype": "fixed",
            "biastype": "affine",
            "gainprm": num(joint.kp),
            "biasprm": f"0 {num(-joint.kp)} {num(-joint.kv) if joint.kv else '0'}",
        }
        # every actuator is force-limited: the gripper by its stall force, the rest by effort
        if joint.group.startswith("gripper"):
            attrs["ctrlrange"] = vec(joint.range)
            attrs["forcerange"] = vec(desc.gripper.forcerange)
        elif joint.effort is not None and math.isfinite(joint.effort) and joint.effort > 0:
            attrs["forcerange"] = f"{num(-joint.effort)} {num(joint.effort)}"
        else:
            raise RobotDescriptionError(
                f"{desc.source}: joint {joint.name!r} has no force limit (effort); every actuator needs one"
            )
        attrs["forcelimited"] = "true"
        ET.SubElement(actuator, "general", attrs)
    ET.indent(root, space="  ")
    header = (
        f"<!-- Generated by `python -m dele_wbc.robot.export {desc.name}` from "
        f"{desc.source.name}; do not edit by hand. -->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"
