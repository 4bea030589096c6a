"""Robot descriptions: the TOML source, its MJCF/URDF exports and ``load_robot``."""

from .description import Description, parse_description
from .model import MujocoIndices, RobotModel, available_robots, load_robot

__all__ = ["Description", "MujocoIndices", "RobotModel", "available_robots", "load_robot", "parse_description"]
