"""``PepsiExpert``: the scripted Pepsi retrieval as a phase machine (see the package
docstring for the plan, :mod:`.phases` for the sequence, :mod:`.grasps` for the poses).

At each call it advances the phase while the current one's exit condition holds,
chooses goal poses for both hands in the phase, and emits a chunk that moves
towards them at a bounded speed (``path_towards``). Every door-following target
leads the measured door angle by at most ``lead_angle``, so a door that does not
follow (sealed, blocked) never builds up force.

Every grasp of the right hand has the same roll (``bar_flip`` off), so that the
hand never turns over between two of them.

Recovery, because the QP stops at joint limits rather than fail: a retreat that
has not cleared the released part after ``stall_time`` leaves upwards instead
(past the part's end); a left approach that stalls next to the right hand turns
``left_retry_turn`` about the can and tries again; after the handoff the left hand stows the can to the left
(``stow_offset``), out of the way of the door and of the right arm.
"""

from __future__ import annotations

import numpy as np

from ...actions import ActionChunk
from ...controller import chassis_pose
from ..motion import chunk_towards
from .config import PepsiExpertConfig
from .grasps import backed, bar_pose, can_pose, edge_waypoint, grasp_pose, rail_pose, rot_z
from .phases import PHASES

__all__ = ["PepsiExpert"]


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

    # ------------------------------------------------------------------ grasps (see .grasps)

    def _bar(self, fridge, angle: float) -> np.ndarray:
        return bar_pose(fridge, angle, self.config.bar_flip)

    def _rail(self, fridge, angle: float) -> np.ndarray:
        return rail_pose(fridge, angle)

    def _round(self, fridge, angle: float, side: str, heading: float) -> np.ndarray:
        cfg = self.config
        return edge_waypoint(
            fridge, angle, side, heading, cfg.round_along, cfg.round_out if side == "out" else cfg.round_in
        )

    def _can(self, state, dz: float, heading: float) -> np.ndarray:
        return can_pose(state.can_positions[0], dz, heading)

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
        return chunk_towards(ee, (left_goal, right_goal), (left_grip, right_grip), base, cfg)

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

        if phase == "reach" and at(backed(self._bar(fridge, 0.0), cfg.pregrasp_distance), 2 * tol):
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
            self._next(t, backed(ee[1], cfg.retreat_distance))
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
                normal = rot_z(angle) @ np.array([1.0, 0.0, 0.0])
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
        elif phase == "bar2_reach" and at(backed(self._bar(fridge, angle), cfg.pregrasp_distance), 2 * tol):
            self._next(t)
        elif phase in ("rail_reach", "rail2_reach") and at(
            backed(self._rail(fridge, angle), cfg.pregrasp_distance), 2 * tol
        ):
            self._next(t)
        elif phase == "swing" and angle >= cfg.open_angle:
            self._next(t, ee[1].copy())
        elif phase == "swing_back" and angle <= cfg.back_angle:
            self._next(t, ee[1].copy())
        elif phase == "can_reach" and at(
            backed(self._can(state, cfg.right_can_dz, 0.0), cfg.can_pregrasp_distance), 2 * tol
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
        return backed(self._can(state, self.config.left_can_dz, -np.pi / 2), self.config.left_pregrasp)

    def _goals(self, state, fridge, ee):
        """((left goal, left bit), (right goal, right bit)) in the current phase."""
        cfg = self.config
        phase = self.phase
        angle = state.door_angle
        lead = cfg.lead_angle
        if phase == "reach":
            right = backed(self._bar(fridge, 0.0), cfg.pregrasp_distance), 0
        elif phase in ("approach", "grasp", "bar2_approach", "bar2_grasp"):
            right = self._bar(fridge, angle), int(phase.endswith("grasp"))
        elif phase == "bar2_reach":
            right = backed(self._bar(fridge, angle), cfg.pregrasp_distance), 0
        elif phase == "pull":
            right = self._bar(fridge, min(angle + lead, cfg.pull_angle + 0.03)), 1
        elif phase in ("rail_reach", "rail2_reach"):
            right = backed(self._rail(fridge, angle), cfg.pregrasp_distance), 0
        elif phase in ("rail_approach", "rail_grasp", "rail2_approach", "rail2_grasp"):
            right = self._rail(fridge, angle), int(phase.endswith("grasp"))
        elif phase == "swing":
            right = self._rail(fridge, min(angle + lead, cfg.open_angle + 0.03)), 1
        elif phase == "swing_back":
            right = self._rail(fridge, max(angle - lead, cfg.back_angle - 0.03)), 1
        elif phase == "can_reach":
            right = backed(self._can(state, cfg.right_can_dz, 0.0), cfg.can_pregrasp_distance), 0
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
            left = backed(grasp_pose(wait, -np.pi / 2), cfg.left_pregrasp), 0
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
