"""dele_wbc: whole-body execution of chunked end-effector policies on the Astribot S1."""

from .errors import (
    ActionError,
    ConfigError,
    ControllerError,
    DeleWbcError,
    RetimingError,
    RobotDescriptionError,
    UnknownRobotError,
    UnknownTaskError,
)
from .limits import JointLimits
from .plan import Plan

__all__ = [
    "ActionError",
    "ConfigError",
    "ControllerError",
    "DeleWbcError",
    "JointLimits",
    "Plan",
    "RetimingError",
    "RobotDescriptionError",
    "UnknownRobotError",
    "UnknownTaskError",
]
