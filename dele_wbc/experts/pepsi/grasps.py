"""The Pepsi expert's grasp poses and waypoints: pure functions of the fridge's
geometry (``PepsiConfig``), the door angle and the can's position (world frame).

Every grasped part is vertical (the pull bar, the door's grab rail, the can),
so every grasp has a horizontal approach direction ``u`` (heading ``psi``) and
the fingers close horizontally across it: tool ``-y = u``, tool
``x = (-sin psi, cos psi, 0)`` (:func:`grasp_pose`). The bar is taken square to
the door (heading = the door angle, :func:`bar_pose`), the rail along the leaf
from its free edge (heading = door angle - 90 degrees, :func:`rail_pose`), the
can (:func:`can_pose`) along +x by the right hand near its top
(``right_can_dz``) and from the robot's left (heading -90 degrees) by the left
hand near its bottom (``left_can_dz``): the two pad pairs sit 60 mm apart on
the can, each palm clear of the other hand's pads. The hand goes round the
door's free edge by :func:`edge_waypoint`, off its outer or inner face.
"""

from __future__ import annotations

import numpy as np

from ...tasks.pepsi.scene import DOOR_THICKNESS, HANDLE, RAIL, RAIL_RADIUS, handle_radius, hinge_axis_point
from ..motion import rot_z

__all__ = ["backed", "bar_pose", "can_pose", "door_point", "edge_waypoint", "grasp_pose", "rail_pose", "rot_z"]


def grasp_pose(point: np.ndarray, heading: float, flip: bool = False) -> np.ndarray:
    """Tool pose with the tool site at ``point``, approaching along heading ``heading``
    (about +z from +x) with the fingers closing horizontally across it; ``flip`` turns
    the hand half a turn about its approach (the same grasp, the wrist rolled the other way)."""
    u = np.array([np.cos(heading), np.sin(heading), 0.0])
    x = np.array([-np.sin(heading), np.cos(heading), 0.0]) * (-1.0 if flip else 1.0)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, -u, np.cross(x, -u)])
    T[:3, 3] = point
    return T


def backed(pose: np.ndarray, distance: float) -> np.ndarray:
    """``pose`` moved back ``distance`` against its approach (along tool +y)."""
    out = pose.copy()
    out[:3, 3] += distance * pose[:3, 1]
    return out


def door_point(fridge, local, angle: float) -> np.ndarray:
    """The world position of ``local`` (door frame at the hinge axis, floor height) with the door at ``angle``."""
    return hinge_axis_point(fridge) + rot_z(angle) @ np.asarray(local, float)


def bar_pose(fridge, angle: float, flip: bool = False) -> np.ndarray:
    """Bar grasp: square to the outer face at the bar's middle."""
    local = (-HANDLE.standoff, handle_radius(fridge), fridge.handle_height)
    return grasp_pose(door_point(fridge, local, angle), angle, flip)


def rail_pose(fridge, angle: float) -> np.ndarray:
    """Rail grasp: along the leaf from its free edge, at the rail's middle."""
    local = (DOOR_THICKNESS + RAIL.standoff, RAIL_RADIUS, fridge.handle_height)
    return grasp_pose(door_point(fridge, local, angle), angle - np.pi / 2)


def edge_waypoint(fridge, angle: float, side: str, heading: float, along: float, off: float) -> np.ndarray:
    """A waypoint ``along`` beyond the free edge (along the leaf) and ``off`` off its
    outer (``side="out"``) or inner face, approaching along ``heading``."""
    leaf = rot_z(angle) @ np.array([0.0, 1.0, 0.0])
    normal = rot_z(angle) @ np.array([1.0, 0.0, 0.0])  # inner normal
    if side == "out":
        point = door_point(fridge, (0.0, fridge.door_width, fridge.handle_height), angle)
        point += along * leaf - off * normal
    else:
        point = door_point(fridge, (DOOR_THICKNESS, fridge.door_width, fridge.handle_height), angle)
        point += along * leaf + off * normal
    return grasp_pose(point, heading)


def can_pose(centre, dz: float, heading: float) -> np.ndarray:
    """Can grasp ``dz`` above the can's centre ``centre``, approaching along ``heading``."""
    point = np.array(centre, float)
    point[2] += dz
    return grasp_pose(point, heading)
