"""dele_wbc: whole-body execution of chunked end-effector policies on the Astribot S1.

The pipeline, one module each: ``actions`` (ActionChunk) -> ``controller``
(WholeBodyController, a QP per waypoint) -> ``retiming`` (TOPP-RA) ->
``execution`` (RobotInterface, MuJoCo) -> ``tasks`` (make_env, the door) ->
``eval`` (the paper's protocol). ``experts`` holds scripted policies.

Importing the package changes no environment variable: the command lines choose
the GL backend and thread counts, and rendering picks EGL where no display and
no ``MUJOCO_GL`` say otherwise (``tasks.rendering``).
"""

from .actions import ActionChunk, ActionSpec, ChunkAnchor, DeltaMode, chunk_from_poses
from .controller import ControllerConfig, WholeBodyController
from .errors import (
    ActionError,
    ConfigError,
    ControllerError,
    DeleWbcError,
    RetimingError,
    RobotDescriptionError,
    RolloutError,
    UnknownRobotError,
    UnknownTaskError,
)
from .execution import ExecutionLog, MujocoRobot, RobotInterface, execute
from .limits import JointLimits
from .plan import Plan
from .retiming import RetimingConfig, Trajectory, retime
from .robot import RobotModel, load_robot
from .state import RobotState, ScenePoses
from .tasks import make_env

__all__ = [
    "ActionChunk",
    "ActionSpec",
    "ChunkAnchor",
    "ControllerConfig",
    "DeltaMode",
    "ExecutionLog",
    "MujocoRobot",
    "RetimingConfig",
    "RobotInterface",
    "RobotModel",
    "RobotState",
    "ScenePoses",
    "Trajectory",
    "WholeBodyController",
    "chunk_from_poses",
    "execute",
    "load_robot",
    "make_env",
    "retime",
    "ActionError",
    "ConfigError",
    "ControllerError",
    "DeleWbcError",
    "JointLimits",
    "Plan",
    "RetimingError",
    "RobotDescriptionError",
    "RolloutError",
    "UnknownRobotError",
    "UnknownTaskError",
]
