"""``load_robot``: the typed description of a robot, and the models built from it.

A ``RobotModel`` knows the robot's joints and their groups, the controlled
joint set (chassis, torso, head and both arms, in that order), the limits the
controller and retimer use, the home posture, frame and camera names and the
paths of its MJCF and URDF. It builds the MuJoCo model, the pinocchio model and
the placo robot on request, and maps joint names to their indices in a MuJoCo
model (the bare robot or any scene that contains it) and in pinocchio's q.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import RobotDescriptionError, UnknownRobotError
from ..limits import JointLimits
from .description import Description, parse_description

ROBOTS_DIR_ENV = "DELE_WBC_ROBOTS"
CONTROLLED_GROUPS = ("chassis", "torso", "head", "arm_left", "arm_right")
ARM_GROUPS = ("arm_left", "arm_right")
ARM_SIDES = ("left", "right")
"""Arm order (the action layout's): ``side`` arguments take one of these."""
CAMERA_ROLES = {"head": "head", "left_wrist": "arm_left", "right_wrist": "arm_right"}
"""Camera roles and the joint group whose link carries that camera."""


def robots_root() -> Path:
    """The folder that holds ``<robot>/<robot>.toml``: $DELE_WBC_ROBOTS or the repo's robots/."""
    env = os.environ.get(ROBOTS_DIR_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "robots"


def available_robots() -> tuple[str, ...]:
    root = robots_root()
    if not root.is_dir():
        return ()
    return tuple(sorted(p.name for p in root.iterdir() if (p / f"{p.name}.toml").is_file()))


def robot_directory(name: str) -> Path:
    if not isinstance(name, str) or not name:
        raise UnknownRobotError(f"robot name must be a non-empty string, got {name!r}")
    directory = robots_root() / name
    if not (directory / f"{name}.toml").is_file():
        raise UnknownRobotError(
            f"unknown robot {name!r}: no {name}.toml under {robots_root()}; available: {list(available_robots())}"
        )
    return directory


@dataclass(frozen=True)
class MujocoIndices:
    """Where the robot's controlled joints, grippers and frames live in one MuJoCo model.

    All arrays are indexed like ``RobotModel.joint_names`` (controlled joints) or by
    arm (0 = left, 1 = right).
    """

    qpos: np.ndarray
    dof: np.ndarray
    ctrl: np.ndarray
    gripper_qpos: np.ndarray
    gripper_dof: np.ndarray
    gripper_ctrl: np.ndarray
    ee_sites: np.ndarray
    chassis_body: int


@dataclass(frozen=True)
class RobotModel:
    """A loaded robot description; see the module docstring."""

    name: str
    description: Description
    mjcf_path: Path
    urdf_path: Path
    joint_names: tuple[str, ...]
    groups: dict[str, tuple[str, ...]]
    limits: JointLimits
    home: np.ndarray
    ee_sites: tuple[str, str] = ("arm_left_tool", "arm_right_tool")
    ee_bodies: tuple[str, str] = ("astribot_arm_left_end_effector", "astribot_arm_right_end_effector")
    base_body: str = "astribot_chassis"
    torso_base_body: str = "astribot_torso_base"
    head_body: str = "astribot_head_link_2"
    cameras: tuple[str, ...] = ()
    gripper_joints: tuple[str, str] = ()
    gripper_mirror_joints: tuple[str, str] = ()
    gripper_stroke: float = 0.0
    collision_pairs: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = field(default=())

    @property
    def nq(self) -> int:
        """Number of controlled joints (chassis, torso, head, arms)."""
        return len(self.joint_names)

    def group_index(self, group: str) -> np.ndarray:
        """Indices into ``joint_names`` of one group's joints."""
        if group not in self.groups:
            raise RobotDescriptionError(f"unknown joint group {group!r}; groups: {list(self.groups)}")
        names = set(self.groups[group])
        return np.array([i for i, n in enumerate(self.joint_names) if n in names], dtype=int)

    # ------------------------------------------------------------------ models

    def build_mujoco_spec(self):
        import mujoco

        return mujoco.MjSpec.from_file(str(self.mjcf_path))

    def build_mujoco_model(self):
        import mujoco

        try:
            return mujoco.MjModel.from_xml_path(str(self.mjcf_path))
        except ValueError as exc:
            raise RobotDescriptionError(f"{self.mjcf_path}: MuJoCo cannot load it: {exc}") from exc

    def build_pinocchio_model(self):
        import pinocchio as pin

        try:
            return pin.buildModelFromUrdf(str(self.urdf_path))
        except (ValueError, RuntimeError) as exc:
            raise RobotDescriptionError(f"{self.urdf_path}: pinocchio cannot load it: {exc}") from exc

    def build_placo_robot(self):
        import placo

        return placo.RobotWrapper(str(self.urdf_path), placo.Flags.ignore_collisions)

    # ------------------------------------------------------------------ indices

    def mujoco_indices(self, model) -> MujocoIndices:
        """Indices of this robot's joints, actuators and tool sites in ``model``."""
        import mujoco

        def jid(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if i < 0:
                raise RobotDescriptionError(f"joint {name!r} of {self.name} is not in this MuJoCo model")
            return i

        def aid(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if i < 0:
                raise RobotDescriptionError(f"actuator {name!r} of {self.name} is not in this MuJoCo model")
            return i

        def sid(name: str) -> int:
            i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            if i < 0:
                raise RobotDescriptionError(f"site {name!r} of {self.name} is not in this MuJoCo model")
            return i

        joints = [jid(n) for n in self.joint_names]
        grippers = [jid(n) for n in self.gripper_joints]
        return MujocoIndices(
            qpos=np.array([model.jnt_qposadr[j] for j in joints]),
            dof=np.array([model.jnt_dofadr[j] for j in joints]),
            ctrl=np.array([aid(n) for n in self.joint_names]),
            gripper_qpos=np.array([model.jnt_qposadr[j] for j in grippers]),
            gripper_dof=np.array([model.jnt_dofadr[j] for j in grippers]),
            gripper_ctrl=np.array([aid(n) for n in self.gripper_joints]),
            ee_sites=np.array([sid(n) for n in self.ee_sites]),
            chassis_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, self.base_body),
        )

    def mujoco_indices_joints_only(self, model) -> np.ndarray:
        """qpos addresses of the controlled joints in a model that may lack actuators."""
        import mujoco

        out = []
        for name in self.joint_names:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise RobotDescriptionError(f"joint {name!r} of {self.name} is not in this MuJoCo model")
            out.append(model.jnt_qposadr[j])
        return np.array(out, dtype=int)

    def pinocchio_indices(self, model) -> np.ndarray:
        """idx_q in a pinocchio ``model`` of each controlled joint."""
        out = []
        for name in self.joint_names:
            if not model.existJointName(name):
                raise RobotDescriptionError(f"joint {name!r} is not in this pinocchio model")
            out.append(model.joints[model.getJointId(name)].idx_q)
        return np.array(out, dtype=int)

    # ------------------------------------------------------------------ roles
    # Tasks, the controller and the evaluation ask for the robot's parts by role,
    # never by name, so that no robot name leaves ``robots/`` and this package.

    @property
    def geom_prefix(self) -> str:
        """The prefix every body (and named geom) of the robot starts with, e.g. ``"astribot_"``.

        The longest common prefix of the body names, cut after its last ``_``.
        """
        prefix = os.path.commonprefix([b.name for b in self.description.bodies])
        return prefix[: prefix.rfind("_") + 1] if "_" in prefix else prefix

    def geoms(self) -> tuple[str, ...]:
        """Names of all the robot's collision geoms, in body order."""
        return tuple(g.name for b in self.description.bodies for g in b.geoms)

    def geom_ids(self, model) -> frozenset[int]:
        """Ids of every geom of the robot in a compiled ``model`` (a scene that contains it).

        A geom counts when its own name or its body's name starts with
        :attr:`geom_prefix` (robot MJCFs may leave visual geoms unnamed).
        """
        prefix = self.geom_prefix
        return frozenset(
            g
            for g in range(model.ngeom)
            if model.geom(g).name.startswith(prefix) or model.body(model.geom_bodyid[g]).name.startswith(prefix)
        )

    def hand_geoms(self, side: str) -> tuple[str, ...]:
        """Collision geoms of one hand: its gripper's geoms (the pads) and the palm.

        The palm is every geom of the body the gripper is mounted on (the tool link).
        """
        group = f"gripper_{_check_side(side)}"
        bodies = [b for b in self.description.bodies if b.group == group]
        names = {b.name for b in bodies}
        mounts = {b.parent for b in bodies if b.parent not in names}
        return tuple(g.name for b in self.description.bodies if b.name in names or b.name in mounts for g in b.geoms)

    def hand_bodies(self, side: str) -> tuple[str, ...]:
        """The bodies of one gripper (its base and fingers)."""
        group = f"gripper_{_check_side(side)}"
        return tuple(b.name for b in self.description.bodies if b.group == group)

    def pad_geoms(self, side: str) -> tuple[str, str]:
        """The finger pads of one gripper, ``(L, R)``: the geoms of the bodies its two
        finger joints (:attr:`gripper_joints`, :attr:`gripper_mirror_joints`) move."""
        i = ARM_SIDES.index(_check_side(side))
        pads = []
        for joint in (self.gripper_joints[i], self.gripper_mirror_joints[i]):
            body = next(b for b in self.description.bodies if any(j.name == joint for j in b.joints))
            if len(body.geoms) != 1:
                raise RobotDescriptionError(
                    f"finger body {body.name!r} of the {side} gripper has {len(body.geoms)} geoms, expected one pad"
                )
            pads.append(body.geoms[0].name)
        return pads[0], pads[1]

    def camera(self, role: str) -> str:
        """The name of the camera that plays ``role`` (one of :data:`CAMERA_ROLES`).

        ``"head"`` is the camera on a head link, ``"left_wrist"`` / ``"right_wrist"``
        the camera on a link of that arm.

        Raises:
            RobotDescriptionError: an unknown role, or no (or several) cameras play it.
        """
        if role not in CAMERA_ROLES:
            raise RobotDescriptionError(f"unknown camera role {role!r}; roles: {list(CAMERA_ROLES)}")
        group = CAMERA_ROLES[role]
        groups = {b.name: b.group for b in self.description.bodies}
        found = [c.name for c in self.description.cameras if groups.get(c.body) == group]
        if len(found) != 1:
            raise RobotDescriptionError(
                f"{self.name}: {len(found)} cameras on {group} links ({found}); role {role!r} needs one"
            )
        return found[0]

    def geom_names(self, groups: tuple[str, ...]) -> tuple[str, ...]:
        """Collision geoms of the bodies in ``groups`` (a gripper counts as its arm)."""
        wanted = set(groups)
        return tuple(
            geom.name
            for body in self.description.bodies
            if body.group.replace("gripper_", "arm_") in wanted
            for geom in body.geoms
        )


def _check_side(side: str) -> str:
    if side not in ARM_SIDES:
        raise RobotDescriptionError(f"unknown side {side!r}; sides: {list(ARM_SIDES)}")
    return side


def _collision_groups(desc: Description) -> tuple[tuple[tuple[str, ...], tuple[str, ...]], ...]:
    """Geom-name pairs for self-collision avoidance; grippers count as their arm."""
    from .exclusions import excluded_body_pairs

    excluded = {frozenset(p) for p in excluded_body_pairs(desc)}
    geoms_of: dict[str, list[tuple[str, str]]] = {}
    for body in desc.bodies:
        group = body.group.replace("gripper_", "arm_")
        for geom in body.geoms:
            geoms_of.setdefault(group, []).append((body.name, geom.name))
    pairs = []
    for a, b in desc.collision_pairs:
        # keep the pair of groups, minus geom pairs on bodies that never collide
        left = tuple(g for _, g in geoms_of.get(a, []))
        right = tuple(g for _, g in geoms_of.get(b, []))
        if not left or not right:
            continue
        body_of = {g: bn for bn, g in geoms_of.get(a, []) + geoms_of.get(b, [])}
        if any(frozenset((body_of[x], body_of[y])) in excluded for x in left for y in right):
            # split into single-geom rows so excluded combinations are left out
            for x in left:
                keep = tuple(y for y in right if frozenset((body_of[x], body_of[y])) not in excluded)
                if keep:
                    pairs.append(((x,), keep))
        else:
            pairs.append((left, right))
    return tuple(pairs)


def load_robot(name: str = "astribot_s1") -> RobotModel:
    """Load a robot the project ships, by name; raise a typed error if it cannot.

    Raises:
        UnknownRobotError: no such robot under ``robots_root()``.
        RobotDescriptionError: its description, MJCF or URDF is missing or malformed.
    """
    directory = robot_directory(name)
    desc = parse_description(directory / f"{name}.toml")
    mjcf_path, urdf_path = directory / f"{name}.xml", directory / f"{name}.urdf"
    for path in (mjcf_path, urdf_path):
        if not path.is_file():
            raise RobotDescriptionError(
                f"{path} is missing; regenerate it with `python -m dele_wbc.robot.export {name}`"
            )
    joints = {j.name: j for j in desc.joints}
    groups: dict[str, tuple[str, ...]] = {}
    for joint in desc.joints:
        groups.setdefault(joint.group, ())
        groups[joint.group] += (joint.name,)
    missing = [g for g in CONTROLLED_GROUPS if g not in groups]
    if missing:
        raise RobotDescriptionError(f"{desc.source}: no joints in groups {missing}")
    controlled = tuple(n for g in CONTROLLED_GROUPS for n in groups[g])
    specs = [joints[n] for n in controlled]
    limits = JointLimits(
        names=controlled,
        lower=np.array([j.range[0] for j in specs]),
        upper=np.array([j.range[1] for j in specs]),
        velocity=np.array([j.velocity for j in specs]),
        acceleration=np.array([j.acceleration for j in specs]),
    )
    missing_home = [n for n in controlled if n not in desc.home]
    if missing_home:
        raise RobotDescriptionError(f"{desc.source}: [home] lacks joints {missing_home}")
    home = np.array([desc.home[n] for n in controlled])
    inside = (limits.lower <= home) & (home <= limits.upper)
    outside = [n for n, ok in zip(controlled, inside, strict=True) if not ok]
    if outside:
        raise RobotDescriptionError(f"{desc.source}: home posture outside the limits for {outside}")
    return RobotModel(
        name=name,
        description=desc,
        mjcf_path=mjcf_path,
        urdf_path=urdf_path,
        joint_names=controlled,
        groups=groups,
        limits=limits,
        home=home,
        cameras=tuple(c.name for c in desc.cameras),
        gripper_joints=tuple(desc.gripper.finger_joints(s)[0] for s in ("left", "right")),
        gripper_mirror_joints=tuple(desc.gripper.finger_joints(s)[1] for s in ("left", "right")),
        gripper_stroke=desc.gripper.stroke,
        collision_pairs=_collision_groups(desc),
    )
