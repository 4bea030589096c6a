"""Read the door's state and its contacts from MuJoCo data.

Ids are resolved once per model (:func:`door_ids`) so that :func:`door_state`
costs a few array reads in the control loop. Both read ``mjData`` as the last
``mj_forward``/``mj_step`` left it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import DeleWbcError
from ..contacts import equal_by_value
from .config import LATCH_ENGAGEMENT

__all__ = [
    "LATCHED_MAX_DOOR_ANGLE",
    "DoorIds",
    "DoorModelError",
    "DoorState",
    "door_ids",
    "door_state",
]

# Beyond this door angle [rad] the bolt can no longer be behind the keeper: the
# keeper is blocked by contact at about 0.07 degrees, and its far face is passed
# at about 0.9 degrees for any width in range.
LATCHED_MAX_DOOR_ANGLE = 0.01


class DoorModelError(DeleWbcError, LookupError):
    """A model lacks an element of the door scene (it was not built with ``add_door``)."""


@dataclass(frozen=True)
class DoorIds:
    """Addresses of the door's joints, bodies and site in one compiled model."""

    hinge_qpos: int
    hinge_dof: int
    lever_qpos: int
    lever_dof: int
    bolt_qpos: int
    bolt_dof: int
    retractor_qpos: int
    leaf_body: int
    lever_body: int
    handle_site: int


@dataclass(frozen=True, eq=False)
class DoorState:
    """The door's state at one instant.

    Attributes:
        door_angle: hinge angle [rad]; 0 closed, positive open (away from the robot).
        door_velocity: hinge angular velocity [rad/s].
        lever_angle: lever angle [rad]; 0 at rest, positive turned down (releasing).
        lever_velocity: lever angular velocity [rad/s].
        bolt_position: bolt retraction [m]; 0 fully out, positive retracted: what
            the lever's retractor pulled in plus ``bolt_pushed``.
        bolt_pushed: how far the bolt is pushed in beyond the retractor [m]:
            by the keeper on its bevel as a door swings shut, or by force.
        latched: the bolt is still behind the keeper:
            ``bolt_position < LATCH_ENGAGEMENT and door_angle < LATCHED_MAX_DOOR_ANGLE``.
        handle_pose: 4x4 world pose of ``door_handle_site`` (x along the grip
            towards its free end, z the door normal towards the robot).
    """

    door_angle: float
    door_velocity: float
    lever_angle: float
    lever_velocity: float
    bolt_position: float
    bolt_pushed: float
    latched: bool
    handle_pose: np.ndarray

    __eq__ = equal_by_value


def door_ids(model: mujoco.MjModel) -> DoorIds:
    """Resolve the door's ids in ``model`` once.

    Raises:
        DoorModelError: a door joint, body or site is missing.
    """

    def find(kind: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise DoorModelError(f"the model has no {kind.name[6:].lower()} {name!r}")
        return i

    hinge, lever, bolt, retractor = (
        find(mujoco.mjtObj.mjOBJ_JOINT, n)
        for n in ("door_hinge", "door_lever_hinge", "door_bolt_slide", "door_retractor_slide")
    )
    return DoorIds(
        hinge_qpos=int(model.jnt_qposadr[hinge]),
        hinge_dof=int(model.jnt_dofadr[hinge]),
        lever_qpos=int(model.jnt_qposadr[lever]),
        lever_dof=int(model.jnt_dofadr[lever]),
        bolt_qpos=int(model.jnt_qposadr[bolt]),
        bolt_dof=int(model.jnt_dofadr[bolt]),
        retractor_qpos=int(model.jnt_qposadr[retractor]),
        leaf_body=find(mujoco.mjtObj.mjOBJ_BODY, "door_leaf"),
        lever_body=find(mujoco.mjtObj.mjOBJ_BODY, "door_lever"),
        handle_site=find(mujoco.mjtObj.mjOBJ_SITE, "door_handle_site"),
    )


def door_state(model: mujoco.MjModel, data: mujoco.MjData, ids: DoorIds | None = None) -> DoorState:
    """The door's state in ``data``; pass ``ids`` from :func:`door_ids` in a loop."""
    ids = door_ids(model) if ids is None else ids
    door_angle = float(data.qpos[ids.hinge_qpos])
    pushed = float(data.qpos[ids.bolt_qpos])
    bolt = float(data.qpos[ids.retractor_qpos]) + pushed
    pose = np.eye(4)
    pose[:3, :3] = data.site_xmat[ids.handle_site].reshape(3, 3)
    pose[:3, 3] = data.site_xpos[ids.handle_site]
    return DoorState(
        door_angle=door_angle,
        door_velocity=float(data.qvel[ids.hinge_dof]),
        lever_angle=float(data.qpos[ids.lever_qpos]),
        lever_velocity=float(data.qvel[ids.lever_dof]),
        bolt_position=bolt,
        bolt_pushed=pushed,
        latched=bool(bolt < LATCH_ENGAGEMENT and door_angle < LATCHED_MAX_DOOR_ANGLE),
        handle_pose=pose,
    )
