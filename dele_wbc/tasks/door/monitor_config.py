"""Thresholds of the door monitor (:class:`MonitorConfig`), each with its reason."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..._fields import InstanceOf, checked
from ...errors import ConfigError
from ..params import check_fields, param
from ..safety import SafetyConfig, check_below_max_force
from .config import LATCH_ENGAGEMENT, LEVER_RANGE, RANGES, DoorConfig

__all__ = ["MonitorConfig"]


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the door monitor. Angles in radians, forces in newtons, times in seconds.

    Each field is a :func:`~dele_wbc.tasks.params.param` with its valid range.

    Attributes:
        touch_force: pair normal force from which a hand-lever contact counts
            as touching [N]. 0.5 N is above the solver's noise on a resting
            contact and far below any deliberate touch.
        grasp_hold_s: how long both pads must hold the lever between them for
            a stable grasp [s] (0.3 s: about ten action steps at 30 Hz, so a pad
            brushing the lever on the way in does not count).
        grasp_force: the least normal force of each pad on the lever for a
            grasp [N]. 5 N: ten times the touch threshold, a sixth of each
            pad's 30 N squeeze, and more than the lever's weight (0.15 kg) and
            its spring's preload at the grip resting on a pad.
        grasp_max_angle: the largest angle between one pad's contact normal and
            the other's reversed [rad] (20 degrees: a grip between the pads'
            faces gives 0; fingertips pinching a 21 mm grip 2 mm past their ends
            already give more; see :mod:`~dele_wbc.tasks.grasp`).
        bolt_push_tolerance: how far the bolt of a latched door may be pushed
            into the leaf without the lever before the latch counts as forced
            [m] (2 mm; a 1,000 N push moves it 0.1 mm).
        lever_release_angle: lever angle beyond which the latch counts as
            released [rad]. The default, ``LATCH_ENGAGEMENT / min latch_travel``
            = 0.5 rad, clears the keeper for every door in the randomisation
            range; :meth:`of_door` uses the door's own angle. The bolt itself
            (``DoorState.latched``) is the primary test.
        moving_angle: door angle beyond which the door counts as moving open
            [rad] (5 degrees: well past the keeper, which the bolt clears at
            about 1 degree, so it cannot be the leaf rocking against the latch).
        open_angle: door angle for full success [rad] (the paper's 45 degrees).
        open_hold_s: how long the door must stay beyond ``open_angle`` [s]
            (the paper's 3 s).
        budget_s: simulated time before truncation [s] (the paper's 180 s).
        max_contact_force: largest tolerated normal force between a robot geom
            and a door geom, summed over the pair's contact points [N]. Opening
            the door needs about 30 N at the grip (the lever spring's 1.8 N m
            at 0.065 m) and 10-20 N of push at the handle (the closer and the
            hinge friction); a closed gripper squeezes with 30 N per pad (its
            drive's 60 N limit shared by the two fingers). 400 N is roughly the static force the
            arm's shoulder (265 N m) can put at the hand at full reach, so a
            contact beyond it means the controller is pressing at full effort
            against something rigid (the locked leaf, the frame): on hardware
            that breaks a handle or trips the drives. It also stays above the
            one-step impact of a hand at servo speed (about 1 kg at 0.5 m/s
            stopped within 2 ms: 250 N).
        safety: the unsafe rules every task shares (:class:`~dele_wbc.tasks.safety.SafetyConfig`:
            strikes of the links, slams of the hands).

    Raises:
        ConfigError: a threshold is not a number in its range, ``moving_angle`` is not
            below ``open_angle``, or a force of ``safety`` exceeds ``max_contact_force``.
    """

    touch_force: float = param(0.5, 0.0, 50.0, "N")
    grasp_hold_s: float = param(0.3, 0.0, 10.0, "s")
    grasp_force: float = param(5.0, 0.0, 30.0, "N")
    grasp_max_angle: float = param(math.radians(20.0), 0.0, math.pi / 2, "rad")
    bolt_push_tolerance: float = param(0.002, 0.0, LATCH_ENGAGEMENT, "m")
    lever_release_angle: float = param(LATCH_ENGAGEMENT / float(RANGES["latch_travel"].low), *LEVER_RANGE, "rad")
    moving_angle: float = param(math.radians(5.0), 0.0, math.pi / 2, "rad")
    open_angle: float = param(math.radians(45.0), 0.0, math.pi / 2, "rad")
    open_hold_s: float = param(3.0, 0.0, 60.0, "s")
    budget_s: float = param(180.0, 1.0, 3600.0, "s")
    max_contact_force: float = param(400.0, 50.0, 5000.0, "N")
    safety: SafetyConfig = checked(InstanceOf(SafetyConfig), SafetyConfig())

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.moving_angle < self.open_angle:
            raise ConfigError(
                f"MonitorConfig.moving_angle ({self.moving_angle}) must be below open_angle ({self.open_angle})"
            )
        check_below_max_force("MonitorConfig", self.safety, self.max_contact_force)

    @classmethod
    def of_door(cls, door: DoorConfig) -> MonitorConfig:
        """The defaults with ``door``'s own lever release angle (override the result with
        :func:`~dele_wbc.tasks.params.override_config`)."""
        return cls(lever_release_angle=door.lever_release_angle)
