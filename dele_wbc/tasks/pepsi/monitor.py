"""The Pepsi task's stages, unsafe rules and budget, as a generic :class:`StageMonitor`.

The paper's five ordered stages for Pepsi retrieval, each a predicate over one
:class:`~.state.PepsiState` (physics only; the commanded gripper bits play no part):

1. **handle interaction**: the pull bar held between both pads of either
   gripper (the door's grasp rule, :mod:`dele_wbc.tasks.grasp`) for ``handle_hold_s``;
2. **door open**: the door open beyond ``open_angle``;
3. **can extracted**: the target can wholly outside the cabinet's interior,
   held between the right gripper's pads and touching nothing but the right hand;
4. **left-hand handoff**: the target can held between the left gripper's pads,
   the right gripper open and off the can, for ``handoff_hold_s``;
5. **door closed** (full success): the seal engaged with the left gripper
   still holding the can, for ``closed_hold_s`` (the paper's "the left gripper
   retains the target can while the refrigerator is closed").

Stages count in order only (:class:`~dele_wbc.tasks.stages.StageMonitor`): a
can already in the left hand before the door was ever opened credits nothing.

Unsafe (the trial ends as a failure): a robot-fridge contact whose force, summed
over a geom pair's points, exceeds ``max_contact_force``, or a rule every task
shares (:mod:`~dele_wbc.tasks.safety`, thresholds ``safety``): a link that is not
a hand striking the fridge, its door or a can, a hand slammed into them, a can
(the target or not) on the floor, fallen off its shelf or tipped over (a can that
falls is a failure path, never reset).
The trial is truncated after ``budget_s`` of simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..._fields import InstanceOf, checked
from ..params import check_fields, param
from ..safety import SafetyConfig, SafetyRules, check_below_max_force
from ..stages import Stage, StageMonitor
from .state import PepsiState

__all__ = ["STAGE_NAMES", "PepsiMonitorConfig", "pepsi_monitor", "pepsi_stages", "pepsi_unsafe"]

STAGE_NAMES = ("handle interaction", "door open", "can extracted", "left-hand handoff", "door closed")
"""Names of the Pepsi task's ordered stages 1..5 (the paper's table)."""


@dataclass(frozen=True)
class PepsiMonitorConfig:
    """Thresholds of the Pepsi stages and unsafe rules, each a
    :func:`~dele_wbc.tasks.params.param` with its valid range.

    Attributes:
        open_angle: door angle beyond which the door is open [rad] (0.2-1.9;
            default 60 degrees: the arm then reaches past the door's edge into
            the cabinet).
        handle_hold_s: how long the bar must be held for stage 1 [s] (>= 0).
        handoff_hold_s: how long the left-hand-only grasp must hold for stage 4 [s].
        closed_hold_s: how long the closed, can-in-left-hand state must hold for stage 5 [s].
        max_contact_force: largest robot-fridge pair force before the trial is unsafe [N].
        budget_s: simulated time budget [s].
        safety: the unsafe rules every task shares (:class:`~dele_wbc.tasks.safety.SafetyConfig`).

    Raises:
        ConfigError: a threshold that is not a number in its range, or a force of
            ``safety`` above ``max_contact_force``.
    """

    open_angle: float = param(math.radians(60.0), 0.2, 1.9, "rad")
    handle_hold_s: float = param(0.2, 0.0, 10.0, "s")
    handoff_hold_s: float = param(0.3, 0.0, 10.0, "s")
    closed_hold_s: float = param(1.0, 0.0, 10.0, "s")
    max_contact_force: float = param(400.0, 50.0, 5000.0, "N")
    budget_s: float = param(180.0, 1.0, 3600.0, "s")
    safety: SafetyConfig = checked(InstanceOf(SafetyConfig), SafetyConfig())

    def __post_init__(self) -> None:
        check_fields(self)
        check_below_max_force("PepsiMonitorConfig", self.safety, self.max_contact_force)


def pepsi_stages(config: PepsiMonitorConfig) -> tuple[Stage[PepsiState], ...]:
    """The five ordered stages (see the module docstring)."""
    return (
        Stage(STAGE_NAMES[0], lambda s: s.handle_held[0] or s.handle_held[1], config.handle_hold_s),
        Stage(STAGE_NAMES[1], lambda s: s.door_angle > config.open_angle),
        Stage(STAGE_NAMES[2], lambda s: s.can_outside and s.can_held[1] and not s.can_other_contact),
        Stage(
            STAGE_NAMES[3], lambda s: s.can_held[0] and s.gripper_open(1) and not s.can_touch[1], config.handoff_hold_s
        ),
        Stage(STAGE_NAMES[4], lambda s: s.seal_engaged and s.can_held[0], config.closed_hold_s),
    )


def pepsi_unsafe(config: PepsiMonitorConfig, rules: SafetyRules | None = None):
    """The unsafe rules: ``state -> reason | None`` (see the module docstring).

    Args:
        rules: the shared rules of the trial (a new ``SafetyRules(config.safety)`` if
            None); the monitor resets them with each trial.
    """
    rules = SafetyRules(config.safety) if rules is None else rules

    def unsafe(s: PepsiState) -> str | None:
        if s.fridge_force > config.max_contact_force:
            return f"robot-fridge contact force {s.fridge_force:.0f} N > {config.max_contact_force:.0f} N"
        return rules(s.safety)

    return unsafe


def pepsi_monitor(config: PepsiMonitorConfig | None = None) -> StageMonitor[PepsiState]:
    """A :class:`StageMonitor` over :class:`PepsiState` with the Pepsi stages and rules."""
    config = config or PepsiMonitorConfig()
    rules = SafetyRules(config.safety)
    return StageMonitor(
        pepsi_stages(config),
        config.budget_s,
        unsafe=pepsi_unsafe(config, rules),
        force=lambda s: s.fridge_force,
        on_reset=rules.reset,
    )
