"""Tests of the Pepsi monitor over scripted states: stages in order only, a later state
does not credit a skipped stage, hold times, unsafe endings and the budget."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.params import override_config
from dele_wbc.tasks.pepsi import STAGE_NAMES, PepsiMonitorConfig, PepsiState, pepsi_monitor
from dele_wbc.tasks.safety import HandContact, SafetyConfig, SafetyReading

DT = 0.01
CANS = np.array([[0.95, -0.18, 1.0], [1.1, -0.26, 1.0], [0.98, -0.31, 1.0]])


def state(**kw) -> PepsiState:
    values = dict(
        door_angle=0.0,
        door_velocity=0.0,
        seal_engaged=True,
        handle_held=(False, False),
        can_held=(False, False),
        can_touch=(False, False),
        can_other_contact=True,
        can_outside=False,
        gripper_closure=(0.0, 0.0),
        can_positions=CANS,
        fridge_force=0.0,
        handle_pose=np.eye(4),
    )
    values.update(kw)
    if "door_angle" in kw and "seal_engaged" not in kw:
        values["seal_engaged"] = kw["door_angle"] < math.radians(0.5)
    return PepsiState(**values)


HANDLE = state(handle_held=(False, True), gripper_closure=(0.0, 0.03))
OPEN = state(door_angle=math.radians(70.0))
EXTRACTED = state(
    door_angle=math.radians(70.0),
    can_held=(False, True),
    can_touch=(False, True),
    can_other_contact=False,
    can_outside=True,
    gripper_closure=(0.0, 0.02),
)
HANDOFF = state(
    door_angle=math.radians(70.0),
    can_held=(True, False),
    can_touch=(True, False),
    can_other_contact=True,
    can_outside=True,
    gripper_closure=(0.02, 0.0),
)
CLOSED = state(
    door_angle=0.0,
    can_held=(True, False),
    can_touch=(True, False),
    can_other_contact=True,
    can_outside=True,
    gripper_closure=(0.02, 0.03),
)


class Clock:
    def __init__(self, monitor=None):
        self.monitor = monitor or pepsi_monitor()
        self.monitor.reset(0.0)
        self.t = 0.0

    def run(self, seconds, s):
        status = self.monitor.status
        for _ in range(round(seconds / DT)):
            self.t += DT
            status = self.monitor.update(self.t, s)
        return status


def test_the_five_stages_in_order_with_their_holds():
    clock = Clock()
    assert clock.monitor.stage_names == STAGE_NAMES and clock.monitor.num_stages == 5
    assert clock.run(0.1, HANDLE).stage == 0  # the 0.2 s hold is not over
    assert clock.run(0.11, HANDLE).stage == 1
    assert clock.run(0.05, OPEN).stage == 2
    assert clock.run(0.05, EXTRACTED).stage == 3
    assert clock.run(0.2, HANDOFF).stage == 3  # 0.3 s hold
    assert clock.run(0.11, HANDOFF).stage == 4
    status = clock.run(0.9, CLOSED)
    assert status.stage == 4 and not status.success  # 1 s hold
    status = clock.run(0.11, CLOSED)
    assert status.success and status.terminated and status.progress == 1.0
    assert status.completion_time == pytest.approx(status.stage_times[-1])
    assert status.stage_times[0] == pytest.approx(0.21)  # held from the first update (0.01 s) for 0.2 s


def test_a_later_state_does_not_credit_a_skipped_stage():
    clock = Clock()
    # the can in the left hand with the door closed, before the handle was ever held
    assert clock.run(2.0, CLOSED).stage == 0
    assert clock.run(1.0, EXTRACTED).stage == 0  # door open (70 deg) but the handle stage is missing
    clock.run(0.3, HANDLE)
    assert clock.monitor.stage == 1
    # stage 3's condition with the door open: stages 2 and 3 in the same update
    status = clock.run(DT, EXTRACTED)
    assert status.stage == 3 and status.stage_times[1] == status.stage_times[2]


def test_stage_predicates_need_every_condition():
    clock = Clock()
    clock.run(0.3, HANDLE)
    clock.run(DT, OPEN)
    for s in (
        state(door_angle=1.2, can_held=(False, True), can_outside=True, can_other_contact=True),  # touches
        state(door_angle=1.2, can_held=(False, True), can_outside=False, can_other_contact=False),  # inside
        state(door_angle=1.2, can_held=(True, False), can_outside=True, can_other_contact=False),
    ):  # left
        assert clock.run(0.1, s).stage == 2
    clock.run(DT, EXTRACTED)
    # both hands on the can, or the right gripper still closed: no handoff
    both = state(
        door_angle=1.2, can_held=(True, True), can_touch=(True, True), can_outside=True, gripper_closure=(0.02, 0.02)
    )
    closed_right = state(
        door_angle=1.2, can_held=(True, False), can_touch=(True, False), can_outside=True, gripper_closure=(0.02, 0.02)
    )
    assert clock.run(1.0, both).stage == 3 and clock.run(1.0, closed_right).stage == 3
    clock.run(0.4, HANDOFF)
    # the door closed but the can dropped from the left hand: no success
    assert clock.run(2.0, state(door_angle=0.0, can_outside=True)).stage == 4


def test_hold_restarts_when_the_condition_breaks():
    clock = Clock()
    clock.run(0.15, HANDLE)
    clock.run(DT, state())
    assert clock.run(0.15, HANDLE).stage == 0
    assert clock.run(0.06, HANDLE).stage == 1


def test_a_fallen_can_or_a_hard_push_ends_the_trial_unsafe():
    clock = Clock()
    fallen = clock.run(DT, state(safety=SafetyReading(on_floor="pepsi_can_back")))
    assert fallen.unsafe and fallen.terminated and fallen.unsafe_reason.startswith("object on the floor")
    assert "pepsi_can_back" in fallen.unsafe_reason
    clock = Clock()
    lower_shelf = SafetyReading(drop=("pepsi_can_right", 0.4))  # a distractor fell to the shelf below
    assert "object off its support: pepsi_can_right" in clock.run(DT, state(safety=lower_shelf)).unsafe_reason
    clock = Clock()
    status = clock.run(DT, state(fridge_force=450.0))
    assert status.unsafe and "450 N" in status.unsafe_reason and status.peak_force == 450.0


def test_budget_truncates_and_overrides_are_checked():
    clock = Clock(pepsi_monitor(PepsiMonitorConfig(budget_s=1.0)))
    status = clock.run(1.0, HANDLE)
    assert status.truncated and not status.terminated and status.stage == 1
    with pytest.raises(ConfigError, match=r"PepsiMonitorConfig.open_angle = 3.0 is outside its range"):
        PepsiMonitorConfig(open_angle=3.0)
    with pytest.raises(ConfigError, match="unknown PepsiMonitorConfig field 'nope'"):
        override_config(PepsiMonitorConfig(), nope=1)


@pytest.mark.parametrize(
    ("reading", "rule"),
    [
        (SafetyReading(tilt=("pepsi_can_back", math.radians(90.0))), "object tipped over: pepsi_can_back stands 90"),
        (
            SafetyReading(strike=("astribot_arm_right_link_3_collision", "pepsi_door_rail_bar", 92.0)),
            "robot struck the scene: astribot_arm_right_link_3_collision hit pepsi_door_rail_bar with 92 N",
        ),
        (
            SafetyReading(
                hands=(HandContact("astribot_gripper_right_pad_L", "pepsi_door_panel", 639.0, (1.0, 0.0, 0.0)),),
                hand_velocities=(("astribot_gripper_right_pad_L", (0.5, 0.0, 0.0)),),
            ),
            "hand slammed into the scene: astribot_gripper_right_pad_L hit pepsi_door_panel at 0.50 m/s, 639 N",
        ),
    ],
)
def test_a_knocked_over_can_a_strike_or_a_slam_ends_the_trial(reading, rule):
    status = Clock().run(DT, state(safety=reading))
    assert status.unsafe and status.terminated and status.unsafe_reason.startswith(rule)


def test_the_shared_thresholds_are_checked_against_the_fridge_force():
    with pytest.raises(ConfigError, match=r"PepsiMonitorConfig\.safety\.strike_force \(450\.0\) exceeds"):
        PepsiMonitorConfig(safety=SafetyConfig(strike_force=450.0))
