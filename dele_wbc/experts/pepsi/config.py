"""``PepsiExpertConfig``: the speeds, offsets and angles of the scripted Pepsi retrieval."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PepsiExpertConfig"]


@dataclass(frozen=True)
class PepsiExpertConfig:
    """Speeds, offsets and angles of the scripted Pepsi retrieval (lengths in m, angles in rad)."""

    horizon: int = 60
    action_rate: float = 30.0
    speed: float = 0.3  # hand speed [m/s]
    angular_speed: float = 1.0  # hand rotation speed [rad/s]
    pregrasp_distance: float = 0.10
    can_pregrasp_distance: float = 0.14
    grasp_time: float = 0.45  # closed-gripper dwell [s]: the fingers' stroke and squeeze (one 15-step chunk)
    release_time: float = 0.4  # open-gripper dwell [s] (one 15-step chunk)
    pull_angle: float = np.radians(35.0)  # the bar is let go here
    open_angle: float = np.radians(70.0)  # the rail is let go here
    back_angle: float = np.radians(35.0)  # the rail is let go here on the way back
    lead_angle: float = 0.25  # door-following targets lead the door by at most this
    round_along: float = 0.08  # round-the-edge waypoints: beyond the free edge, along the leaf
    round_out: float = 0.06  # ... and off its outer face
    round_in: float = 0.10  # ... and off its inner face
    clear_distance: float = 0.12  # off the door's inner face after the rail, before the can
    close_past: float = np.radians(4.0)  # the push aims this far past closed
    lift: float = 0.02  # can lift off the shelf
    extract_clearance: float = 0.12  # can centre in front of the cabinet's front plane
    right_can_dz: float = 0.044  # right grasp above the can centre
    left_can_dz: float = -0.046  # left grasp below the can centre
    handoff_point: tuple[float, float, float] = (0.45, 0.03, 1.02)  # can centre, start base frame
    left_pregrasp: float = 0.14  # left hand's start beside the can
    left_retry_turn: float = np.radians(25.0)  # a stalled left approach turns this much and tries again
    stow_offset: tuple[float, float, float] = (-0.08, 0.22, 0.0)  # the left hand with the can, off the door's way
    bar_flip: bool = False  # the right wrist's roll on the bar (see grasp_pose); True: half a turn
    retreat_distance: float = 0.10  # back off a released part, along the approach
    retreat_clear: float = 0.05  # ... at least this far (the pads clear the part) if the rest is out of reach
    retreat_up: float = 0.17  # or up this far (past the end of the can, the rail or the bar) when stuck
    reach_tolerance: float = 0.012
    waypoint_tolerance: float = 0.03
    stall_time: float = 3.0  # a retreat or approach that stalls this long goes on from where the hand is [s]
