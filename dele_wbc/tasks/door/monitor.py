"""The door task's monitor: ordered stages, full success, unsafe termination, budget.

The paper's four ordered stages for door opening (``docs/evaluation.md``), each
checked on the door's state and the robot-door contacts at one instant:

1. **handle contact**: a hand geom (``RobotModel.hand_geoms(side)``: the
   gripper's geoms and the palm, or an unnamed geom of a gripper body) touches a
   lever geom (``door_lever*``) with a pair normal force of at least ``touch_force``;
2. **stable grasp**: the lever held between both finger pads of one gripper
   (``RobotModel.pad_geoms(side)``): each pad pushes on it
   with at least ``grasp_force``, from opposite sides (their force-weighted
   contact normals within ``grasp_max_angle`` of opposed; :mod:`~dele_wbc.tasks.grasp`),
   continuously for ``grasp_hold_s`` (by either gripper: a grasp handed from one
   gripper to the other without a gap keeps the clock running). The commanded
   gripper bit plays no part:
   touching, resting on top or pinching with the fingertips does not count,
   however the gripper was commanded;
3. **rotate and push**: at some instant after the stable grasp the latch is
   released while the grasp holds (``not door.latched`` or
   ``door.lever_angle > lever_release_angle``), and the door is open beyond
   ``moving_angle``;
4. **sustained opening** (full success): the door is open beyond
   ``open_angle`` (45 degrees) continuously for ``open_hold_s`` (3 s).

The stages are a :class:`~dele_wbc.tasks.stages.StageMonitor` (:func:`door_stages`):
reached in order only, the clocks of stages 2 and 4 start no earlier than their
predecessor, several stages may be reached at the same instant, and the highest
stage never decreases. The state its predicates read is a :class:`DoorSnapshot`
(the door's state and the robot-door contacts), digested once per update by a
small tracker (:class:`DoorTracker`) that also remembers what the stages need
from the past: the latch released while grasped, the bolt seen in its pocket.

A trial ends (``terminated``) on full success or on unsafe execution, which
counts as a failure:

- any robot-door contact (a robot geom, ``RobotModel.geom_prefix``, against a geom ``door_*``)
  whose normal force, summed over the contact points of the geom pair, exceeds
  ``max_contact_force``;
- a latch forced open: once the bolt has been seen in the keeper's pocket
  (``door.latched`` with the bolt not pushed in), the bolt pushed into the leaf
  by more than ``bolt_push_tolerance`` without the lever, or the door opened
  beyond ``LATCHED_MAX_DOOR_ANGLE`` with the bolt still out
  (``bolt_position < LATCH_ENGAGEMENT``): a door latch opens through its lever
  only. The pocket is armed again when the bolt snaps back in after the door
  re-latches (the bevel pushes the bolt in on the way, legitimately);
- the rules every task shares (:mod:`~dele_wbc.tasks.safety`, thresholds
  ``config.safety``): a link that is not a hand striking the scene (the frame,
  the wall, the keeper, the lever) above ``strike_force``, a hand slamming into
  it (arriving faster than ``slam_speed``, then pressing harder than
  ``slam_force`` within ``slam_window``). The leaf is a single box
  (``door_leaf_panel``) and has no separate edge geom; it is the task's pushable
  part: a forearm pushing the leaf is a legitimate push, bounded only by
  ``max_contact_force``.

An update that is unsafe advances no stage. The trial is ``truncated`` when
``budget_s`` of simulated time have passed since :meth:`DoorMonitor.reset`
without an ending. After an ending the monitor keeps returning the final
status. Times in the status are seconds since the reset's ``start_time``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

from ...robot import RobotModel, load_robot
from ..contacts import Contact
from ..grasp import PadLoad, held_between_pads
from ..safety import SAFE, SafetyReading, SafetyRules
from ..stages import MonitorStatus, Stage, StageMonitor
from .config import LATCH_ENGAGEMENT
from .monitor_config import MonitorConfig
from .state import LATCHED_MAX_DOOR_ANGLE, DoorState

__all__ = [
    "NUM_STAGES",
    "STAGE_NAMES",
    "DoorMonitor",
    "DoorSnapshot",
    "DoorTracker",
    "HandRoles",
    "door_open_degrees",
    "door_stage_monitor",
    "door_stages",
    "latch_released",
]

STAGE_NAMES = ("handle contact", "stable grasp", "rotate and push", "sustained opening")
"""Names of the door's ordered stages 1..4 (stage 0: no progress)."""

NUM_STAGES = len(STAGE_NAMES)

SIDES = ("left", "right")
"""Gripper order (the action layout's arm order)."""

DOOR_PREFIX = "door_"
LEVER_PREFIX = "door_lever"


def door_open_degrees(door: DoorState) -> float:
    """The door's opening angle in degrees (0 closed, positive open)."""
    return math.degrees(door.door_angle)


def latch_released(door: DoorState, lever_release_angle: float) -> bool:
    """Whether the latch no longer holds the door.

    True when the bolt is out of the keeper (``not door.latched``) or the lever
    is turned beyond ``lever_release_angle`` [rad].
    """
    return (not door.latched) or door.lever_angle > lever_release_angle


@dataclass(frozen=True)
class HandRoles:
    """The robot's geoms by role, as contact names (``Contact.geom1/geom2``) read them.

    Attributes:
        prefix: every robot geom or body name starts with it.
        hands: per side (``SIDES``), the hand's geom names (gripper geoms and palm).
        hand_bodies: per side, the gripper's body names (an unnamed geom reads
            ``"<body>#<id>"``).
        pads: per side, the ``(L, R)`` pad geom names.
    """

    prefix: str
    hands: tuple[frozenset[str], frozenset[str]]
    hand_bodies: tuple[frozenset[str], frozenset[str]]
    pads: tuple[tuple[str, str], tuple[str, str]]

    @classmethod
    def of(cls, robot: RobotModel) -> HandRoles:
        """The roles of ``robot`` (``RobotModel.hand_geoms``, ``hand_bodies``, ``pad_geoms``)."""
        return cls(
            prefix=robot.geom_prefix,
            hands=tuple(frozenset(robot.hand_geoms(s)) for s in SIDES),
            hand_bodies=tuple(frozenset(robot.hand_bodies(s)) for s in SIDES),
            pads=tuple(robot.pad_geoms(s) for s in SIDES),
        )

    def classify(self, name: str) -> _Geom:
        return _classify(self, name)


@lru_cache(maxsize=1)
def _default_roles() -> HandRoles:
    return HandRoles.of(load_robot())


@dataclass(frozen=True)
class _Geom:
    robot: bool
    hand: int  # -1 not a hand, else the side's index in SIDES
    pad: str  # "L" / "R" for a finger pad, "" otherwise
    door: bool
    lever: bool


@lru_cache(maxsize=8192)
def _classify(roles: HandRoles, name: str) -> _Geom:
    robot = name.startswith(roles.prefix)
    hand, pad = -1, ""
    if robot:
        body = name.partition("#")[0]
        for i in range(len(SIDES)):
            if name in roles.hands[i] or body in roles.hand_bodies[i]:
                hand = i
                if name in roles.pads[i]:
                    pad = "LR"[roles.pads[i].index(name)]
    return _Geom(
        robot=robot,
        hand=hand,
        pad=pad,
        door=name.startswith(DOOR_PREFIX),
        lever=name.startswith(LEVER_PREFIX),
    )


@dataclass(frozen=True)
class DoorSnapshot:
    """What the door's monitor reads at one instant: the door's state, the robot-door
    contacts (either orientation; contacts not between a robot and a door geom are
    ignored) and the shared rules' reading of the scene."""

    door: DoorState
    contacts: Sequence[Contact]
    safety: SafetyReading = SAFE


@dataclass(frozen=True)
class _Reading:
    pairs: dict[tuple[str, str], float]  # robot-door normal force per geom pair [N]
    hand_on_lever: bool
    grasped: tuple[bool, bool]


class DoorTracker:
    """Digests each :class:`DoorSnapshot` once and keeps the door's memories.

    - ``released_while_grasped``: set at the first update at which the stage-3
      predicate is looked at (stage 2 reached) with the lever grasped and the latch
      released; it stays set.
    - the bolt's pocket: armed once the bolt is seen behind the keeper; a forced
      latch is unsafe only while armed (see the module docstring).
    """

    def __init__(self, config: MonitorConfig, roles: HandRoles) -> None:
        self.config = config
        self.roles = roles
        self.safety = SafetyRules(config.safety)
        self.reset()

    def reset(self) -> None:
        self.safety.reset()
        self._snapshot: DoorSnapshot | None = None
        self._reading: _Reading | None = None
        self.released_while_grasped = False
        self.bolt_in_pocket = False

    def read(self, snap: DoorSnapshot) -> _Reading:
        """Pair forces, a hand on the lever, and the grasp per side; computed once per snapshot."""
        if snap is self._snapshot and self._reading is not None:
            return self._reading
        cfg, classify = self.config, self.roles.classify
        # Robot-door contacts, normal forces summed per geom pair; the pads'
        # loads on the lever, normals from the pad into the lever.
        pairs: dict[tuple[str, str], float] = {}
        pads = {(s, p): PadLoad() for s in range(len(SIDES)) for p in "LR"}
        for c in snap.contacts:
            a, b, normal = c.geom1, c.geom2, c.normal
            if not classify(a).robot:
                a, b, normal = b, a, -normal
            ga, gb = classify(a), classify(b)
            if ga.robot and gb.door:
                pairs[(a, b)] = pairs.get((a, b), 0.0) + c.normal_force
                if ga.pad and gb.lever:
                    pads[(ga.hand, ga.pad)].add(normal, c.normal_force)
        hand_on_lever = any(
            classify(b).lever and classify(a).hand >= 0 and f >= cfg.touch_force for (a, b), f in pairs.items()
        )
        grasped = tuple(
            held_between_pads(pads[(s, "L")], pads[(s, "R")], cfg.grasp_force, cfg.grasp_max_angle)
            for s in range(len(SIDES))
        )
        self._snapshot, self._reading = snap, _Reading(pairs, hand_on_lever, grasped)
        return self._reading

    # ---------------------------------------------------------------- for the StageMonitor

    def peak_force(self, snap: DoorSnapshot) -> float:
        """The largest robot-door pair force now [N]."""
        return max(self.read(snap).pairs.values(), default=0.0)

    def unsafe(self, snap: DoorSnapshot) -> str | None:
        """Why this instant is unsafe (a forced latch, excessive force, a shared rule), or None."""
        reason = self._latch_forced(snap.door)
        if reason is not None:
            return reason
        cfg = self.config
        for (a, b), force in self.read(snap).pairs.items():
            if force > cfg.max_contact_force:
                return (
                    f"excessive contact force: {force:.0f} N between {a} and {b} "
                    f"(max_contact_force {cfg.max_contact_force:.0f} N)"
                )
        return self.safety(snap.safety)

    def handle_contact(self, snap: DoorSnapshot) -> bool:
        return self.read(snap).hand_on_lever

    def grasped(self, snap: DoorSnapshot) -> bool:
        return any(self.read(snap).grasped)

    def rotate_and_push(self, snap: DoorSnapshot) -> bool:
        if any(self.read(snap).grasped) and latch_released(snap.door, self.config.lever_release_angle):
            self.released_while_grasped = True
        return self.released_while_grasped and snap.door.door_angle > self.config.moving_angle

    def open_wide(self, snap: DoorSnapshot) -> bool:
        return snap.door.door_angle > self.config.open_angle

    def _latch_forced(self, door: DoorState) -> str | None:
        """Why the latch was forced open, or None; tracks whether the bolt is in its pocket."""
        if not self.bolt_in_pocket:
            self.bolt_in_pocket = door.latched and door.bolt_pushed <= self.config.bolt_push_tolerance
            return None
        if door.bolt_pushed > self.config.bolt_push_tolerance:
            return (
                f"latch forced open: the bolt was pushed {1e3 * door.bolt_pushed:.1f} mm into the "
                f"leaf without the lever (lever at {door.lever_angle:.2f} rad)"
            )
        if door.door_angle >= LATCHED_MAX_DOOR_ANGLE and door.bolt_position < LATCH_ENGAGEMENT:
            return (
                f"latch forced open: the door opened to {math.degrees(door.door_angle):.1f} deg "
                f"with the bolt still out ({1e3 * door.bolt_position:.1f} mm retracted)"
            )
        self.bolt_in_pocket = door.latched
        return None


def door_stages(tracker: DoorTracker) -> tuple[Stage[DoorSnapshot], ...]:
    """The door's four ordered stages over :class:`DoorSnapshot`, read through ``tracker``."""
    cfg = tracker.config
    return (
        Stage(STAGE_NAMES[0], tracker.handle_contact),
        Stage(STAGE_NAMES[1], tracker.grasped, hold_s=cfg.grasp_hold_s),
        Stage(STAGE_NAMES[2], tracker.rotate_and_push),
        Stage(STAGE_NAMES[3], tracker.open_wide, hold_s=cfg.open_hold_s),
    )


def door_stage_monitor(config: MonitorConfig, roles: HandRoles | None = None) -> StageMonitor[DoorSnapshot]:
    """The door's :class:`StageMonitor` (stages, budget, unsafe rules, peak force).

    Its tracker is ``monitor.tracker``; the monitor's ``reset`` resets it.
    """
    tracker = DoorTracker(config, roles if roles is not None else _default_roles())
    monitor = StageMonitor(
        door_stages(tracker),
        config.budget_s,
        unsafe=tracker.unsafe,
        force=tracker.peak_force,
        on_reset=tracker.reset,
    )
    monitor.tracker = tracker
    return monitor


class DoorMonitor:
    """Stages, success and safety of one door trial; see the module docstring.

    Call :meth:`reset` at the start of a trial and :meth:`update` after every
    physics (or servo) step. An update costs a pass over the robot-door
    contacts and a few comparisons.

    Args:
        config: the thresholds (``MonitorConfig()`` if None).
        robot: whose hands and pads count (the shipped robot if None).
    """

    def __init__(self, config: MonitorConfig | None = None, robot: RobotModel | None = None) -> None:
        self.config = config if config is not None else MonitorConfig()
        roles = HandRoles.of(robot) if robot is not None else _default_roles()
        self.stages = door_stage_monitor(self.config, roles)
        self.tracker: DoorTracker = self.stages.tracker
        self.reset()

    stage_names = STAGE_NAMES
    num_stages = NUM_STAGES

    def reset(self, start_time: float = 0.0) -> None:
        """Start a trial at simulated time ``start_time`` [s]."""
        self.stages.reset(start_time)

    @property
    def status(self) -> MonitorStatus:
        """The status after the last update (stage 0 right after a reset)."""
        return self.stages.status

    def update(
        self, sim_time: float, door: DoorState, contacts: Sequence[Contact], safety: SafetyReading = SAFE
    ) -> MonitorStatus:
        """Advance the monitor to ``sim_time`` [s] with the state, contacts and shared reading there.

        Args:
            sim_time: simulated time [s], non-decreasing over a trial.
            door: the door's state (:func:`~dele_wbc.tasks.door.state.door_state`).
            contacts: robot-door contacts (e.g. ``contacts_with(model, data,
                robot_ids, door_ids)``); contacts of either orientation are
                accepted and contacts not between a robot and a door geom are ignored.
            safety: the shared rules' reading (:func:`~dele_wbc.tasks.safety.safety_reading`).

        Raises:
            MonitorError: time went backwards.
        """
        return self.stages.update(sim_time, DoorSnapshot(door, tuple(contacts), safety))

    def update_snapshot(self, sim_time: float, snapshot: DoorSnapshot) -> MonitorStatus:
        """:meth:`update` with a :class:`DoorSnapshot` (the task environment's monitor state)."""
        return self.stages.update(sim_time, snapshot)
