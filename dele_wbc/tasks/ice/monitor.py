"""The add-ice task's six ordered stages, on the generic :class:`StageMonitor`.

The paper's stages for "add ice to the cup", each a predicate over
:class:`~.state.IceState` (physics only, never the expert's phase):

1. **scoop pickup**: the scoop's handle held between both pads of one gripper
   (:mod:`~dele_wbc.tasks.grasp`) and the scoop lifted off the counter, for
   ``scoop_hold_s`` (a grasp that holds, not a touch that lifts it for a step);
2. **lid open**: the lid beyond ``open_angle`` (60 degrees: its front edge then
   stands 0.23 m above the rim, clear of a bowl carried in and out over it);
3. **cup pickup**: the cup held between both pads of one gripper, lifted and
   upright (within ``upright_angle``), for ``cup_hold_s``;
4. **ice acquired**: at least ``acquired_cubes`` cubes inside the bowl's volume
   and above the bin's rim, the scoop held, for ``acquired_hold_s``: 3 is a
   scoopful of 22-28 mm cubes (a layer of the 90 x 75 mm bowl is 6), more than a
   dip that pushes one or two onto the bowl, and a ``hold`` above the rim is a
   scoop out of the pile, not a pass through it;
5. **ice poured**: at least ``poured_cubes`` cubes inside the cup's volume, the
   cup upright, the scoop held, for ``poured_hold_s`` (the cubes have landed and
   stay): 2, one fewer than a scoopful, for a cube that bounces off the rim. The
   scoop held is what makes it a pour: cubes tipped into the cup any other way
   earn nothing;
6. **scene restored** (full success): the lid shut (within ``shut_angle``), the
   scoop back at its rest (on the counter, within ``rest_offset`` of where it
   lay and ``rest_tilt`` of level), the cup upright on the counter (within
   ``rest_tilt``) with at least ``poured_cubes`` cubes in it, and no robot geom
   touching the lid, the scoop or the cup, for ``restored_hold_s``.

Order, holds and the budget are :class:`~dele_wbc.tasks.stages.StageMonitor`'s
rules: a stage counts only after all earlier ones, a later state does not
credit a skipped stage (ice in the cup before the cup was picked up earns
nothing), a hold's clock starts no earlier than its predecessor.

Unsafe (a failure that ends the trial), the task's own rules first:

- a robot geom pressing on any part of the scene with more than
  ``max_contact_force`` summed over the geom pair (400 N, every task's figure);
- the cup tipped past ``cup_tip_angle`` (45 degrees: its ice falls out), held or not;
- the cup dropped: falling faster than ``cup_drop_speed`` (0.8 m/s, a free fall
  of 33 mm: a cup set down from a few centimetres is placed, one that slips
  from the hand is dropped);
- more than ``max_spilled`` cubes on the counter or the floor (3: a cube or two
  that bounce off the cup's rim are a spill a person tidies, more is a mess);
- the lid forced past its stop: the stop bearing more than ``lid_stop_torque``
  (2 N m: ten times what the lid's weight puts on it, a push of 10 N at the bar);

then the rules every task shares (:mod:`~dele_wbc.tasks.safety`, thresholds
``safety``): a link that is not a hand striking the scene (the bin or the
counter) above the strike force, a hand slammed into it, the scoop or the cup on
the floor, fallen off its support or tipped over when left to itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..._fields import InstanceOf, checked
from ..params import check_fields, param
from ..safety import SafetyConfig, SafetyRules, check_below_max_force
from ..stages import Stage, StageMonitor
from .scene import CUBE_COUNT, LID_STOP
from .state import IceState

__all__ = ["STAGE_NAMES", "IceMonitorConfig", "ice_monitor", "ice_stages", "unsafe_reason"]

STAGE_NAMES = ("scoop pickup", "lid open", "cup pickup", "ice acquired", "ice poured", "scene restored")


@dataclass(frozen=True)
class IceMonitorConfig:
    """Thresholds of the ice monitor (radians, seconds, metres, newtons, cube counts); reasons
    in the module docstring.

    Each field is a :func:`~dele_wbc.tasks.params.param` with its valid range (angles
    within the lid's range, counts within the bin's cubes).

    Raises:
        ConfigError: a threshold that is not a number in its range, or a force of
            ``safety`` above ``max_contact_force``.
    """

    open_angle: float = param(math.radians(60.0), 0.2, LID_STOP - 0.05, "rad")
    scoop_hold_s: float = param(0.2, 0.0, 10.0, "s")
    cup_hold_s: float = param(0.2, 0.0, 10.0, "s")
    upright_angle: float = param(math.radians(20.0), 0.0, math.pi / 2, "rad")
    acquired_cubes: float = param(3.0, 1.0, float(CUBE_COUNT), "cubes")
    acquired_hold_s: float = param(0.3, 0.0, 10.0, "s")
    poured_cubes: float = param(2.0, 1.0, float(CUBE_COUNT), "cubes")
    poured_hold_s: float = param(0.3, 0.0, 10.0, "s")
    shut_angle: float = param(math.radians(3.0), 0.0, 0.5, "rad")
    rest_offset: float = param(0.05, 0.0, 0.5, "m")
    rest_tilt: float = param(math.radians(10.0), 0.0, math.pi / 2, "rad")
    restored_hold_s: float = param(0.5, 0.0, 10.0, "s")
    budget_s: float = param(240.0, 1.0, 3600.0, "s")
    max_contact_force: float = param(400.0, 50.0, 5000.0, "N")
    cup_tip_angle: float = param(math.radians(45.0), 0.0, math.pi, "rad")
    cup_drop_speed: float = param(0.8, 0.0, 20.0, "m/s")
    max_spilled: float = param(3.0, 0.0, float(CUBE_COUNT), "cubes")
    lid_stop_torque: float = param(2.0, 0.0, 1000.0, "N m")
    safety: SafetyConfig = checked(InstanceOf(SafetyConfig), SafetyConfig())

    def __post_init__(self) -> None:
        check_fields(self)
        check_below_max_force("IceMonitorConfig", self.safety, self.max_contact_force)


def ice_stages(config: IceMonitorConfig) -> tuple[Stage, ...]:
    """The six stages as data."""
    c = config

    def restored(s: IceState) -> bool:
        lid = s.lid_angle < c.shut_angle and not s.lid_touched
        scoop = (
            s.scoop_on_counter and s.scoop_offset < c.rest_offset and s.scoop_tilt < c.rest_tilt and not s.scoop_touched
        )
        cup = s.cup_on_counter and s.cup_tilt < c.rest_tilt and not s.cup_touched and s.cubes_in_cup >= c.poured_cubes
        return lid and scoop and cup

    return (
        Stage(STAGE_NAMES[0], lambda s: any(s.scoop_held) and s.scoop_lifted, c.scoop_hold_s),
        Stage(STAGE_NAMES[1], lambda s: s.lid_angle > c.open_angle),
        Stage(
            STAGE_NAMES[2], lambda s: any(s.cup_held) and s.cup_lifted and s.cup_tilt < c.upright_angle, c.cup_hold_s
        ),
        Stage(STAGE_NAMES[3], lambda s: s.cubes_in_bowl >= c.acquired_cubes and any(s.scoop_held), c.acquired_hold_s),
        Stage(
            STAGE_NAMES[4],
            lambda s: s.cubes_in_cup >= c.poured_cubes and s.cup_tilt < c.upright_angle and any(s.scoop_held),
            c.poured_hold_s,
        ),
        Stage(STAGE_NAMES[5], restored, c.restored_hold_s),
    )


def unsafe_reason(state: IceState, config: IceMonitorConfig, rules: SafetyRules | None = None) -> str | None:
    """Why ``state`` is unsafe (module docstring), or None.

    Args:
        rules: the shared rules of the trial, fed every state in time order; None
            reads ``state`` alone (every hand contact taken as just begun).
    """
    c = config
    if state.robot_force > c.max_contact_force:
        return (
            f"excessive contact force: {state.robot_force:.0f} N between the robot and the scene "
            f"(max_contact_force {c.max_contact_force:.0f} N)"
        )
    if state.cup_tilt > c.cup_tip_angle:
        return (
            f"cup tipped: it stands {math.degrees(state.cup_tilt):.0f} deg from upright "
            f"(cup_tip_angle {math.degrees(c.cup_tip_angle):.0f} deg)"
        )
    if state.cup_fall_speed > c.cup_drop_speed:
        return f"cup dropped: it falls at {state.cup_fall_speed:.2f} m/s (cup_drop_speed {c.cup_drop_speed:.2f} m/s)"
    if state.cubes_spilled > c.max_spilled:
        return f"ice spilled: {state.cubes_spilled} cubes on the counter or the floor (max_spilled {c.max_spilled:.0f})"
    if state.lid_stop_torque > c.lid_stop_torque:
        return (
            f"lid forced past its stop: the stop bears {state.lid_stop_torque:.1f} N m "
            f"(lid_stop_torque {c.lid_stop_torque:.1f} N m)"
        )
    return (SafetyRules(c.safety) if rules is None else rules)(state.safety)


def ice_monitor(config: IceMonitorConfig | None = None) -> StageMonitor[IceState]:
    """A :class:`StageMonitor` over :class:`IceState` with the six stages and the unsafe rules."""
    config = config or IceMonitorConfig()
    rules = SafetyRules(config.safety)
    return StageMonitor(
        ice_stages(config),
        budget_s=config.budget_s,
        unsafe=lambda s: unsafe_reason(s, config, rules),
        force=lambda s: s.robot_force,
        on_reset=rules.reset,
    )
