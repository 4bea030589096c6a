"""The whole-body controller: a QP per waypoint, with mink and placo backends."""

from .config import ControllerConfig
from .controller import WholeBodyController, base_pose, chassis_pose

__all__ = ["ControllerConfig", "WholeBodyController", "base_pose", "chassis_pose"]
