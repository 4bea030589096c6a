"""A scripted whole-body door expert that speaks the policy's chunk interface.

It reads the privileged door state (``info``: door and lever angles, the door's
geometry) and the measured EE poses, chooses goal poses for both hands, and
emits a 60-step ``ActionChunk`` (incremental deltas in the chunk-start chassis
frame, made with ``chunk_from_poses``) that moves towards them at a bounded
speed. The environment runs it through the same controller and retimer as a
learned policy and executes ``n_exec`` steps before asking again (receding
horizon).

The door has a closer: let go, it swings shut and re-latches. So one hand
always holds it, and the hands hand the door over. Phases:

1. reach (right): to 12 cm in front of the lever grip, tool along the door
   normal, fingers closing vertically; 2. approach: onto the grip; 3. grasp:
   close; 4. turn: rotate about the lever's pivot until the latch is released;
5. push: swing the door about its hinge while holding the lever turned, to
   ``release_door_angle``, while the left hand leaves its tuck for a point
   ``left_staging`` farther off the leaf than its push point (from the turn on);
   6. left_reach: the right hand holds the door there while the left hand
   closes in to ``fingertip_standoff`` off the leaf's face, ``push_radius`` from
   the hinge; 7. left_press: the left
   fingertips press on the leaf and take the door over (both hands follow it
   a little further open); 8. release: the right gripper opens; 9. retreat: the
   right hand backs off and returns to its start pose; 10. push_leaf: the left
   hand swings the door to ``open_angle``; 11. hold it there against the closer
   (the task's success needs 3 s beyond 45 degrees).

A grasp that misses is tried again: an approach that stalls (the fingers on
the lever instead of around it) for ``approach_timeout``, a grasp whose tool
site ends farther than ``grasp_tolerance`` from the grip, or a grip lost while
turning sends the right hand back to ``reach`` with the gripper open, and it
approaches again. ``first_grasp_offset`` shifts the first approach's target
(zero by default): demonstrations of that recovery, for learning
(``dele.collect --miss``); ``rehearsing`` says when the expert is on that
deliberately wrong path.

Every door-following target leads the measured door angle by at most
``lead_angle``, so a door that does not move (still latched, jammed) never
builds up force. When the door's reach leaves the arm's workspace, the
whole-body QP moves the chassis: the expert never commands the base directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..actions import ActionChunk
from ..controller import chassis_pose
from ..tasks.door.config import LEVER_RANGE, DoorConfig
from ..tasks.door.scene import GRASP_OFFSET, LATCH_EDGE_Y, LEAF_THICKNESS
from .motion import chunk_towards, rot_z

PHASES = (
    "reach",
    "approach",
    "grasp",
    "turn",
    "push",
    "left_reach",
    "left_press",
    "release",
    "retreat",
    "push_leaf",
    "hold",
)


@dataclass(frozen=True)
class DoorExpertConfig:
    """Speeds, offsets and angles of the scripted door opening."""

    horizon: int = 60
    action_rate: float = 30.0
    speed: float = 0.32  # hand speed [m/s]
    angular_speed: float = 1.0  # hand rotation speed [rad/s]
    pregrasp_distance: float = 0.12
    grasp_time: float = 0.8  # closed gripper dwell before turning [s]: the fingers' stroke and squeeze
    lever_goal: float = LEVER_RANGE[1]
    release_door_angle: float = 0.22  # the right hand holds the door here for the handover [rad]
    takeover_angle: float = 0.04  # the left hand pushes this much further before the right lets go [rad]
    takeover_time: float = 0.5  # both hands on the door at least this long [s]
    release_time: float = 0.7  # open-gripper dwell before retreating [s]: the fingers' stroke
    retreat_distance: float = 0.10  # back off the lever along -x [m]
    push_radius: float = 0.32  # left push point distance from the hinge [m]
    fingertip_standoff: float = 0.035  # tool site to the leaf face while pushing [m]
    left_staging: float = (
        0.12  # the left hand waits this much farther off the leaf while the right turns and pushes [m]
    )
    push_depth: float = 0.03  # how far the push target sits inside the face [m]: the closer's load
    open_angle: float = 0.95  # door angle to hold [rad] (45 deg = 0.785)
    lead_angle: float = 0.15  # door-following targets lead the door by this [rad]
    reach_tolerance: float = 0.012
    approach_timeout: float = 2.5  # an approach not on the grip by then has stalled [s]
    grasp_tolerance: float = 0.02  # tool site to the grip after the grasp, and while turning [m]
    first_grasp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world shift of the first approach [m]
    tuck_offset: tuple[float, float, float] = (-0.22, 0.04, -0.12)  # left hand, base frame [m]


def _about(point: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The rigid motion that rotates by R about an axis through ``point``."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = point - R @ point
    return T


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(axis) / np.linalg.norm(axis) * angle).as_matrix()


class DoorExpert:
    """Scripted door opening; ``act(obs, info)`` returns the next ActionChunk."""

    name = "door_expert"
    privileged = True

    def __init__(self, config: DoorExpertConfig | None = None):
        self.config = config or DoorExpertConfig()
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.phase = "reach"
        self.phase_start = 0.0
        self._tuck = None
        self._hold_goal = None
        self.attempts = 0  # approaches started

    @property
    def rehearsing(self) -> bool:
        """Whether the last chunk was on the first approach's shifted path (``first_grasp_offset``)."""
        return self.attempts == 1 and self.phase in ("approach", "grasp") and any(self.config.first_grasp_offset)

    def _grasp_target(self) -> np.ndarray:
        """The grip pose the approach aims at: the first attempt's shifted by ``first_grasp_offset``."""
        if self.attempts != 1:
            return self._grasp0
        target = self._grasp0.copy()
        target[:3, 3] += self.config.first_grasp_offset
        return target

    # ------------------------------------------------------------------ geometry

    def _geometry(self, door_config: DoorConfig):
        hinge = np.array([door_config.wall_x + LEAF_THICKNESS, LATCH_EDGE_Y + door_config.door_width, 0.0])
        return hinge

    def _grasp_pose(self, handle_pose_closed: np.ndarray, x_sign: float) -> np.ndarray:
        """Tool site on the grip, tool axis into the door (+x), fingers closing vertically."""
        T = np.eye(4)
        x = np.array([0.0, 0.0, x_sign])
        y = np.array([-1.0, 0.0, 0.0])
        T[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
        T[:3, 3] = handle_pose_closed[:3, 3]
        return T

    def _door_motion(self, hinge: np.ndarray, angle: float) -> np.ndarray:
        return _about(np.array([hinge[0], hinge[1], 0.0]), rot_z(angle))

    # ------------------------------------------------------------------ policy

    def act(self, obs: dict, info: dict) -> ActionChunk:
        cfg = self.config
        t = float(info["sim_time"])
        door = info["door"]
        dcfg = info["door_config"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])  # the chassis joints come first
        hinge = self._geometry(dcfg)
        if self._tuck is None:
            left_in_base = np.linalg.inv(base) @ ee[0]
            left_in_base[:3, 3] += cfg.tuck_offset
            self._tuck = left_in_base
            self._right_rest = np.linalg.inv(base) @ ee[1]
            # the handle at rest (door and lever closed), from the first observation
            self._handle0 = np.array(door.handle_pose)
            self._grasp0 = self._grasp_pose(self._handle0, float(np.sign(ee[1][2, 0]) or 1.0))
            # the left hand pushes with the same approach, its own tool x sign
            self._left_push0 = self._grasp_pose(self._handle0, float(np.sign(ee[0][2, 0]) or 1.0))
            pivot = self._handle0[:3, 3] - GRASP_OFFSET * self._handle0[:3, 0]
            self._pivot, self._lever_axis = pivot, self._handle0[:3, 2]
        lever_turn = _about(self._pivot, _axis_angle(self._lever_axis, cfg.lever_goal))
        self._advance(t, door, ee, hinge, lever_turn)
        right_goal, grip = self._right_goal(door, hinge, base, lever_turn)
        left_goal = self._left_goal(door, hinge, base)
        return chunk_towards(ee, (left_goal, right_goal), (0, grip), base, cfg)

    def _enter(self, phase: str, t: float) -> None:
        assert phase in PHASES, phase
        self.phase, self.phase_start = phase, t
        self.attempts += phase == "approach"

    def _advance(self, t, door, ee, hinge, lever_turn) -> None:
        """Move to the next phase when the current one's exit condition holds."""
        cfg = self.config
        left, right = ee[0][:3, 3], ee[1][:3, 3]
        pregrasp = self._grasp0.copy()
        pregrasp[0, 3] -= cfg.pregrasp_distance
        # the grip where it is now (it turns with the lever and swings with the door)
        off_grip = np.linalg.norm(right - np.asarray(door.handle_pose)[:3, 3])
        dwell = t - self.phase_start
        phase = self.phase
        if phase == "reach" and np.linalg.norm(right - pregrasp[:3, 3]) < 0.02:
            self._enter("approach", t)
        elif phase == "approach" and np.linalg.norm(right - self._grasp_target()[:3, 3]) < 0.006:
            self._enter("grasp", t)
        elif phase == "approach" and dwell >= cfg.approach_timeout:
            self._enter("reach", t)  # stalled on the lever: back off, open, and try again
        elif phase == "grasp" and dwell >= cfg.grasp_time:
            self._enter("turn" if off_grip <= cfg.grasp_tolerance else "reach", t)
        elif phase == "turn" and off_grip > cfg.grasp_tolerance:
            self._enter("reach", t)  # the grip slipped out of the fingers
        elif phase == "turn" and not door.latched and door.lever_angle > 0.5 * cfg.lever_goal:
            self._enter("push", t)
        elif phase == "push" and door.door_angle >= cfg.release_door_angle:
            self._enter("left_reach", t)
        elif phase == "left_reach":
            goal = self._push_pose(hinge, door.door_angle, cfg.fingertip_standoff)
            if np.linalg.norm(left - goal[:3, 3]) < 0.015:
                self._enter("left_press", t)
        elif (
            phase == "left_press"
            and dwell >= cfg.takeover_time
            and door.door_angle >= cfg.release_door_angle + cfg.takeover_angle
        ):
            self._enter("release", t)
            self._hold_goal = ee[1].copy()
        elif phase == "release" and dwell >= cfg.release_time:
            self._enter("retreat", t)
            self._hold_goal = ee[1].copy()
            self._hold_goal[0, 3] -= cfg.retreat_distance
        elif phase == "retreat" and np.linalg.norm(right - self._hold_goal[:3, 3]) < 0.02:
            self._enter("push_leaf", t)
        elif phase == "push_leaf" and door.door_angle >= cfg.open_angle - 0.05:
            self._enter("hold", t)

    def _right_goal(self, door, hinge, base, lever_turn):
        """The right hand's goal and gripper bit in the current phase."""
        cfg = self.config
        grasp0 = self._grasp0
        phase = self.phase
        if phase == "reach":
            pregrasp = grasp0.copy()
            pregrasp[0, 3] -= cfg.pregrasp_distance
            return pregrasp, 0
        if phase == "approach":
            return self._grasp_target(), 0
        if phase == "grasp":
            return self._grasp_target(), 1
        if phase == "turn":
            return lever_turn @ grasp0, 1
        if phase in ("push", "left_reach", "left_press"):
            limit = cfg.release_door_angle + (cfg.takeover_angle if phase == "left_press" else 0.0)
            phi = min(door.door_angle + cfg.lead_angle, limit + 0.02)
            return self._door_motion(hinge, phi) @ lever_turn @ grasp0, 1
        if phase in ("release", "retreat"):
            return self._hold_goal, 0
        return base @ self._right_rest, 0

    def _left_goal(self, door, hinge, base):
        """The left hand's goal: tucked until the handover, then on the leaf."""
        cfg = self.config
        phase = self.phase
        if phase in ("turn", "push") and cfg.left_staging > 0:
            # on its way while the right hand works: left_reach then only closes the staging gap
            return self._push_pose(hinge, door.door_angle, cfg.fingertip_standoff + cfg.left_staging)
        if PHASES.index(phase) < PHASES.index("left_reach"):
            return base @ self._tuck
        if phase == "left_reach":
            return self._push_pose(hinge, door.door_angle, cfg.fingertip_standoff)
        if phase in ("left_press", "release", "retreat"):
            limit = cfg.release_door_angle + cfg.takeover_angle + 0.02
        else:
            limit = cfg.open_angle
        phi = min(door.door_angle + cfg.lead_angle, limit)
        return self._push_pose(hinge, phi, cfg.fingertip_standoff - cfg.push_depth)

    def _push_pose(self, hinge, phi, standoff):
        """Left tool site ``standoff`` off the leaf's robot-side face, ``push_radius`` from the hinge."""
        cfg = self.config
        T = self._left_push0.copy()
        closed_face = np.array([hinge[0] - LEAF_THICKNESS, hinge[1] - cfg.push_radius, T[2, 3]])
        T[:3, 3] = closed_face + standoff * np.array([-1.0, 0.0, 0.0])
        return self._door_motion(hinge, phi) @ T
