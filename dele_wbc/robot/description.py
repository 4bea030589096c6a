"""The robot description source: a TOML file parsed into small typed records.

``robots/<name>/<name>.toml`` is the single source of truth of a robot: bodies
(URDF links) with their joint, inertia and primitive geometry, plus the planar
chassis, the parallel grippers, tool sites, cameras, home posture, collision
groups and gravity compensation. ``parse_description`` validates it and expands
the chassis and grippers into ordinary bodies, so the writers (``mjcf.py``,
``urdf.py``) and the loader (``model.py``) see one uniform tree.

The records are in ``specs.py`` (frames: a body's ``pos``/``rpy`` place its frame
in its parent's, exactly like a URDF joint origin), the table readers in
``tables.py``, the chassis and gripper expansion in ``expansion.py``; this module
reads the file, assembles the tree and checks its cross-references (unique names,
known parents, attachments, home joints, collision groups).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import RobotDescriptionError
from .expansion import chassis_body, gripper_bodies
from .specs import (
    BODY_GROUPS,
    SIDES,
    BodySpec,
    CameraSpec,
    Description,
    GeomSpec,
    GripperSpec,
    JointSpec,
    SiteSpec,
)
from .tables import floats, geom_spec, gripper_spec, group_of, joint_spec, require

try:  # Python 3.11+
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

# The records are re-exported here, where the exporters and the loader import them from.
__all__ = [
    "BODY_GROUPS",
    "SIDES",
    "BodySpec",
    "CameraSpec",
    "Description",
    "GeomSpec",
    "GripperSpec",
    "JointSpec",
    "SiteSpec",
    "parse_description",
]


def parse_description(path: Path) -> Description:
    """Read and validate a description TOML; raise RobotDescriptionError on any defect."""
    path = Path(path)
    if not path.is_file():
        raise RobotDescriptionError(f"robot description not found: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotDescriptionError(f"{path}: malformed TOML: {exc}") from exc

    name = str(require(require(data, "model", str(path)), "name", f"{path}: [model]"))
    chassis, chassis_joints = chassis_body(require(data, "chassis", str(path)))
    gripper = gripper_spec(require(data, "gripper", str(path)))

    bodies = [chassis]
    for i, table in enumerate(require(data, "body", str(path))):
        where = f"{path.name}: body[{i}]"
        bname = str(require(table, "name", where))
        group = group_of(bname)
        joint = table.get("joint")
        bodies.append(
            BodySpec(
                name=bname,
                parent=str(require(table, "parent", where)),
                pos=floats(table.get("pos", [0, 0, 0]), 3, f"{where}.pos"),
                rpy=floats(table.get("rpy", [0, 0, 0]), 3, f"{where}.rpy"),
                joints=() if joint is None else (joint_spec(joint, f"{where}.joint", group),),
                group=group,
                fixed_joint=table.get("fixed_joint"),
                mass=float(table.get("mass", 0.0)),
                com=floats(table.get("com", [0, 0, 0]), 3, f"{where}.com"),
                inertia=floats(table.get("inertia", [0] * 6), 6, f"{where}.inertia"),
                geoms=tuple(geom_spec(g, f"{where}.geom[{k}]") for k, g in enumerate(table.get("geom", []))),
            )
        )
        if bname.endswith("_tool_link"):
            side = "left" if "_left_" in bname else "right"
            bodies.extend(gripper_bodies(gripper, side))

    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        raise RobotDescriptionError(f"{path}: duplicate body names")
    known = set(names)
    for body in bodies[1:]:
        if body.parent not in known:
            raise RobotDescriptionError(f"{path}: body {body.name!r} has unknown parent {body.parent!r}")
    joint_names = [j.name for b in bodies for j in b.joints]
    if len(set(joint_names)) != len(joint_names):
        raise RobotDescriptionError(f"{path}: duplicate joint names")

    sites = tuple(
        SiteSpec(name=str(s["name"]), body=str(s["body"]), pos=floats(s.get("pos", [0, 0, 0]), 3, "site.pos"))
        for s in data.get("site", [])
    )
    cameras = tuple(
        CameraSpec(
            name=str(c["name"]),
            body=str(c["body"]),
            pos=floats(c["pos"], 3, "camera.pos"),
            quat=floats(c["quat"], 4, "camera.quat"),
            fovy=float(c.get("fovy", 60.0)),
        )
        for c in data.get("camera", [])
    )
    for item in (*sites, *cameras):
        if item.body not in known:
            raise RobotDescriptionError(f"{path}: {item.name!r} is attached to unknown body {item.body!r}")

    home = {str(k): float(v) for k, v in data.get("home", {}).items()}
    unknown = sorted(set(home) - set(joint_names))
    if unknown:
        raise RobotDescriptionError(f"{path}: [home] names unknown joints {unknown}")
    collision = data.get("collision", {})
    pairs = tuple((str(a), str(b)) for a, b in collision.get("pairs", []))
    for a, b in pairs:
        for g in (a, b):
            if g not in BODY_GROUPS:
                raise RobotDescriptionError(f"{path}: collision group {g!r} is not one of {BODY_GROUPS}")
    return Description(
        name=name,
        source=path,
        bodies=tuple(bodies),
        sites=sites,
        cameras=cameras,
        gripper=gripper,
        home=home,
        collision_pairs=pairs,
        exclude_within_links=int(collision.get("exclude_within_links", 2)),
        gravcomp_groups=tuple(data.get("gravity_compensation", {}).get("groups", ())),
        chassis_joints=chassis_joints,
    )
