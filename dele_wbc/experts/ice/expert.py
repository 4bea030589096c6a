"""A scripted whole-body add-ice expert that speaks the policy's chunk interface.

It reads the privileged state (``info["ice"]``: lid angle, scoop and cup poses,
cube counts; ``info["ice_config"]``: the scene's geometry) and the measured EE
poses, chooses goal poses for both hands, and emits a 60-step ``ActionChunk``
(``chunk_from_poses``) that moves towards them at a bounded speed, as the other
experts do; the whole-body QP moves the chassis when a goal leaves an arm's
workspace. Tool frames as :func:`~dele_wbc.experts.microwave.tool_pose`'s:
tool ``-y`` the approach, tool ``x`` the closing direction.

The right hand works the scoop, the left the lid, then the cup.
A phase that has not ended after ``phase_timeout`` moves on (but the waits for the
other hand).

- right: ``reach`` 8 cm behind the scoop's handle, ``approach`` along it, ``grasp``
  its end between pads on its top and bottom (their 60 mm along the handle bear
  the bowl's moment), ``lift`` the scoop 20 cm and wait there for the lid open
  and the cup held; ``over_bin`` (nose down by ``dip_pitch``, the lip above the
  free floor at the bin's front), ``dip`` (the lip just above the floor),
  ``drag`` it on into the pile towards the back wall, ``level`` it (nose up,
  rising), ``raise`` it above the rim; with fewer than ``scoopful`` cubes in
  the bowl, scoop again beside the last furrow (``scoop_offsets``); ``stage``
  above the pouring place until the cup is there, ``to_cup`` (the bowl over
  the cup), ``tilt`` (cubes onto the lip), ``pour`` (nose down by
  ``pour_pitch``), ``unpour``; ``return`` above its rest, ``lower`` onto it,
  ``release``, ``retreat``, ``rest``;
- left: ``under_lip`` (the closed fingertips under the lid's lip), ``lift_lid``
  along the lid's arc (the target leads the measured lid angle by
  ``lead_angle``) to ``lid_open_angle``, where the stay holds it, ``back_off`` (and
  lift again if the lid fell back short of it); ``cup_above`` and ``cup_reach``
  10 cm in front of the cup, ``cup_approach``, ``cup_grasp``, ``cup_lift`` and
  ``cup_hold`` it where it stood (clear of the scooping arm) until the bowl is
  out of the bin; ``cup_out`` in front of the bin, ``cup_in`` to the pouring
  place, ``cup_wait`` for the pour; ``cup_back``, ``cup_down`` onto the counter,
  ``cup_release``, ``cup_retreat``; then the lid (:meth:`IceExpert._hook`): ``lid_side``,
  ``lid_over``, ``lid_hook`` (the closed fingertips behind its edge, beside the bar),
  ``lid_pull`` it back to ``lid_release_angle``, below every lid's stay, ``lid_leave``
  while it falls shut; ``rest``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ...actions import ActionChunk
from ...controller import chassis_pose
from ...tasks.ice.scene import (
    BIN_OUTER,
    BIN_WALL,
    BOWL_INNER,
    BOWL_WALL,
    CUP_HEIGHT,
    HANDLE,
    LID_BAR,
    LID_GAP,
    LID_LIP,
    LID_OVERHANG,
    LID_THICKNESS,
    bin_origin,
)
from ..microwave import tool_pose
from ..motion import chunk_towards
from .config import LEFT_PHASES, RIGHT_PHASES, IceExpertConfig

__all__ = ["IceExpert"]

FINGER_HALF = 0.014  # half the closed fingers' extent across the closing direction [m] (the pads' width)


def _pitch(pose: np.ndarray, angle: float) -> np.ndarray:
    """``pose`` turned by ``angle`` about its own y axis (for the scoop: nose down for angle > 0)."""
    T = pose.copy()
    T[:3, :3] = pose[:3, :3] @ Rotation.from_rotvec([0.0, angle, 0.0]).as_matrix()
    return T


def _about_hinge(hinge: np.ndarray, angle: float, point: np.ndarray) -> np.ndarray:
    """``point`` turned with the lid by ``angle`` about the hinge axis (+y through ``hinge``)."""
    R = Rotation.from_rotvec([0.0, angle, 0.0]).as_matrix()
    return hinge + R @ (np.asarray(point) - hinge)


class IceExpert:
    """Scripted add-ice task; ``act(obs, info)`` returns the next ActionChunk."""

    name = "ice_expert"
    privileged = True

    def __init__(self, config: IceExpertConfig | None = None):
        self.config = config or IceExpertConfig()
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.left, self.right = "under_lip", "reach"
        self.left_start = self.right_start = 0.0
        self._geometry = None
        self._scoop_in_hand = None
        self._cup_in_hand = None
        self._attempt = 0

    # ------------------------------------------------------------------ geometry (first observation)

    def _setup(self, obs: dict, info: dict) -> None:
        cfg = self.config
        st, c = info["ice"], info["ice_config"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])
        self._rest = (np.linalg.inv(base) @ ee[0], np.linalg.inv(base) @ ee[1])
        self._h = c.counter_height
        origin = bin_origin(c)
        self._bin = origin
        self._hinge = origin + [BIN_OUTER[0], 0.0, BIN_OUTER[2] + LID_GAP]
        self._rim = origin[2] + BIN_OUTER[2]
        # right: the handle from its end, along it, the pads closing on its top and bottom, so
        # that the pads' length bears the bowl's moment about the grip
        scoop = np.asarray(st.scoop_pose)
        self._scoop0 = scoop
        grip = BOWL_INNER[0] / 2 + BOWL_WALL + HANDLE[0] - cfg.handle_grip
        handle = scoop @ np.array([-grip, 0.0, HANDLE[3], 1.0])
        self._handle = tool_pose(handle[:3], scoop[:3, 0], scoop[:3, 2], ee[1])
        # left: the closed fingertips under the lip, pointing +x, the pads side by side along y
        lip = np.array([origin[0] - LID_LIP, origin[1] + 0.05, self._rim + LID_GAP])
        site = lip + [LID_LIP - 0.008 - cfg.tip_reach, 0.0, -0.0135 - cfg.lip_clearance]
        self._under_lip = tool_pose(site, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], ee[0])
        # left, to close: the closed fingertips down, hooked over the lid's edge beside its bar
        self._hook_y = origin[1] + LID_BAR[1] / 2 + 0.03
        self._beside_lid = origin[1] + BIN_OUTER[1] / 2 + LID_OVERHANG + 0.08
        self._hook_down = tool_pose(np.zeros(3), [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], ee[0])
        # left: the cup from the front, closing across it
        cup = np.asarray(st.cup_pose)
        self._cup0 = cup
        grasp = cup[:3, 3] + [0.0, 0.0, cfg.cup_grasp_height]
        self._cup_grasp = tool_pose(grasp, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], ee[0])
        self._geometry = True

    # ------------------------------------------------------------------ policy

    def act(self, obs: dict, info: dict) -> ActionChunk:
        cfg = self.config
        if self._geometry is None:
            self._setup(obs, info)
        t = float(info["sim_time"])
        st = info["ice"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])
        self._advance_left(t, st, ee)
        self._advance_right(t, st, ee)
        left_goal, left_grip = self._left_goal(st, base)
        right_goal, right_grip = self._right_goal(st, base)
        return chunk_towards(ee, (left_goal, right_goal), (left_grip, right_grip), base, cfg)

    def _near(self, ee: np.ndarray, goal: np.ndarray, tol: float | None = None) -> bool:
        return float(np.linalg.norm(ee[:3, 3] - goal[:3, 3])) < (tol or self.config.reach_tolerance)

    def _enter_left(self, phase: str, t: float) -> None:
        assert phase in LEFT_PHASES, phase
        self.left, self.left_start = phase, t

    def _enter_right(self, phase: str, t: float) -> None:
        assert phase in RIGHT_PHASES, phase
        self.right, self.right_start = phase, t

    def _next(self, phases: tuple[str, ...], phase: str) -> str:
        return phases[min(phases.index(phase) + 1, len(phases) - 1)]

    def _advance_left(self, t: float, st, ee: np.ndarray) -> None:
        cfg, phase, dwell, hand = self.config, self.left, t - self.left_start, ee[0]
        goal, _ = self._left_goal(st, np.eye(4))
        done = {
            # the controller keeps the fingertips 12 mm short of the goal: lift from there
            "under_lip": self._near(hand, goal, 0.015),
            "lift_lid": st.lid_angle >= cfg.lid_open_angle - 0.05,
            "back_off": self._near(hand, goal, 0.02),
            "cup_above": self._near(hand, goal, 0.03),
            "cup_reach": self._near(hand, goal, 0.02),
            "cup_approach": self._near(hand, goal, 0.006),
            "cup_grasp": dwell >= cfg.grasp_time,
            "cup_lift": self._near(hand, goal, 0.015),
            # the cup stays clear of the scooping arm until the bowl is out of the bin
            "cup_hold": RIGHT_PHASES.index(self.right) >= RIGHT_PHASES.index("stage"),
            "cup_out": self._near(hand, goal, 0.015),
            "cup_in": self._near(hand, goal, 0.012),
            "cup_wait": RIGHT_PHASES.index(self.right) >= RIGHT_PHASES.index("return"),
            "cup_back": self._near(hand, goal, 0.015),
            "cup_down": self._near(hand, goal, 0.006) or st.cup_on_counter,
            "cup_release": dwell >= cfg.release_time,
            "cup_retreat": self._near(hand, goal, 0.02),
            "lid_side": self._near(hand, goal, 0.03),
            "lid_over": self._near(hand, goal, 0.02),
            "lid_hook": abs(hand[1, 3] - goal[1, 3]) < 0.015,  # over the lid's top face: the pull presses it there
            "lid_pull": st.lid_angle < cfg.lid_release_angle,
            "lid_leave": self._near(hand, goal, 0.03),
        }.get(phase, False)
        if phase == "back_off" and done and st.lid_angle < cfg.lid_open_angle - 0.15:
            self._enter_left("under_lip", t)  # the lid fell back short of its opening angle: lift it again
            return
        if phase == "cup_grasp" and done:
            self._cup_in_hand = np.linalg.inv(hand) @ np.asarray(st.cup_pose)
        if phase != "rest" and (done or (phase not in ("cup_hold", "cup_wait") and dwell > cfg.phase_timeout)):
            self._enter_left(self._next(LEFT_PHASES, phase), t)

    def _advance_right(self, t: float, st, ee: np.ndarray) -> None:
        cfg, phase, dwell, hand = self.config, self.right, t - self.right_start, ee[1]
        goal, _ = self._right_goal(st, np.eye(4))
        cup_held = LEFT_PHASES.index(self.left) >= LEFT_PHASES.index("cup_hold")
        cup_placed = LEFT_PHASES.index(self.left) >= LEFT_PHASES.index("cup_wait")
        late = dwell > cfg.phase_timeout  # a wait's own goal given up on: the other hand's still counts
        done = {
            "reach": self._near(hand, goal, 0.02),
            "approach": self._near(hand, goal, 0.006),
            "grasp": dwell >= cfg.grasp_time,
            "lift": (self._near(hand, goal, 0.015) or late) and cup_held and st.lid_angle > 1.3,
            "over_bin": self._near(hand, goal, 0.015),
            "dip": self._near(hand, goal, 0.012),
            "drag": self._near(hand, goal, 0.004) or dwell >= cfg.drag_time,  # to the wall, or as far as it goes
            "level": self._near(hand, goal, 0.012) or dwell >= 1.5,
            "raise": self._near(hand, goal, 0.025),  # waypoints in the air: the laden arm sags 2 cm
            "stage": (self._near(hand, goal, 0.025) or late) and cup_placed,
            "to_cup": self._near(hand, goal, 0.012),
            "tilt": self._near(hand, goal, 0.012),
            "pour": dwell >= cfg.pour_time and self._near(hand, goal, 0.02),
            "unpour": self._near(hand, goal, 0.015),
            "return": self._near(hand, goal, 0.025),
            "lower": self._near(hand, goal, 0.006) or st.scoop_on_counter,
            "release": dwell >= cfg.release_time,
            "retreat": self._near(hand, goal, 0.02),
        }.get(phase, False)
        if phase in ("grasp", "raise", "unpour") and done:  # the grip as it is: a drag or a pour turns it
            self._scoop_in_hand = np.linalg.inv(hand) @ np.asarray(st.scoop_pose)
        if phase == "raise" and done and st.cubes_in_bowl < cfg.scoopful and self._attempt + 1 < len(cfg.scoop_offsets):
            self._attempt += 1  # too few: scoop again, beside the last furrow
            self._enter_right("over_bin", t)
            return
        waits = phase in ("lift", "stage")
        if phase != "rest" and (done or (not waits and dwell > cfg.phase_timeout)):
            self._enter_right(self._next(RIGHT_PHASES, phase), t)

    # ------------------------------------------------------------------ goals

    def _hand_for_scoop(self, scoop: np.ndarray) -> np.ndarray:
        """The right hand's pose that puts the held scoop at ``scoop``."""
        offset = self._scoop_in_hand
        if offset is None:  # not yet measured: the nominal grasp
            offset = np.linalg.inv(self._handle) @ self._scoop0
        return scoop @ np.linalg.inv(offset)

    def _hand_for_cup(self, cup: np.ndarray) -> np.ndarray:
        offset = self._cup_in_hand
        if offset is None:
            offset = np.linalg.inv(self._cup_grasp) @ self._cup0
        return cup @ np.linalg.inv(offset)

    def _scoop_at(self, position, pitch: float = 0.0) -> np.ndarray:
        """The scoop's origin at ``position``, its axis along +x, pitched nose down by ``pitch``."""
        T = np.eye(4)
        T[:3, 3] = position
        return _pitch(T, pitch)

    def _scoop_rest(self, height: float) -> np.ndarray:
        """The scoop as it lay, ``height`` above its rest [m]."""
        T = self._scoop0.copy()
        T[2, 3] += height
        return T

    def _scoop_by_lip(self, lip, pitch: float) -> np.ndarray:
        """The scoop pitched nose down by ``pitch`` with its lip's bottom edge at ``lip``."""
        T = self._scoop_at(np.zeros(3), pitch)
        T[:3, 3] = np.asarray(lip, float) - T[:3, :3] @ [BOWL_INNER[0] / 2 + BOWL_WALL, 0.0, 0.0]
        return T

    def _pour_cup(self) -> np.ndarray:
        """The cup held at the pouring place, upright, in front of the bin."""
        cfg = self.config
        T = np.eye(4)
        T[:3, 3] = [self._bin[0] - cfg.cup_pour_x, self._bin[1] + cfg.cup_pour_y, self._h + cfg.cup_pour_height]
        return T

    def _cup_lifted(self, x: float | None = None) -> np.ndarray:
        """The cup held up where it stood (or at ``x``), upright."""
        T = self._cup0.copy()
        T[:3, :3] = np.eye(3)
        T[2, 3] = self._h + self.config.cup_carry
        if x is not None:
            T[0, 3] = x
        return T

    def _left_goal(self, st, base: np.ndarray) -> tuple[np.ndarray, int]:
        cfg, phase = self.config, self.left
        if phase == "under_lip":
            return self._under_lip, 1
        if phase == "lift_lid":
            phi = min(st.lid_angle + cfg.lead_angle, cfg.lid_open_angle + 0.05)
            T = self._under_lip.copy()
            T[:3, 3] = _about_hinge(self._hinge, phi, T[:3, 3])
            return T, 1
        if phase == "back_off":
            T = self._under_lip.copy()
            T[:3, 3] = _about_hinge(self._hinge, cfg.lid_open_angle, T[:3, 3]) - [0.12, 0.0, 0.0]
            return T, 1
        if phase in ("cup_above", "cup_reach"):  # above the stand-off first: the hand comes down to it
            T = self._cup_grasp.copy()
            T[:3, 3] += cfg.cup_pregrasp * T[:3, 1] + [0.0, 0.0, 0.15 if phase == "cup_above" else 0.0]
            return T, 0
        if phase == "cup_approach":
            return self._cup_grasp, 0
        if phase == "cup_grasp":
            return self._cup_grasp, 1
        if phase in ("cup_lift", "cup_hold"):
            return self._hand_for_cup(self._cup_lifted()), 1
        if phase in ("cup_out", "cup_back"):
            return self._hand_for_cup(self._cup_lifted(self._pour_cup()[0, 3])), 1
        if phase in ("cup_in", "cup_wait"):
            return self._hand_for_cup(self._pour_cup()), 1
        if phase in ("cup_down", "cup_release"):
            down = self._cup0.copy()
            down[2, 3] += 0.003
            return self._hand_for_cup(down), int(phase == "cup_down")
        if phase == "cup_retreat":
            T = self._cup_grasp.copy()
            T[:3, 3] += cfg.cup_pregrasp * T[:3, 1]
            return T, 0
        if phase in ("lid_side", "lid_over", "lid_hook", "lid_pull", "lid_leave"):
            return self._hook(st.lid_angle, phase), 1
        return base @ self._rest[0], 0

    def _hook(self, lid_angle: float, phase: str) -> np.ndarray:
        """The left hand's closed fingertips down on the lid's top-face side by its front edge and
        bar: level with that place beside the lid, in front of it (``lid_side``), then beside it
        (``lid_over``); in over the lid (``lid_hook``); pulling it shut along its arc ahead of the
        measured angle (``lid_pull``); up and back once it falls (``lid_leave``)."""
        cfg = self.config
        angle = {
            "lid_pull": max(lid_angle - cfg.lead_angle, cfg.lid_release_angle - 0.1),
            "lid_leave": cfg.lid_release_angle,
        }.get(phase, lid_angle)
        clear = FINGER_HALF + (-cfg.hook_press if phase == "lid_pull" else cfg.hook_clearance)
        shut = [-(BIN_OUTER[0] + LID_LIP) + cfg.hook_depth, 0.0, LID_THICKNESS + clear]  # in the lid's frame
        tip = self._hinge + Rotation.from_rotvec([0.0, angle, 0.0]).as_matrix() @ np.asarray(shut)
        tip[1] = self._beside_lid if phase in ("lid_side", "lid_over") else self._hook_y
        if phase == "lid_side":
            tip[0] -= 0.12
        T = self._hook_down.copy()
        T[:3, 3] = tip + [0.0, 0.0, cfg.tip_reach]
        if phase == "lid_leave":
            T[:3, 3] += [-0.08, 0.0, 0.10]
        return T

    def _right_goal(self, st, base: np.ndarray) -> tuple[np.ndarray, int]:
        cfg, phase = self.config, self.right
        if phase == "reach":
            T = self._handle.copy()
            T[:3, 3] += cfg.pregrasp_distance * T[:3, 1]
            return T, 0
        if phase == "approach":
            return self._handle, 0
        if phase == "grasp":
            return self._handle, 1
        front, y = self._bin[0] + BIN_WALL, self._bin[1] + cfg.scoop_offsets[self._attempt]
        floor = self._bin[2] + BIN_WALL
        carry_z = self._rim + cfg.carry_height
        dip = np.array([front + cfg.dip_x, y, floor + cfg.lip_above_floor])
        if phase == "lift":
            p = self._scoop0[:3, 3] + [0.0, 0.0, cfg.scoop_lift]
            return self._hand_for_scoop(self._scoop_at(p)), 1
        if phase == "over_bin":
            return self._hand_for_scoop(self._scoop_by_lip(dip + [0.0, 0.0, carry_z - dip[2]], cfg.dip_pitch)), 1
        if phase == "dip":
            return self._hand_for_scoop(self._scoop_by_lip(dip, cfg.dip_pitch)), 1
        dragged = dip + [cfg.drag_distance, 0.0, 0.0]
        if phase == "drag":
            return self._hand_for_scoop(self._scoop_by_lip(dragged, cfg.dip_pitch)), 1
        if phase == "level":  # nose up about its origin, rising 3 cm: what lies on the floor stays
            origin = self._scoop_by_lip(dragged, cfg.dip_pitch)[:3, 3] + [0.0, 0.0, 0.03]
            return self._hand_for_scoop(self._scoop_at(origin, -0.1)), 1
        if phase == "raise":
            origin = self._scoop_by_lip(dragged, cfg.dip_pitch)[:3, 3]
            return self._hand_for_scoop(self._scoop_at([origin[0] - 0.03, y, carry_z], -0.1)), 1
        # over the cup where it is (the left hand holds it near, not at, its place)
        cup = np.asarray(st.cup_pose)[:3, 3] if phase in ("to_cup", "tilt", "pour") else self._pour_cup()[:3, 3]
        over_cup = cup + [-cfg.pour_setback, 0.0, CUP_HEIGHT + cfg.pour_clearance]
        if phase == "stage":  # above the pouring place, while the cup comes in under it
            return self._hand_for_scoop(self._scoop_at(over_cup + [0.0, 0.0, cfg.stage_height], -0.1)), 1
        if phase == "to_cup":
            return self._hand_for_scoop(self._scoop_at(over_cup, -0.1)), 1
        if phase == "tilt":  # short of the pouring angle: the cubes rest on the lip
            return self._hand_for_scoop(self._scoop_at(over_cup, cfg.tilt_pitch)), 1
        if phase == "pour":
            return self._hand_for_scoop(self._scoop_at(over_cup, cfg.pour_pitch)), 1
        if phase == "unpour":  # level again, rising: the bowl's floor swings down clear of the cup's hand
            return self._hand_for_scoop(self._scoop_at(over_cup + [0.0, 0.0, cfg.unpour_rise], 0.0)), 1
        if phase == "return":
            return self._hand_for_scoop(self._scoop_rest(cfg.scoop_lift)), 1
        if phase in ("lower", "release"):
            return self._hand_for_scoop(self._scoop_rest(0.003)), int(phase == "lower")
        if phase == "retreat":
            T = self._hand_for_scoop(self._scoop0)
            T[:3, 3] += [0.0, 0.0, cfg.pregrasp_distance]
            return T, 0
        return base @ self._rest[1], 0
