"""A scripted whole-body Pepsi expert that speaks the policy's chunk interface.

It reads the privileged state (``info["pepsi"]``: door angle, can positions,
seal; ``info["pepsi_config"]``: the fridge's geometry) and the measured EE
poses, chooses goal poses for both hands, and emits a 60-step ``ActionChunk``
(``chunk_from_poses``) that moves towards them at a bounded speed, like the
door expert; the environment executes ``n_exec`` steps before asking again.
When a goal leaves an arm's workspace the whole-body QP moves the chassis; the
expert never commands the base directly.

Why the door is worked from both faces: it opens towards the robot, so its
free edge sweeps in front of the right arm. The pull bar (outer face) is only
in reach for the first 30-60 degrees, and once the door is wide open the
only face the hand can reach is the inner one, where the grab rail is. So the
hand pulls the door to ``pull_angle`` by the bar, goes round the free edge
(still far from the robot there), swings the door to ``open_angle`` by the
rail, takes the can, and after the handoff swings it back by the rail to
``back_angle``, goes round the free edge again and pushes the door shut by
its bar; the seal draws it onto its stop.

Modules, one concept each:

- ``config``: ``PepsiExpertConfig``, the speeds, offsets and angles.
- ``grasps``: the grasp poses and waypoints on the bar, the rail, the free
  edge and the can (pure functions of the fridge's geometry and the door angle).
- ``phases``: ``PHASES``, the phase sequence.
- ``expert``: ``PepsiExpert``, the phase machine (exit conditions, goals per
  phase, recovery rules) and its chunks.
"""

from .config import PepsiExpertConfig
from .expert import PepsiExpert
from .grasps import backed, bar_pose, can_pose, door_point, edge_waypoint, grasp_pose, rail_pose, rot_z
from .phases import PHASES

__all__ = [
    "PHASES",
    "PepsiExpert",
    "PepsiExpertConfig",
    "backed",
    "bar_pose",
    "can_pose",
    "door_point",
    "edge_waypoint",
    "grasp_pose",
    "rail_pose",
    "rot_z",
]
