"""``PHASES``: the Pepsi expert's phase sequence, in order.

Phases (right hand unless named): reach, approach, grasp (the bar), pull,
release, retreat, round_out, round_in (round the free edge), rail_reach,
rail_approach, rail_grasp, swing, rail_release, rail_retreat, rail_clear (off
the inner face, the hand turned forward so the forearm leaves the door), can_reach,
can_approach, can_grasp, lift, extract, carry (to the handoff point),
left_reach, left_approach, left_grasp (left hand), right_release,
right_retreat, rail2_reach, rail2_approach, rail2_grasp, swing_back,
rail2_release, rail2_retreat, round2_in, round2_out, bar2_reach,
bar2_approach, bar2_grasp (the bar again), push (the door shut by its bar),
bar2_release, bar2_retreat, done.
"""

from __future__ import annotations

__all__ = ["PHASES"]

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
