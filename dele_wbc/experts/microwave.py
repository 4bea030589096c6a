"""A scripted whole-body microwave expert that speaks the policy's chunk interface.

It reads the privileged state (``info["microwave"]``: door angle, catch,
package pose, heating; ``info["microwave_config"]``: the scene's geometry) and
the measured EE poses, chooses goal poses for both hands, and emits a 60-step
``ActionChunk`` (``chunk_from_poses``) that moves towards them at a bounded
speed, as the door expert does; the environment executes ``n_exec`` steps
before asking again. When a goal leaves an arm's workspace the whole-body QP
moves the chassis; the expert never commands the base.

Tool frames: tool ``-y`` is the approach direction, tool ``x`` the direction
the fingers close along (:func:`tool_pose`; of the two signs, the one nearer
the hand's current orientation).

The two arms work at once, each through its own phases, with three waits:

- left: ``reach`` 8 cm in front of the door's recessed grip, ``approach`` onto
  it (one finger in the pocket, one past the free edge, closing across the
  lip), ``grasp``, ``pull`` the door open about its hinge to ``open_angle``
  (the target leads the measured door angle by at most ``lead_angle``, so the
  catch's 11-20 N pull builds up from the arm's tracking error), ``release``,
  ``retreat`` off the front face, ``wait`` beside the open door, 6 cm off its
  front face, ``push_radius`` from the hinge, until the right hand is out of
  the cavity; ``push`` the door shut with the open fingertips (the target
  ``push_depth`` inside the face, leading the door), ``press`` on past closed
  until the catch engages, ``back_off``, ``rest``;
- right: ``reach`` 10 cm behind the package along its long side, ``approach``,
  ``grasp`` its rear end across the 30 mm side, ``lift`` it 2 cm clear of the
  counter to the carrying height; wait for the door to be open; ``withdraw``
  towards the robot (clear of the panel), ``align`` in front of the cavity
  (the package turned square to it), ``insert`` it over the turntable,
  ``lower`` it to 3 mm above the glass, ``release``, ``exit`` the cavity,
  ``to_button`` in front of the start button; wait for the catch; ``press``
  the button with the closed fingertips past its stop, ``hold`` until heating,
  then ``done`` (back off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..actions import ActionChunk
from ..controller import chassis_pose
from ..tasks.microwave.scene import (
    BUTTON_POS,
    DOOR_GAP,
    DOOR_HINGE,
    GRIP,
    GRIP_HEIGHT,
    PACKAGE_HALF,
    TURNTABLE_CENTRE,
    TURNTABLE_TOP,
)
from .motion import chunk_towards

__all__ = ["LEFT_PHASES", "RIGHT_PHASES", "MicrowaveExpert", "MicrowaveExpertConfig", "tool_pose"]

LEFT_PHASES = ("reach", "approach", "grasp", "pull", "release", "retreat", "wait", "push", "press",
               "back_off", "rest")  # fmt: skip
RIGHT_PHASES = ("reach", "approach", "grasp", "lift", "withdraw", "align", "insert", "lower", "release",
                "exit", "to_button", "press", "hold", "done")  # fmt: skip


@dataclass(frozen=True)
class MicrowaveExpertConfig:
    """Speeds, offsets and angles of the scripted popcorn task (metres, radians, seconds)."""

    horizon: int = 60
    action_rate: float = 30.0
    speed: float = 0.25  # hand speed [m/s]
    angular_speed: float = 0.8  # hand rotation speed [rad/s]
    pregrasp_distance: float = 0.08  # the left's stand-off from the grip before approaching
    grasp_time: float = 0.8  # closed-gripper dwell: the fingers' 0.54 s stroke and squeeze
    release_time: float = 0.7  # open-gripper dwell: the fingers' 0.56 s opening
    open_angle: float = 1.40  # the door is pulled to 80 degrees (the stage needs 60)
    lead_angle: float = 0.15  # door-following targets lead the door by this [rad]
    retreat_distance: float = 0.08
    push_radius: float = 0.28  # the left's push point from the hinge [m]
    wait_standoff: float = 0.06  # tool site to the door's front face while waiting [m]
    fingertip_standoff: float = 0.035  # tool site to the face when the fingertips touch [m]
    push_depth: float = 0.03  # how far inside the face the push target sits [m]
    close_overshoot: float = 0.03  # the last push aims this far past closed [rad]
    package_pregrasp: float = 0.10  # the right's stand-off behind the package [m]
    grasp_inset: float = 0.025  # tool site from the package's rear face [m]
    grasp_height: float = 0.02  # tool site above the package's centre [m]
    carry_clearance: float = 0.02  # package bottom above the turntable while carried [m]
    withdraw_x: float = -0.19  # tool x while withdrawing and aligning, cabinet frame [m]
    lower_to: float = 0.003  # package bottom above the glass when let go [m]
    exit_x: float = -0.14  # tool x after leaving the cavity, cabinet frame [m]
    button_standoff: float = 0.08  # fingertips in front of the button's cap while waiting [m]
    press_depth: float = 0.010  # fingertips past the cap's rest face [m] (the stop is at 6 mm)
    press_time: float = 0.3  # the press is held at least this long [s]
    reach_tolerance: float = 0.012


def tool_pose(position, approach, closing, reference: np.ndarray) -> np.ndarray:
    """4x4 tool pose at ``position``: ``-y`` along ``approach``, ``x`` along +-``closing``,
    the sign that rotates least from ``reference`` (3x3 or 4x4)."""
    a = np.asarray(approach, float) / np.linalg.norm(approach)
    c = np.asarray(closing, float)
    c = c - (c @ a) * a
    c /= np.linalg.norm(c)
    ref = Rotation.from_matrix(np.asarray(reference)[:3, :3])
    best, best_angle = None, np.inf
    for sign in (1.0, -1.0):
        x, y = sign * c, -a
        R = np.column_stack([x, y, np.cross(x, y)])
        angle = (Rotation.from_matrix(R) * ref.inv()).magnitude()
        if angle < best_angle:
            best, best_angle = R, angle
    T = np.eye(4)
    T[:3, :3] = best
    T[:3, 3] = position
    return T


def _door_motion(hinge: np.ndarray, angle: float) -> np.ndarray:
    """The rigid motion of the door leaf at ``angle`` (about -z through ``hinge``)."""
    c, s = np.cos(-angle), np.sin(-angle)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = hinge - T[:3, :3] @ hinge
    return T


class MicrowaveExpert:
    """Scripted popcorn task; ``act(obs, info)`` returns the next ActionChunk."""

    name = "microwave_expert"
    privileged = True

    def __init__(self, config: MicrowaveExpertConfig | None = None):
        self.config = config or MicrowaveExpertConfig()
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.left, self.right = "reach", "reach"
        self.left_start = self.right_start = 0.0
        self._geometry = None

    # ------------------------------------------------------------------ geometry (first observation)

    def _setup(self, obs: dict, info: dict) -> None:
        cfg = self.config
        mw, mc = info["microwave"], info["microwave_config"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])
        self._cab = np.array([mc.microwave_x, mc.microwave_y, mc.counter_height])
        self._hinge = self._cab + [DOOR_HINGE[0] - DOOR_GAP, DOOR_HINGE[1], 0.0]
        self._rest = (np.linalg.inv(base) @ ee[0], np.linalg.inv(base) @ ee[1])
        # left: the grip at rest (door closed), approach +x, closing across the lip (+y)
        grip = np.asarray(mw.grip_pose)
        self._grip0 = tool_pose(grip[:3, 3], grip[:3, 0], grip[:3, 1], ee[0])
        face_x = self._hinge[0] - GRIP.thickness
        push = np.array([face_x, self._hinge[1] - cfg.push_radius, mc.counter_height + GRIP_HEIGHT])
        self._push0 = tool_pose(push, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], ee[0])  # fingers one above the other
        # right: the package's long side is its approach, its 30 mm side the closing direction
        pkg = np.asarray(mw.package_pose)
        a, c = pkg[:3, 0].copy(), pkg[:3, 1].copy()
        if a[0] < 0.0:  # approach from the robot's side
            a, c = -a, -c
        grasp = pkg[:3, 3] - (PACKAGE_HALF[0] - cfg.grasp_inset) * a + [0.0, 0.0, cfg.grasp_height]
        self._pkg_grasp = tool_pose(grasp, a, c, ee[1])
        self._pkg_offset = np.linalg.inv(self._pkg_grasp) @ pkg  # the package in the tool frame
        carry_z = self._cab[2] + TURNTABLE_TOP + cfg.carry_clearance + PACKAGE_HALF[2] + cfg.grasp_height
        self._carry_z = carry_z
        inside = self._cab + [TURNTABLE_CENTRE[0] - (PACKAGE_HALF[0] - cfg.grasp_inset), TURNTABLE_CENTRE[1], 0.0]
        self._insert = tool_pose([inside[0], inside[1], carry_z], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], self._pkg_grasp)
        button = self._cab + np.asarray(BUTTON_POS)
        self._button = button
        press_x = button[0] - 0.008 - 0.03  # the cap's face (8 mm proud), the pads' half length
        self._button_wait = tool_pose(
            [press_x - cfg.button_standoff, button[1], button[2]], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], ee[1]
        )
        self._button_press = self._button_wait.copy()
        self._button_press[0, 3] = press_x + cfg.press_depth
        self._geometry = True

    # ------------------------------------------------------------------ policy

    def act(self, obs: dict, info: dict) -> ActionChunk:
        cfg = self.config
        if self._geometry is None:
            self._setup(obs, info)
        t = float(info["sim_time"])
        mw = info["microwave"]
        ee = np.asarray(obs["ee_poses"])
        base = chassis_pose(np.asarray(obs["q"])[:3])
        self._advance_left(t, mw, ee)
        self._advance_right(t, mw, ee)
        left_goal, left_grip = self._left_goal(mw, base)
        right_goal, right_grip = self._right_goal(mw, base)
        return chunk_towards(ee, (left_goal, right_goal), (left_grip, right_grip), base, cfg)

    def _near(self, ee: np.ndarray, goal: np.ndarray, tol: float | None = None) -> bool:
        return float(np.linalg.norm(ee[:3, 3] - goal[:3, 3])) < (tol or self.config.reach_tolerance)

    def _enter_left(self, phase: str, t: float) -> None:
        assert phase in LEFT_PHASES, phase
        self.left, self.left_start = phase, t

    def _enter_right(self, phase: str, t: float) -> None:
        assert phase in RIGHT_PHASES, phase
        self.right, self.right_start = phase, t

    def _advance_left(self, t: float, mw, ee: np.ndarray) -> None:
        cfg, phase, dwell, hand = self.config, self.left, t - self.left_start, ee[0]
        right_out = RIGHT_PHASES.index(self.right) >= RIGHT_PHASES.index("to_button")
        if phase == "reach" and self._near(hand, self._pregrip(), 0.02):
            self._enter_left("approach", t)
        elif phase == "approach" and self._near(hand, self._grip0, 0.006):
            self._enter_left("grasp", t)
        elif phase == "grasp" and dwell >= cfg.grasp_time:
            self._enter_left("pull", t)
        elif phase == "pull" and mw.door_angle >= cfg.open_angle - 0.05:
            self._enter_left("release", t)
        elif phase == "release" and dwell >= cfg.release_time:
            self._enter_left("retreat", t)
            self._left_hold = hand.copy()
            self._left_hold[:3, 3] += cfg.retreat_distance * hand[:3, 1]  # tool +y: away from the face
        elif phase == "retreat" and self._near(hand, self._left_hold, 0.02):
            self._enter_left("wait", t)
        elif (
            phase == "wait" and right_out and self._near(hand, self._push_goal(mw.door_angle, cfg.wait_standoff), 0.02)
        ):
            self._enter_left("push", t)
        elif phase == "push" and mw.door_angle < 0.05:
            self._enter_left("press", t)
        elif phase == "press" and mw.catch_engaged and dwell >= 0.3:
            self._enter_left("back_off", t)
            self._left_hold = hand.copy()
            self._left_hold[:3, 3] += cfg.retreat_distance * hand[:3, 1]
        elif phase == "back_off" and self._near(hand, self._left_hold, 0.02):
            self._enter_left("rest", t)

    def _advance_right(self, t: float, mw, ee: np.ndarray) -> None:
        cfg, phase, dwell, hand = self.config, self.right, t - self.right_start, ee[1]
        door_open = LEFT_PHASES.index(self.left) >= LEFT_PHASES.index("retreat")
        if phase == "reach" and self._near(hand, self._prepkg(), 0.02):
            self._enter_right("approach", t)
        elif phase == "approach" and self._near(hand, self._pkg_grasp, 0.006):
            self._enter_right("grasp", t)
        elif phase == "grasp" and dwell >= cfg.grasp_time:
            self._enter_right("lift", t)
        elif phase == "lift" and door_open and self._near(hand, self._lifted(), 0.015):
            self._enter_right("withdraw", t)
        elif phase == "withdraw" and self._near(hand, self._withdrawn(), 0.02):
            self._enter_right("align", t)
        elif phase == "align" and self._near(hand, self._aligned(), 0.015):
            self._enter_right("insert", t)
        elif phase == "insert" and self._near(hand, self._insert, 0.01):
            self._enter_right("lower", t)
        elif phase == "lower" and self._near(hand, self._lowered(), 0.006):
            self._enter_right("release", t)
        elif phase == "release" and dwell >= cfg.release_time:
            self._enter_right("exit", t)
        elif phase == "exit" and self._near(hand, self._exited(), 0.02):
            self._enter_right("to_button", t)
        elif phase == "to_button" and mw.catch_engaged and self._near(hand, self._button_wait, 0.015):
            self._enter_right("press", t)
        elif phase == "press" and mw.button_travel > 0.004:
            self._enter_right("hold", t)
        elif phase == "hold" and mw.heating and dwell >= cfg.press_time:
            self._enter_right("done", t)

    # ------------------------------------------------------------------ goals

    def _pregrip(self) -> np.ndarray:
        T = self._grip0.copy()
        T[:3, 3] += self.config.pregrasp_distance * T[:3, 1]  # tool +y = back along the approach
        return T

    def _push_goal(self, angle: float, standoff: float) -> np.ndarray:
        T = self._push0.copy()
        T[0, 3] -= standoff
        return _door_motion(self._hinge, angle) @ T

    def _prepkg(self) -> np.ndarray:
        T = self._pkg_grasp.copy()
        T[:3, 3] += self.config.package_pregrasp * T[:3, 1]
        return T

    def _lifted(self) -> np.ndarray:
        T = self._pkg_grasp.copy()
        T[2, 3] = self._carry_z
        return T

    def _withdrawn(self) -> np.ndarray:
        T = self._lifted()
        T[0, 3] = self._cab[0] + self.config.withdraw_x
        return T

    def _aligned(self) -> np.ndarray:
        T = self._insert.copy()
        T[0, 3] = self._cab[0] + self.config.withdraw_x
        return T

    def _lowered(self) -> np.ndarray:
        T = self._insert.copy()
        T[2, 3] -= self.config.carry_clearance - self.config.lower_to
        return T

    def _exited(self) -> np.ndarray:
        T = self._insert.copy()
        T[0, 3] = self._cab[0] + self.config.exit_x
        return T

    def _left_goal(self, mw, base: np.ndarray) -> tuple[np.ndarray, int]:
        cfg, phase = self.config, self.left
        if phase == "reach":
            return self._pregrip(), 0
        if phase == "approach":
            return self._grip0, 0
        if phase == "grasp":
            return self._grip0, 1
        if phase == "pull":
            phi = min(mw.door_angle + cfg.lead_angle, cfg.open_angle + 0.02)
            return _door_motion(self._hinge, phi) @ self._grip0, 1
        if phase == "release":  # the grip where the door is now
            return _door_motion(self._hinge, mw.door_angle) @ self._grip0, 0
        if phase in ("retreat", "back_off"):
            return self._left_hold, 0
        if phase == "wait":
            return self._push_goal(mw.door_angle, cfg.wait_standoff), 0
        if phase in ("push", "press"):
            limit = -cfg.close_overshoot
            phi = max(mw.door_angle - cfg.lead_angle, limit)
            return self._push_goal(phi, cfg.fingertip_standoff - cfg.push_depth), 0
        return base @ self._rest[0], 0

    def _right_goal(self, mw, base: np.ndarray) -> tuple[np.ndarray, int]:
        phase = self.right
        goals = {
            "reach": (self._prepkg, 0), "approach": (lambda: self._pkg_grasp, 0),
            "grasp": (lambda: self._pkg_grasp, 1), "lift": (self._lifted, 1), "withdraw": (self._withdrawn, 1),
            "align": (self._aligned, 1), "insert": (lambda: self._insert, 1), "lower": (self._lowered, 1),
            "release": (self._lowered, 0), "exit": (self._exited, 0), "to_button": (lambda: self._button_wait, 1),
            "press": (lambda: self._button_press, 1), "hold": (lambda: self._button_press, 1),
            "done": (lambda: self._button_wait, 1),
        }  # fmt: skip
        goal, grip = goals[phase]
        return goal(), grip
