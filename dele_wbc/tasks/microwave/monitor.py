"""The microwave popcorn task's five ordered stages, on the generic :class:`StageMonitor`.

The paper's stages for "put the popcorn in the microwave and start it", each a
predicate over :class:`~.state.MicrowaveState`:

1. **door open**: the door beyond ``open_angle`` (60 degrees: from there the
   leaf no longer stands in front of the cavity's opening along the package's path);
2. **package pickup**: the package held between both pads of one gripper
   (:mod:`~dele_wbc.tasks.grasp`) and lifted (its lowest corner 1 cm above the
   counter, not touching it), for ``pickup_hold_s``;
3. **insertion**: the package wholly inside the cavity and released (no robot
   geom touching it), for ``insert_hold_s`` (it rests there);
4. **door closed**: the catch engaged;
5. **heating started** (full success): the appliance's heating state on, with
   the package inside the cavity.

Order, holds and the budget are :class:`~dele_wbc.tasks.stages.StageMonitor`'s
rules: a stage counts only after all earlier ones, a later state does not
credit a skipped stage, a hold's clock starts no earlier than its predecessor.

Unsafe (a failure that ends the trial): a robot geom pressing on any part of
the scene (counter, cabinet, door, button, package) with more than
``max_contact_force`` summed over the geom pair (400 N, the door task's figure:
what the shoulder can push at full reach), or a rule every task shares
(:mod:`~dele_wbc.tasks.safety`, thresholds ``safety``): a link that is not a hand
striking any part of the scene, a hand slammed into it, the package on the
floor, fallen off its support or tipped over.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..._fields import InstanceOf, checked
from ..params import check_fields, param
from ..safety import SafetyConfig, SafetyRules, check_below_max_force
from ..stages import Stage, StageMonitor
from .state import MicrowaveState

__all__ = ["STAGE_NAMES", "MicrowaveMonitorConfig", "microwave_monitor", "microwave_stages"]

STAGE_NAMES = ("door open", "package pickup", "insertion", "door closed", "heating started")


@dataclass(frozen=True)
class MicrowaveMonitorConfig:
    """Thresholds of the microwave monitor (radians, seconds, newtons); reasons in the module docstring.

    Each field is a :func:`~dele_wbc.tasks.params.param` with its valid range (``open_angle``
    within the door hinge's 115 degrees).

    Raises:
        ConfigError: a threshold that is not a number in its range, or a force of
            ``safety`` above ``max_contact_force``.
    """

    open_angle: float = param(math.radians(60.0), 0.2, 1.9, "rad")
    pickup_hold_s: float = param(0.2, 0.0, 10.0, "s")
    insert_hold_s: float = param(0.3, 0.0, 10.0, "s")
    budget_s: float = param(180.0, 1.0, 3600.0, "s")
    max_contact_force: float = param(400.0, 50.0, 5000.0, "N")
    safety: SafetyConfig = checked(InstanceOf(SafetyConfig), SafetyConfig())

    def __post_init__(self) -> None:
        check_fields(self)
        check_below_max_force("MicrowaveMonitorConfig", self.safety, self.max_contact_force)


def microwave_stages(config: MicrowaveMonitorConfig) -> tuple[Stage, ...]:
    """The five stages as data."""
    return (
        Stage(STAGE_NAMES[0], lambda s: s.door_angle > config.open_angle),
        Stage(STAGE_NAMES[1], lambda s: any(s.package_held) and s.package_lifted, config.pickup_hold_s),
        Stage(STAGE_NAMES[2], lambda s: s.package_inside and not s.package_touched, config.insert_hold_s),
        Stage(STAGE_NAMES[3], lambda s: s.catch_engaged),
        Stage(STAGE_NAMES[4], lambda s: s.heating and s.package_inside),
    )


def unsafe_reason(
    state: MicrowaveState, config: MicrowaveMonitorConfig, rules: SafetyRules | None = None
) -> str | None:
    """Why ``state`` is unsafe (module docstring), or None.

    Args:
        rules: the shared rules of the trial, fed every state in time order; None
            reads ``state`` alone (every hand contact taken as just begun).
    """
    if state.robot_force > config.max_contact_force:
        return (
            f"excessive contact force: {state.robot_force:.0f} N between the robot and the scene "
            f"(max_contact_force {config.max_contact_force:.0f} N)"
        )
    return (SafetyRules(config.safety) if rules is None else rules)(state.safety)


def microwave_monitor(config: MicrowaveMonitorConfig | None = None) -> StageMonitor[MicrowaveState]:
    """A :class:`StageMonitor` over :class:`MicrowaveState` with the five stages and the unsafe rules."""
    config = config or MicrowaveMonitorConfig()
    rules = SafetyRules(config.safety)
    return StageMonitor(
        microwave_stages(config),
        budget_s=config.budget_s,
        unsafe=lambda s: unsafe_reason(s, config, rules),
        force=lambda s: s.robot_force,
        on_reset=rules.reset,
    )
