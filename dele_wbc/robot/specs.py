"""The description's records: small frozen dataclasses of bodies, joints, geoms, grippers.

``Description`` is what :func:`~dele_wbc.robot.description.parse_description`
returns: the robot's tree of ``BodySpec`` (a URDF link each, with its joints,
inertia and primitive geoms) with the chassis and grippers already expanded into
ordinary bodies, plus sites, cameras, the gripper's drive, the home posture,
collision groups and gravity compensation.

Frames: a body's ``pos``/``rpy`` place its frame in its parent's, exactly like a
URDF joint origin (R = Rz(yaw) Ry(pitch) Rx(roll)); a moving joint sits at the
body's origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RobotDescriptionError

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
]

BODY_GROUPS = ("chassis", "torso", "head", "arm_left", "arm_right", "gripper_left", "gripper_right")
SIDES = ("left", "right")


@dataclass(frozen=True)
class JointSpec:
    """One actuated joint. ``type`` is "hinge" (revolute) or "slide" (prismatic)."""

    name: str
    type: str
    axis: tuple[float, float, float]
    range: tuple[float, float]
    velocity: float
    acceleration: float
    effort: float | None
    kp: float
    kv: float
    group: str
    armature: float = 0.0
    damping: float = 0.0
    solref_limit: tuple[float, float] | None = None


@dataclass(frozen=True)
class GeomSpec:
    """A primitive collision (and visual) geom: box, sphere or capsule (MuJoCo sizes)."""

    name: str
    type: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fromto: tuple[float, ...] | None = None
    friction: tuple[float, float, float] | None = None
    solref: tuple[float, float] | None = None
    solimp: tuple[float, float, float, float, float] | None = None
    priority: int = 0


@dataclass(frozen=True)
class BodySpec:
    """A rigid body (a URDF link) and the joints that connect it to its parent."""

    name: str
    parent: str | None
    pos: tuple[float, float, float]
    rpy: tuple[float, float, float]
    joints: tuple[JointSpec, ...]
    group: str
    fixed_joint: str | None = None
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # [ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    geoms: tuple[GeomSpec, ...] = ()


@dataclass(frozen=True)
class SiteSpec:
    name: str
    body: str
    pos: tuple[float, float, float]


@dataclass(frozen=True)
class CameraSpec:
    name: str
    body: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # wxyz
    fovy: float


@dataclass(frozen=True)
class GripperSpec:
    """Two slide fingers per hand, the right finger mirroring the left by an equality.

    The drive: a position servo on the left finger (``kp``, ``kv``) whose force is
    limited to ``forcerange`` (the motor's stall force), a viscous ``damping`` on each
    finger (the motor's torque-speed line) and an ``armature`` on each (the drive's
    reflected inertia). The saturated fingers move at ``velocity`` =
    forcerange / (2 damping); each pad squeezes with half the stall force.
    """

    stroke: float
    half_opening: float
    pad_size: tuple[float, float, float]
    pad_friction: tuple[float, float, float]
    finger_mass: float
    kp: float
    kv: float
    forcerange: tuple[float, float]
    damping: float
    armature: float
    pad_solref: tuple[float, float]
    pad_solimp: tuple[float, float, float, float, float]
    pad_priority: int
    limit_solref: tuple[float, float]
    mirror_solref: tuple[float, float]
    mirror_solimp: tuple[float, float, float, float, float]
    base_pos: tuple[float, float, float]
    base_rpy: tuple[float, float, float]
    pad_depth: float

    @property
    def velocity(self) -> float:
        """No-load finger speed [m/s]: stall force over the two fingers' damping."""
        return self.forcerange[1] / (2.0 * self.damping)

    @property
    def grip_force(self) -> float:
        """Squeeze of each pad at stall [N] (the mirror equality halves the drive's force)."""
        return self.forcerange[1] / 2.0

    def finger_joints(self, side: str) -> tuple[str, str]:
        """(actuated, mirrored) finger joint names of one hand."""
        return (f"astribot_gripper_{side}_joint_L1", f"astribot_gripper_{side}_joint_R1")


@dataclass(frozen=True)
class Description:
    """A parsed, validated robot description with chassis and grippers expanded."""

    name: str
    source: Path
    bodies: tuple[BodySpec, ...]
    sites: tuple[SiteSpec, ...]
    cameras: tuple[CameraSpec, ...]
    gripper: GripperSpec
    home: dict[str, float]
    collision_pairs: tuple[tuple[str, str], ...]
    exclude_within_links: int
    gravcomp_groups: tuple[str, ...]
    chassis_joints: tuple[str, ...] = field(default=())

    def body(self, name: str) -> BodySpec:
        for body in self.bodies:
            if body.name == name:
                return body
        raise RobotDescriptionError(f"{self.source}: no body named {name!r}")

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        """Every joint, in tree (depth-first, file) order."""
        return tuple(joint for body in self.bodies for joint in body.joints)
