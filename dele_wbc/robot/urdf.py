"""The URDF writer: ``to_urdf``, the robot's kinematics, inertias, limits and geometry.

Where URDF differs from the MJCF (``mjcf.py``):
- One joint per link: a body with k joints (the planar chassis: 3) becomes a
  chain of k - 1 massless links (``<joint>_link``) ending in the body itself;
  the tree is rooted at the massless ``astribot_world`` link.
- No capsule: a capsule is written as a cylinder between two spheres.
- Finite limits only: an unlimited joint (the chassis's) gets +-``URDF_UNLIMITED``
  (m, rad); a joint without an effort limit gets 1000.
- No actuators, cameras, sites, contact exclusions, equalities or gravity
  compensation.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from .conventions import child_bodies, matrix_to_rpy, num, vec
from .description import BodySpec, Description, GeomSpec

__all__ = ["URDF_UNLIMITED", "to_urdf"]

URDF_UNLIMITED = 100.0


def _urdf_origin(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", {"xyz": vec(xyz), "rpy": vec(rpy)})


def _urdf_shapes(geom: GeomSpec) -> list[tuple[str, dict, tuple, tuple]]:
    """(shape tag, attributes, xyz, rpy) of the URDF primitives that make up ``geom``."""
    if geom.type == "box":
        return [("box", {"size": vec(2 * s for s in geom.size)}, geom.pos, (0.0, 0.0, 0.0))]
    if geom.type == "sphere":
        return [("sphere", {"radius": num(geom.size[0])}, geom.pos, (0.0, 0.0, 0.0))]
    a, b = np.array(geom.fromto[:3]), np.array(geom.fromto[3:])
    radius = geom.size[0]
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length
    # any frame whose z axis runs along the segment
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    rpy = matrix_to_rpy(R)
    mid = tuple((a + b) / 2)
    return [
        ("cylinder", {"radius": num(radius), "length": num(length)}, mid, rpy),
        ("sphere", {"radius": num(radius)}, tuple(a), (0.0, 0.0, 0.0)),
        ("sphere", {"radius": num(radius)}, tuple(b), (0.0, 0.0, 0.0)),
    ]


def _urdf_link(root: ET.Element, name: str, body: BodySpec | None) -> None:
    link = ET.SubElement(root, "link", {"name": name})
    if body is None:
        return
    if body.mass > 0:
        inertial = ET.SubElement(link, "inertial")
        _urdf_origin(inertial, body.com)
        ET.SubElement(inertial, "mass", {"value": num(body.mass)})
        ixx, iyy, izz, ixy, ixz, iyz = body.inertia
        ET.SubElement(
            inertial,
            "inertia",
            {
                "ixx": num(ixx),
                "ixy": num(ixy),
                "ixz": num(ixz),
                "iyy": num(iyy),
                "iyz": num(iyz),
                "izz": num(izz),
            },
        )
    for geom in body.geoms:
        for kind in ("visual", "collision"):
            for k, (tag, attrs, xyz, rpy) in enumerate(_urdf_shapes(geom)):
                el = ET.SubElement(link, kind, {"name": f"{geom.name}_{k}"})
                _urdf_origin(el, xyz, rpy)
                ET.SubElement(ET.SubElement(el, "geometry"), tag, attrs)


def _urdf_joint(root, name, jtype, parent, child, xyz, rpy, axis=None, limits=None) -> None:
    el = ET.SubElement(root, "joint", {"name": name, "type": jtype})
    _urdf_origin(el, xyz, rpy)
    ET.SubElement(el, "parent", {"link": parent})
    ET.SubElement(el, "child", {"link": child})
    if axis is not None:
        ET.SubElement(el, "axis", {"xyz": vec(axis)})
    if limits is not None:
        lower, upper, velocity, effort = limits
        ET.SubElement(
            el,
            "limit",
            {
                "lower": num(lower),
                "upper": num(upper),
                "velocity": num(velocity),
                "effort": num(effort),
            },
        )


def to_urdf(desc: Description) -> str:
    """The URDF text of ``desc`` (kinematics, inertias, limits and primitive geometry)."""
    root = ET.Element("robot", {"name": desc.name})
    children = child_bodies(desc)
    _urdf_link(root, "astribot_world", None)

    def joint_limits(joint):
        lower, upper = max(joint.range[0], -URDF_UNLIMITED), min(joint.range[1], URDF_UNLIMITED)
        return lower, upper, joint.velocity, joint.effort if joint.effort is not None else 1000.0

    def emit(body: BodySpec) -> None:
        parent = body.parent if body.parent is not None else "astribot_world"
        if not body.joints:
            _urdf_link(root, body.name, body)
            name = body.fixed_joint or f"{body.name}_fixed_joint"
            _urdf_joint(root, name, "fixed", parent, body.name, body.pos, body.rpy)
        else:
            # a body with k joints becomes k - 1 massless links and the body itself
            link_names = [f"{j.name}_link" for j in body.joints[:-1]] + [body.name]
            for k, (joint, child) in enumerate(zip(body.joints, link_names, strict=False)):
                _urdf_link(root, child, body if child == body.name else None)
                xyz, rpy = (body.pos, body.rpy) if k == 0 else ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
                jtype = "revolute" if joint.type == "hinge" else "prismatic"
                _urdf_joint(root, joint.name, jtype, parent, child, xyz, rpy, joint.axis, joint_limits(joint))
                parent = child
        for child_body in children.get(body.name, []):
            emit(child_body)

    for body in children[None]:
        emit(body)
    ET.indent(root, space="  ")
    header = (
        f'<?xml version="1.0"?>\n<!-- Generated by `python -m dele_wbc.robot.export {desc.name}` '
        f"from {desc.source.name}; do not edit by hand. -->\n"
    )
    return header + ET.tostring(root, encoding="unicode") + "\n"
