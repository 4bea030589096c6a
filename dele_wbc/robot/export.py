"""Writers of the two robot files, MJCF and URDF, from one ``Description``.

Both files come from the same parsed source, so their kinematics, inertias,
limits and joint order agree by construction; ``tests/test_robot_export.py``
holds the committed files equal to a fresh export.

Where the formats differ:
- MJCF bodies carry their joints; the planar chassis is one body with three
  joints. URDF has one joint per link, so the chassis becomes a chain of two
  massless links (``<joint>_link``) before ``astribot_chassis``, rooted at the
  massless ``astribot_world`` link.
- URDF has no capsule; a capsule is written as a cylinder between two spheres.
- URDF needs finite limits: the unlimited chassis joints get +-100 (m, rad) there.
- Only the MJCF carries actuators, cameras, sites, contact exclusions, the gripper
  mirror equality and gravity compensation.

Run ``python -m dele_wbc.robot.export <robot>`` to regenerate the files (and
placo's ``collisions.json``, the self-collision link pairs).
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import RobotDescriptionError
from .description import BodySpec, Description, GeomSpec, parse_description

URDF_UNLIMITED = 100.0
GROUP_RGBA = {
    "chassis": "0.25 0.25 0.28 1",
    "torso": "0.92 0.92 0.94 1",
    "head": "0.15 0.15 0.18 1",
    "arm_left": "0.92 0.92 0.94 1",
    "arm_right": "0.92 0.92 0.94 1",
    "gripper_left": "0.2 0.2 0.22 1",
    "gripper_right": "0.2 0.2 0.22 1",
}


def _num(x: float) -> str:
    return repr(float(x)) if x != int(x) or abs(x) >= 1e16 else f"{float(x):.1f}"


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def rpy_to_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) @ Ry(pitch) @ Rx(roll) (URDF's fixed-axis convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_to_quat(rpy) -> np.ndarray:
    """wxyz quaternion of rpy_to_matrix(rpy), computed in closed form (no round trip)."""
    r, p, y = (0.5 * a for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def _children(desc: Description) -> dict[str | None, list[BodySpec]]:
    children: dict[str | None, list[BodySpec]] = {}
    for body in desc.bodies:
        children.setdefault(body.parent, []).append(body)
    # pinocchio's URDF parser visits children by name; both files follow that order
    return {k: sorted(v, key=lambda b: b.name) for k, v in children.items()}


def _moving_joint_distance(desc: Description) -> dict[tuple[str, str], int]:
    """Number of moving joints on the tree path between every two bodies."""
    parent = {b.name: b.parent for b in desc.bodies}
    njoints = {b.name: len(b.joints) for b in desc.bodies}

    def ancestry(name: str) -> list[str]:
        out = []
        while name is not None:
            out.append(name)
            name = parent[name]
        return out

    paths = {b.name: ancestry(b.name) for b in desc.bodies}
    dist = {}
    for a in desc.bodies:
        for b in desc.bodies:
            pa, pb = paths[a.name], paths[b.name]
            common = next(n for n in pa if n in set(pb))
            # joints of every body strictly below the common ancestor on both paths
            d = sum(njoints[n] for n in pa[: pa.index(common)]) + sum(njoints[n] for n in pb[: pb.index(common)])
            dist[(a.name, b.name)] = d
    return dist


def excluded_body_pairs(desc: Description) -> list[tuple[str, str]]:
    """Body pairs with geoms that are at most ``exclude_within_links`` joints apart."""
    with_geoms = [b.name for b in desc.bodies if b.geoms]
    dist = _moving_joint_distance(desc)
    out = []
    for i, a in enumerate(with_geoms):
        for b in with_geoms[i + 1 :]:
            if dist[(a, b)] <= desc.exclude_within_links:
                out.append((a, b))
    return out


# ----------------------------------------------------------------------------- MJCF


def _mjcf_geom(parent: ET.Element, geom: GeomSpec, rgba: str) -> None:
    attrs = {"name": geom.name, "type": geom.type, "size": _vec(geom.size), "rgba": rgba}
    if geom.fromto is not None:
        attrs["fromto"] = _vec(geom.fromto)
    else:
        attrs["pos"] = _vec(geom.pos)
    if geom.friction is not None:
        attrs["friction"] = _vec(geom.friction)
        attrs["condim"] = "4"
    if geom.solref is not None:
        attrs["solref"] = _vec(geom.solref)
    if geom.solimp is not None:
        attrs["solimp"] = _vec(geom.solimp)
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
    children = _children(desc)
    sites = {}
    for s in desc.sites:
        sites.setdefault(s.body, []).append(s)
    cameras = {}
    for c in desc.cameras:
        cameras.setdefault(c.body, []).append(c)

    def emit(parent_el: ET.Element, body: BodySpec) -> None:
        attrs = {"name": body.name, "pos": _vec(body.pos)}
        if any(body.rpy):
            attrs["quat"] = _vec(rpy_to_quat(body.rpy))
        if body.group in desc.gravcomp_groups:
            attrs["gravcomp"] = "1"
        el = ET.SubElement(parent_el, "body", attrs)
        if body.mass > 0:
            ET.SubElement(
                el,
                "inertial",
                {
                    "pos": _vec(body.com),
                    "mass": _num(body.mass),
                    "fullinertia": _vec(body.inertia),
                },
            )
        for joint in body.joints:
            jattrs = {"name": joint.name, "type": joint.type, "axis": _vec(joint.axis)}
            if all(math.isfinite(v) for v in joint.range):
                jattrs["range"] = _vec(joint.range)
            if joint.armature:
                jattrs["armature"] = _num(joint.armature)
            if joint.damping:
                jattrs["damping"] = _num(joint.damping)
            if joint.solref_limit is not None:
                jattrs["solreflimit"] = _vec(joint.solref_limit)
            ET.SubElement(el, "joint", jattrs)
        for geom in body.geoms:
            _mjcf_geom(el, geom, GROUP_RGBA[body.group])
        for s in sites.get(body.name, []):
            ET.SubElement(
                el,
                "site",
                {
                    "name": s.name,
                    "pos": _vec(s.pos),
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
                    "pos": _vec(c.pos),
                    "quat": _vec(c.quat),
                    "fovy": _num(c.fovy),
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
                "solref": _vec(desc.gripper.mirror_solref),
                "solimp": _vec(desc.gripper.mirror_solimp),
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
            "gainprm": _num(joint.kp),
            "biasprm": f"0 {_num(-joint.kp)} {_num(-joint.kv) if joint.kv else '0'}",
        }
        # every actuator is force-limited: the gripper by its stall force, the rest by effort
        if joint.group.startswith("gripper"):
            attrs["ctrlrange"] = _vec(joint.range)
            attrs["forcerange"] = _vec(desc.gripper.forcerange)
        elif joint.effort is not None and math.isfinite(joint.effort) and joint.effort > 0:
            attrs["forcerange"] = f"{_num(-joint.effort)} {_num(joint.effort)}"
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


# ----------------------------------------------------------------------------- URDF


def _urdf_origin(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", {"xyz": _vec(xyz), "rpy": _vec(rpy)})


def _matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    roll = math.atan2(R[2, 1], R[2, 2])
    yaw = math.atan2(R[1, 0], R[0, 0])
    return roll, pitch, yaw


def _urdf_shapes(geom: GeomSpec) -> list[tuple[str, dict, tuple, tuple]]:
    """(shape tag, attributes, xyz, rpy) of the URDF primitives that make up ``geom``."""
    if geom.type == "box":
        return [("box", {"size": _vec(2 * s for s in geom.size)}, geom.pos, (0.0, 0.0, 0.0))]
    if geom.type == "sphere":
        return [("sphere", {"radius": _num(geom.size[0])}, geom.pos, (0.0, 0.0, 0.0))]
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
    rpy = _matrix_to_rpy(R)
    mid = tuple((a + b) / 2)
    return [
        ("cylinder", {"radius": _num(radius), "length": _num(length)}, mid, rpy),
        ("sphere", {"radius": _num(radius)}, tuple(a), (0.0, 0.0, 0.0)),
        ("sphere", {"radius": _num(radius)}, tuple(b), (0.0, 0.0, 0.0)),
    ]


def _urdf_link(root: ET.Element, name: str, body: BodySpec | None) -> None:
    link = ET.SubElement(root, "link", {"name": name})
    if body is None:
        return
    if body.mass > 0:
        inertial = ET.SubElement(link, "inertial")
        _urdf_origin(inertial, body.com)
        ET.SubElement(inertial, "mass", {"value": _num(body.mass)})
        ixx, iyy, izz, ixy, ixz, iyz = body.inertia
        ET.SubElement(
            inertial,
            "inertia",
            {
                "ixx": _num(ixx),
                "ixy": _num(ixy),
                "ixz": _num(ixz),
                "iyy": _num(iyy),
                "iyz": _num(iyz),
                "izz": _num(izz),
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
        ET.SubElement(el, "axis", {"xyz": _vec(axis)})
    if limits is not None:
        lower, upper, velocity, effort = limits
        ET.SubElement(
            el,
            "limit",
            {
                "lower": _num(lower),
                "upper": _num(upper),
                "velocity": _num(velocity),
                "effort": _num(effort),
            },
        )


def to_urdf(desc: Description) -> str:
    """The URDF text of ``desc`` (kinematics, inertias, limits and primitive geometry)."""
    root = ET.Element("robot", {"name": desc.name})
    children = _children(desc)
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


def to_collision_pairs_json(desc: Description) -> str:
    """placo's ``collisions.json``: the link pairs that self-collision avoidance watches.

    A pair of links is listed when their groups form one of ``[collision] pairs``
    (a gripper counts as its arm) and they are more than ``exclude_within_links``
    joints apart.
    """
    import json

    excluded = {frozenset(p) for p in excluded_body_pairs(desc)}
    groups = {frozenset((a, b)) for a, b in desc.collision_pairs}
    bodies = [b for b in desc.bodies if b.geoms]
    pairs = []
    for i, a in enumerate(bodies):
        for b in bodies[i + 1 :]:
            ga, gb = (x.group.replace("gripper_", "arm_") for x in (a, b))
            if frozenset((ga, gb)) in groups and frozenset((a.name, b.name)) not in excluded:
                pairs.append([a.name, b.name])
    return json.dumps(pairs, indent=1) + "\n"


def export(desc: Description, directory: Path) -> tuple[Path, Path, Path]:
    """Write ``<name>.xml``, ``<name>.urdf`` and placo's ``collisions.json``; return their paths."""
    mjcf = Path(directory) / f"{desc.name}.xml"
    urdf = Path(directory) / f"{desc.name}.urdf"
    pairs = Path(directory) / "collisions.json"
    mjcf.write_text(to_mjcf(desc))
    urdf.write_text(to_urdf(desc))
    pairs.write_text(to_collision_pairs_json(desc))
    return mjcf, urdf, pairs


def main(argv: list[str]) -> int:
    from .model import robot_directory

    names = argv or ["astribot_s1"]
    for name in names:
        directory = robot_directory(name)
        for path in export(parse_description(directory / f"{name}.toml"), directory):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
