"""A scripted whole-body Pepsi expert that speaks the policy's chunk interface.

It reads the privileged state (``info["pepsi"]``: door angle, can positions,
seal; ``info["pepsi_config"]``: the fridge's geometry) and the measured EE
poses, chooses goal poses for both hands, and emits a 60-step ``ActionChunk``
(``chunk_from_poses``) that moves towards them at a bounded speed, like the
door expert; the environment executes ``n_exec`` steps before asking again.
When a goal leaves an arm's workspace the whole-body QP moves the chassis; the
expert never commands the base directly.

Grasps. Every grasped part is vertical (the pull bar, the door's grab rail,
the can), so every grasp has a horizontal approach direction ``u`` (heading
``psi``) and the fingers close horizontally across it: tool ``-y = u``, tool
``x = (-sin psi, cos psi, 0)`` (:func:`grasp_pose`). The bar is taken square to
the door (heading = the door angle), the rail along the leaf from its free
edge (heading = door angle - 90 degrees), the can along +x by the right hand
near its top (``right_can_dz``) and from the robot's left (heading -90
degrees) by the left hand near its bottom (``left_can_dz``): the two pad
pairs sit 60 mm apart on the can, each palm clear of the other hand's pads.

Why the door is worked from both faces: it opens towards the robot, so its
free edge sweeps in front of the right arm. The pull bar (outer face) is only
in reach for the first 30-60 degrees, and once the door is wide open the
only face the hand can reach is the inner one, where the grab rail is. So the
hand pulls the door to ``pull_angle`` by the bar, goes round the free edge
(still far from the robot there), swings the door to ``open_angle`` by the
rail, takes the can, and after the handoff swings it back by the rail to
``back_angle``, goes round the free edge again and pushes the door shut by
its bar; the seal draws it onto its stop.

Phases (right hand unless named): reach, approach, grasp (the bar), pull,
release, retreat, round_out, round_in (round the free edge), rail_reach,
rail_approach, rail_grasp, swing, rail_release, rail_retreat, rail_clear (off
the inner face, the hand turned forward so the forearm leaves the door), can_reach,
can_approach, can_grasp, lift, extract, carry (to the handoff point),
left_reach, left_approach, left_grasp (left hand), right_release,
right_retreat, rail2_reach, rail2_approach, rail2_grasp, swing_back,
rail2_release, rail2_retreat, round2_in, round2_out, bar2_reach,
bar2_approach, bar2_grasp (the bar again), push (the door shut by its bar),
bar2_release, bar2_retreat, done. Every door-following target leads the measured door angle
by at most ``lead_angle``, so a door that does not follow (sealed, blocked)
never builds up force.

Recovery, because the QP stops at joint limits rather than fail: the bar is
taken with the wrist rolled the way that keeps the pull off the wrist's limit
(``bar_flip``); a retreat that has not cleared the released part after
``stall_time`` leaves upwards instead (past the part's end); a left approach
that stalls next to the right hand turns ``left_retry_turn`` about the can and
tries again; after the handoff the left hand stows the can to the left
(``stow_offset``), out of the way of the door and of the right arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..actions import ActionChunk, chunk_from_poses
from ..controller import chassis_pose
from ..tasks.pepsi.scene import DOOR_THICKNESS, HANDLE, RAIL, RAIL_RADIUS, handle_radius, hinge_axis_point
from .door import path_towards

__all__ = ["PHASES", "PepsiExpert", "PepsiExpertConfig", "grasp_pose"]

PHASES = (
    "reach",
    "approach",
    "grasp",
    "pull",
    "release",
    "retreat",
    "round_out",
    "round_in",
    "rail_reach",
    "rail_approach",
    "rail_grasp",
    "swing",
    "rail_release",
    "rail_retreat",
    "rail_clear",
    "can_reach",
    "can_approach",
    "can_grasp",
    "lift",
    "extract",
    "carry",
    "left_reach",
    "left_approach",
    "left_grasp",
    "right_release",
    "right_retreat",
    "rail2_reach",
    "rail2_approach",
    "rail2_grasp",
    "swing_back",
    "rail2_release",
    "rail2_retreat",
    "round2_in",
    "round2_out",
    "bar2_reach",
    "bar2_approach",
    "bar2_grasp",
    "push",
    "bar2_release",
    "bar2_retreat",
    "done",
)


@dataclass(frozen=True)
class PepsiExpertConfig:
    """Speeds, offsets and angles of the scripted Pepsi retrieval (lengths in m, angles in rad)."""

    horizon: int = 60
    action_rate: float = 30.0
    speed: float = 0.3  # hand speed [m/s]
    angular_speed: float = 0.8  # hand rotation speed [rad/s]
    pregrasp_distance: float = 0.10
    can_pregrasp_distance: float = 0.14
    grasp_time: float = 0.6  # closed-gripper dwell [s]: the fingers' stroke and squeeze
    release_time: float = 0.5  # open-gripper dwell [s]
    pull_angle: float = np.radians(35.0)  # the bar is let go here
    open_angle: float = np.radians(70.0)  # the rail is let go here
    back_angle: float = np.radians(35.0)  # the rail is let go here on the way back
    lead_angle: float = 0.12  # door-following targets lead the door by at most this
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
    bar_flip: bool = True  # the right wrist's roll on the bar (see grasp_pose)
    retreat_distance: float = 0.10  # back off a released part, along the approach
    retreat_clear: float = 0.05  # ... at least this far (the pads clear the part) if the rest is out of reach
    retreat_up: float = 0.17  # or up this far (past the end of the can, the rail or the bar) when stuck
    reach_tolerance: float = 0.012
    waypoint_tolerance: float = 0.03
    stall_time: float = 3.0  # a retreat or approach that stalls this long goes on from where the hand is [s]


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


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


def _backed(pose: np.ndarray, distance: float) -> np.ndarray:
    """``pose`` moved back ``distance`` against its approach (along tool +y)."""
    out = pose.copy()
    out[:3, 3] += distance * pose[:3, 1]
    return out


class PepsiExpert:
    """Scripted Pepsi retrieval; ``act(obs, info)`` returns the next ActionChunk."""

    name = "pepsi_expert"
    privileged = True

    def __init__(self, config: PepsiExpertConfig | None = None):
        self.config = config or PepsiExpertConfig()
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.phase = "reach"
        self.phase_start = 0.0
        self._start = None
        self._goal = None
        self._left_hold = None
        self._released = None
        self._retreat_up = False
        self._left_heading = -np.pi / 2

    # ------------------------------------------------------------------ door geometry

    def _door_point(self, fridge, local, angle: float) -> np.ndarray:
        return hinge_axis_point(fridge) + _rot_z(angle) @ np.asarray(local, float)

    def _bar(self, fridge, angle: float) -> np.ndarray:
        """Bar grasp: square to the outer face at the bar's middle."""
        local = (-HANDLE.standoff, handle_radius(fridge), fridge.handle_height)
        return grasp_pose(self._door_point(fridge, local, angle), angle, self.config.bar_flip)

    def _rail(self, fridge, angle: float) -> np.ndarray:
        """Rail grasp: along the leaf from its free edge, at the rail's middle."""
        local = (DOOR_THICKNESS + RAIL.standoff, RAIL_RADIUS, fridge.handle_height)
        return grasp_pose(self._door_point(fridge, local, angle), angle - np.pi / 2)

    def _round(self, fridge, angle: float, side: str, heading: float) -> np.ndarray:
        """A waypoint beyond the free edge, off its outer (``side="out"``) or inner face."""
        cfg = self.config
        along = _rot_z(angle) @ np.array([0.0, 1.0, 0.0])
        normal = _rot_z(angle) @ np.array([1.0, 0.0, 0.0])  # inner normal
        if side == "out":
            point = self._door_point(fridge, (0.0, fridge.door_width, fridge.handle_height), angle)
            point += cfg.round_along * along - cfg.round_out * normal
        else:
            point = self._door_point(fridge, (DOOR_THICKNESS, fridge.door_width, fridge.handle_height), angle)
            point += cfg.round_along * along + cfg.round_in * normal
        return grasp_pose(point, heading)

    def _can(self, state, dz: float, heading: float) -> np.ndarray:
        point = np.array(state.can_positions[0], float)
        point[2] += dz
        return grasp_pose(point, heading)

    # ------------------------------------------------------------------ policy

    def act(self, obs: dict, info: dict) -> ActionChunk:
        cfg = self.config
        t = float(info["sim_time"])
        state, fridge = info["pepsi"], info["pepsi_config"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])
        if self._start is None:
            self._start = base
            self._left_rest = ee[0].copy()
            self._handoff = base[:3, :3] @ np.array(cfg.handoff_point) + base[:3, 3]
        for _ in range(3):  # a phase whose exit already holds passes on at once
            before = self.phase
            self._advance(t, state, fridge, ee)
            if self.phase == before:
                break
        (left_goal, left_grip), (right_goal, right_grip) = self._goals(state, fridge, ee)
        H = cfg.horizon
        poses = np.empty((H + 1, 2, 4, 4))
        poses[0] = ee
        poses[1:, 0] = path_towards(ee[0], left_goal, H, cfg.action_rate, cfg.speed, cfg.angular_speed)
        poses[1:, 1] = path_towards(ee[1], right_goal, H, cfg.action_rate, cfg.speed, cfg.angular_speed)
        gripper = np.tile(np.array([left_grip, right_grip], dtype=np.int8), (H, 1))
        return chunk_from_poses(poses, base, gripper)

    def _enter(self, phase: str, t: float, goal: np.ndarray | None = None) -> None:
        assert phase in PHASES, phase
        self.phase, self.phase_start = phase, t
        if goal is not None:
            self._goal = goal

    def _next(self, t: float, goal: np.ndarray | None = None) -> None:
        self._enter(PHASES[PHASES.index(self.phase) + 1], t, goal)

    def _advance(self, t: float, state, fridge, ee) -> None:
        """Move to the next phase when the current one's exit condition holds."""
        cfg = self.config
        left, right = ee[0][:3, 3], ee[1][:3, 3]
        dwell = t - self.phase_start
        phase = self.phase
        angle = state.door_angle
        tol, wtol = cfg.reach_tolerance, cfg.waypoint_tolerance

        def at(goal: np.ndarray, tolerance: float, hand: np.ndarray = right) -> bool:
            return bool(np.linalg.norm(hand - goal[:3, 3]) < tolerance)

        if phase == "reach" and at(_backed(self._bar(fridge, 0.0), cfg.pregrasp_distance), 2 * tol):
            self._next(t)
        elif phase in ("approach", "rail_approach", "rail2_approach", "bar2_approach"):
            grasp = self._bar(fridge, angle) if phase in ("approach", "bar2_approach") else self._rail(fridge, angle)
            if at(grasp, 0.5 * tol):
                self._next(t)
        elif phase in ("grasp", "rail_grasp", "rail2_grasp", "can_grasp", "left_grasp", "bar2_grasp") and (
            dwell >= cfg.grasp_time
        ):
            self._next(t)
            if phase == "can_grasp":
                goal = ee[1].copy()
                goal[2, 3] += cfg.lift
                self._goal = goal
        elif phase == "pull" and angle >= cfg.pull_angle:
            self._next(t, ee[1].copy())
        elif phase in ("release", "rail_release", "rail2_release", "right_release", "bar2_release") and (
            dwell >= cfg.release_time
        ):
            self._released = ee[1].copy()
            self._next(t, _backed(ee[1], cfg.retreat_distance))
        elif (
            phase in ("retreat", "rail_retreat", "rail2_retreat", "right_retreat", "bar2_retreat")
            and dwell >= cfg.stall_time
            and at(self._released, cfg.retreat_clear)
            and not self._retreat_up
        ):
            # the way back is out of reach (a joint limit): leave upwards instead, past the part's end
            self._retreat_up = True
            goal = self._released.copy()
            goal[2, 3] += cfg.retreat_up
            self._enter(phase, t, goal)
        elif phase in ("retreat", "rail_retreat", "rail2_retreat", "right_retreat", "bar2_retreat") and (
            at(self._goal, 2 * tol) or (dwell >= cfg.stall_time and not at(self._released, cfg.retreat_clear))
        ):
            self._retreat_up = False
            if phase == "retreat":
                self._next(t, self._round(fridge, angle, "out", 0.0))
            elif phase == "rail2_retreat":
                self._next(t, self._round(fridge, angle, "in", 0.0))
            elif phase == "rail_retreat":
                normal = _rot_z(angle) @ np.array([1.0, 0.0, 0.0])
                self._next(t, grasp_pose(ee[1][:3, 3] + cfg.clear_distance * normal, 0.0))
            else:
                self._next(t)
        elif phase == "round_out" and at(self._goal, wtol):
            self._next(t, self._round(fridge, angle, "in", 0.0))
        elif phase == "rail_clear" and at(self._goal, wtol):
            self._next(t)
        elif phase == "round_in" and at(self._goal, wtol):
            self._next(t)
        elif phase == "round2_in" and at(self._goal, wtol):
            self._next(t, self._round(fridge, angle, "out", 0.0))
        elif phase == "round2_out" and at(self._goal, wtol):
            self._next(t)
        elif phase == "bar2_reach" and at(_backed(self._bar(fridge, angle), cfg.pregrasp_distance), 2 * tol):
            self._next(t)
        elif phase in ("rail_reach", "rail2_reach") and at(
            _backed(self._rail(fridge, angle), cfg.pregrasp_distance), 2 * tol
        ):
            self._next(t)
        elif phase == "swing" and angle >= cfg.open_angle:
            self._next(t, ee[1].copy())
        elif phase == "swing_back" and angle <= cfg.back_angle:
            self._next(t, ee[1].copy())
        elif phase == "can_reach" and at(
            _backed(self._can(state, cfg.right_can_dz, 0.0), cfg.can_pregrasp_distance), 2 * tol
        ):
            self._next(t)
        elif phase == "can_approach" and at(self._can(state, cfg.right_can_dz, 0.0), 0.5 * tol):
            self._next(t)
        elif phase == "lift" and (at(self._goal, wtol) and dwell >= 1.0):
            goal = ee[1].copy()
            goal[0, 3] = fridge.fridge_x - cfg.extract_clearance
            self._next(t, goal)
        elif phase == "extract" and state.can_outside and at(self._goal, wtol):
            self._next(t)
        elif phase == "carry" and np.linalg.norm(state.can_positions[0] - self._handoff) < 1.5 * tol:
            self._next(t, ee[1].copy())
        elif phase == "left_reach" and at(self._left_pregrasp(state), 2 * tol, left):
            self._next(t)
        elif phase == "left_approach" and (
            at(self._can(state, cfg.left_can_dz, self._left_heading), tol, left)
            or (dwell >= cfg.stall_time and at(self._can(state, cfg.left_can_dz, self._left_heading), 2 * tol, left))
        ):
            self._left_hold = self._can(state, cfg.left_can_dz, self._left_heading)
            self._next(t)
        elif phase == "left_approach" and dwell >= cfg.stall_time and self._left_heading == -np.pi / 2:
            self._left_heading = -np.pi / 2 + cfg.left_retry_turn  # the same grasp from a little further round
            self._enter(phase, t)
        elif phase == "push" and state.seal_engaged and dwell > 0.3:
            self._next(t, ee[1].copy())

    def _left_pregrasp(self, state) -> np.ndarray:
        return _backed(self._can(state, self.config.left_can_dz, -np.pi / 2), self.config.left_pregrasp)

    def _goals(self, state, fridge, ee):
        """((left goal, left bit), (right goal, right bit)) in the current phase."""
        cfg = self.config
        phase = self.phase
        angle = state.door_angle
        lead = cfg.lead_angle
        if phase == "reach":
            right = _backed(self._bar(fridge, 0.0), cfg.pregrasp_distance), 0
        elif phase in ("approach", "grasp", "bar2_approach", "bar2_grasp"):
            right = self._bar(fridge, angle), int(phase.endswith("grasp"))
        elif phase == "bar2_reach":
            right = _backed(self._bar(fridge, angle), cfg.pregrasp_distance), 0
        elif phase == "pull":
            right = self._bar(fridge, min(angle + lead, cfg.pull_angle + 0.03)), 1
        elif phase in ("rail_reach", "rail2_reach"):
            right = _backed(self._rail(fridge, angle), cfg.pregrasp_distance), 0
        elif phase in ("rail_approach", "rail_grasp", "rail2_approach", "rail2_grasp"):
            right = self._rail(fridge, angle), int(phase.endswith("grasp"))
        elif phase == "swing":
            right = self._rail(fridge, min(angle + lead, cfg.open_angle + 0.03)), 1
        elif phase == "swing_back":
            right = self._rail(fridge, max(angle - lead, cfg.back_angle - 0.03)), 1
        elif phase == "can_reach":
            right = _backed(self._can(state, cfg.right_can_dz, 0.0), cfg.can_pregrasp_distance), 0
        elif phase in ("can_approach", "can_grasp"):
            right = self._can(state, cfg.right_can_dz, 0.0), int(phase == "can_grasp")
        elif phase in ("lift", "extract"):
            right = self._goal, 1
        elif phase == "carry":
            right = grasp_pose(self._handoff + np.array([0.0, 0.0, cfg.right_can_dz]), 0.0), 1
        elif phase in ("left_reach", "left_approach", "left_grasp"):
            right = self._goal, 1
        elif phase == "push":
            right = self._bar(fridge, max(angle - lead, -cfg.close_past)), 1
        else:  # releases, retreats, round-the-edge waypoints, done
            right = self._goal, 0
        i = PHASES.index(phase)
        if i < PHASES.index("extract"):
            left = self._left_rest, 0
        elif i < PHASES.index("left_reach"):  # waits beside the handoff point, out of the right arm's way
            wait = self._handoff + np.array([0.0, 0.0, cfg.left_can_dz])
            left = _backed(grasp_pose(wait, -np.pi / 2), cfg.left_pregrasp), 0
        elif phase == "left_reach":
            left = self._left_pregrasp(state), 0
        elif phase == "left_approach":
            left = self._can(state, cfg.left_can_dz, self._left_heading), 0
        elif i < PHASES.index("right_retreat"):
            left = self._left_hold, 1
        else:  # the can to the left, out of the right arm's and the door's way
            stow = self._left_hold.copy()
            stow[:3, 3] += np.asarray(cfg.stow_offset)
            left = stow, 1
        return left, right
