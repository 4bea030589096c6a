"""The robot's generated files from one ``Description``: MJCF, URDF and placo's pairs.

Both robot files come from the same parsed source, so their kinematics,
inertias, limits and joint order agree by construction;
``tests/test_robot_export.py`` holds the committed files equal to a fresh export.
The writers are ``mjcf.py`` (``to_mjcf``) and ``urdf.py`` (``to_urdf``; where
the two formats differ is in its docstring), on the shared number format, rpy
convention and body order of ``conventions.py``; the body pairs left out of
collision checking are ``exclusions.py``'s. This module writes the three files
(``export``), makes placo's ``collisions.json`` (``to_collision_pairs_json``)
and re-exports the names its users import from here.

Run ``python -m dele_wbc.robot.export <robot>`` to regenerate the files.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .conventions import rpy_to_matrix, rpy_to_quat
from .description import Description, parse_description
from .exclusions import excluded_body_pairs
from .mjcf import to_mjcf
from .urdf import to_urdf

__all__ = [
    "excluded_body_pairs",
    "export",
    "main",
    "rpy_to_matrix",
    "rpy_to_quat",
    "to_collision_pairs_json",
    "to_mjcf",
    "to_urdf",
]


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
