"""Tests of the door monitor: ordered stages, success hold, unsafe endings, budget."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.door import DoorConfig
from dele_wbc.tasks.door.monitor import (
    NUM_STAGES,
    STAGE_NAMES,
    DoorMonitor,
    MonitorConfig,
    MonitorError,
    door_open_degrees,
    latch_released,
)
from dele_wbc.tasks.door.state import Contact, DoorState

DT = 0.002
CLOSED = (False, True)  # right gripper closed
OPEN = (False, False)


def door(angle_deg=0.0, lever=0.0, latched=None):
    angle = math.radians(angle_deg)
    if latched is None:
        latched = angle < 0.01 and lever < 0.3
    return DoorState(
        door_angle=angle,
        door_velocity=0.0,
        lever_angle=lever,
        lever_velocity=0.0,
        bolt_position=0.028 * lever,
        latched=latched,
        handle_pose=np.eye(4),
    )


def contact(robot, door_geom, force=5.0, flip=False):
    a, b = (door_geom, robot) if flip else (robot, door_geom)
    return Contact(geom1=a, geom2=b, geom1_id=0, geom2_id=1, normal_force=force, pos=np.zeros(3))


PAD_L = "astribot_gripper_right_pad_L"
PAD_R = "astribot_gripper_right_pad_R"
GRIP = "door_lever_grip"
GRASP = [contact(PAD_L, GRIP), contact(PAD_R, GRIP, flip=True)]


class Clock:
    """Feeds a monitor at the physics rate."""

    def __init__(self, monitor=None):
        self.monitor = monitor if monitor is not None else DoorMonitor()
        self.step = 0

    @property
    def t(self):
        return self.step * DT

    def run(self, seconds, state, contacts=(), closed=OPEN):
        status = self.monitor.status
        for _ in range(round(seconds / DT)):
            self.step += 1
            status = self.monitor.update(self.t, state, list(contacts), closed)
        return status


def grasped_clock():
    """A clock whose monitor has reached stage 2 (at t = 0.302 s; the hold starts at 0.002 s)."""
    clock = Clock()
    status = clock.run(0.302, door(), GRASP, CLOSED)
    assert status.stage == 2
    return clock


def test_stage_names_and_defaults():
    assert STAGE_NAMES == ("handle contact", "stable grasp", "rotate and push", "sustained opening")
    assert NUM_STAGES == 4
    status = DoorMonitor().status
    assert status.stage == 0 and status.stage_name == "none" and status.progress == 0.0
    assert status.stage_times == (None,) * 4
    assert not (status.success or status.unsafe or status.terminated or status.truncated)
    cfg = MonitorConfig()
    assert cfg.open_angle == pytest.approx(math.radians(45))
    assert cfg.moving_angle == pytest.approx(math.radians(5))
    assert (cfg.open_hold_s, cfg.grasp_hold_s, cfg.budget_s) == (3.0, 0.3, 180.0)
    assert cfg.lever_release_angle == pytest.approx(0.5)


def test_door_angle_helpers():
    assert door_open_degrees(door(45.0)) == pytest.approx(45.0)
    assert door_open_degrees(door(0.0)) == 0.0
    assert latch_released(door(0.0, lever=0.0), 0.36) is False
    assert latch_released(door(0.0, lever=0.4, latched=True), 0.36) is True  # by the lever
    assert latch_released(door(0.0, lever=0.1, latched=False), 0.36) is True  # by the bolt
    assert latch_released(door(2.0), 0.36) is True  # open: the bolt is past the keeper


@pytest.mark.parametrize(
    "robot",
    [
        "astribot_gripper_right_pad_L",
        "astribot_gripper_left_base#31",
        "astribot_arm_left_palm_collision",
    ],
)
def test_handle_contact_by_any_hand_geom(robot):
    clock = Clock()
    status = clock.run(0.01, door(), [contact(robot, "door_lever_neck")])
    assert status.stage == 1 and status.stage_name == "handle contact"
    assert status.stage_times[0] == pytest.approx(DT)
    assert status.progress == 0.25


@pytest.mark.parametrize(
    "contacts",
    [
        [contact("astribot_arm_right_link_5_collision", GRIP)],  # not a hand
        [contact(PAD_L, "door_leaf_panel")],  # not the lever
        [contact(PAD_L, GRIP, force=0.1)],  # below touch_force
        [contact("floor", GRIP)],  # not the robot
    ],
)
def test_no_handle_contact(contacts):
    assert Clock().run(0.1, door(), contacts).stage == 0


def test_stable_grasp_needs_both_pads_closed_and_the_hold():
    # one pad only, or gripper open, or the wrong gripper closed: contact, no grasp
    for contacts, closed in (
        (GRASP[:1], CLOSED),
        (GRASP, OPEN),
        (GRASP, (True, False)),
        ([contact(PAD_L, GRIP), contact("astribot_gripper_left_pad_R", GRIP)], (True, True)),
    ):
        assert Clock().run(1.0, door(), contacts, closed).stage == 1
    clock = Clock()
    assert clock.run(0.300, door(), GRASP, CLOSED).stage == 1  # held 0.298 s
    status = clock.run(0.002, door(), GRASP, CLOSED)
    assert status.stage == 2 and status.stage_name == "stable grasp"
    assert status.stage_times[0] == pytest.approx(DT)  # clock started at the first sample
    assert status.stage_times[1] == pytest.approx(0.3 + DT)


def test_grasp_clock_resets_when_a_pad_slips():
    clock = Clock()
    clock.run(0.2, door(), GRASP, CLOSED)
    clock.run(0.002, door(), GRASP[:1], CLOSED)  # slip for one step
    assert clock.run(0.28, door(), GRASP, CLOSED).stage == 1
    status = clock.run(0.03, door(), GRASP, CLOSED)
    assert status.stage == 2
    assert status.stage_times[1] == pytest.approx(0.202 + 0.002 + 0.3)


def test_left_gripper_and_float_bits():
    pads = [
        contact("astribot_gripper_left_pad_L", GRIP),
        contact("astribot_gripper_left_pad_R", GRIP),
    ]
    assert Clock().run(0.4, door(), pads, np.array([0.9, 0.0])).stage == 2
    assert Clock().run(0.4, door(), pads, np.array([0.4, 1.0])).stage == 1


def test_rotate_and_push():
    clock = grasped_clock()
    # latch released while grasped, door not yet beyond 5 degrees
    assert clock.run(0.1, door(0.0, lever=0.55), GRASP, CLOSED).stage == 2
    assert clock.run(0.1, door(4.9, lever=0.55), GRASP, CLOSED).stage == 2
    status = clock.run(0.002, door(5.1, lever=0.55), GRASP, CLOSED)
    assert status.stage == 3 and status.stage_name == "rotate and push"
    assert status.stage_times[2] == pytest.approx(clock.t)


def test_rotate_and_push_may_let_go_after_the_release():
    clock = grasped_clock()
    clock.run(0.1, door(0.5, lever=0.6), GRASP, CLOSED)  # released while grasped
    # the hand let go of the lever and pushes the leaf
    palm = [contact("astribot_arm_right_palm_collision", "door_leaf_panel", 20.0)]
    assert clock.run(0.1, door(10.0), palm, OPEN).stage == 3


def test_rotate_and_push_needs_the_grasp_during_the_release():
    clock = grasped_clock()
    clock.run(0.1, door(0.0), [], OPEN)  # let go while still latched
    # the latch released (bolt out of the keeper) and door moving, but not grasped
    assert clock.run(0.5, door(10.0, lever=0.6), [], OPEN).stage == 2
    # grasp again while released: now it counts
    assert clock.run(0.01, door(10.0, lever=0.6), GRASP, CLOSED).stage == 3


def test_stages_only_in_order():
    # the door open beyond 45 degrees for a long time, before any contact
    clock = Clock()
    assert clock.run(5.0, door(60.0), [], OPEN).stage == 0
    # grasp with the door already open: stage 1, then 2 after the hold, then 3
    status = clock.run(0.002, door(60.0), GRASP, CLOSED)
    assert status.stage == 1
    t1 = clock.t
    status = clock.run(0.3, door(60.0), GRASP, CLOSED)
    assert status.stage == 3  # 2 and 3 at the same instant: released, grasped, open
    assert status.stage_times[1] == status.stage_times[2] == pytest.approx(t1 + 0.3)
    # the success clock starts only at stage 3
    assert clock.run(2.99, door(60.0), [], OPEN).stage == 3
    status = clock.run(0.01, door(60.0), [], OPEN)
    assert status.stage == 4 and status.success
    assert status.completion_time == pytest.approx(t1 + 0.3 + 3.0)


def test_success_needs_three_seconds_continuously_above_45_degrees():
    clock = grasped_clock()
    clock.run(0.1, door(10.0, lever=0.6), GRASP, CLOSED)
    assert clock.monitor.status.stage == 3
    clock.run(2.0, door(46.0), [], OPEN)
    status = clock.run(0.002, door(44.0), [], OPEN)  # a dip resets the clock
    assert status.stage == 3
    t0 = clock.t + DT  # first sample above 45 degrees again
    assert clock.run(3.0, door(46.0), [], OPEN).stage == 3  # 2.998 s since t0
    status = clock.run(0.002, door(46.0), [], OPEN)
    assert status.stage == 4 and status.success and status.terminated
    assert not status.unsafe and not status.truncated
    assert status.stage_name == "sustained opening" and status.progress == 1.0
    assert status.completion_time == pytest.approx(t0 + 3.0)
    # exactly 45 degrees is not beyond 45
    clock = grasped_clock()
    clock.run(0.1, door(10.0, lever=0.6), GRASP, CLOSED)
    assert clock.run(5.0, door(45.0), [], OPEN).stage == 3


def test_highest_stage_never_decreases_and_final_status_is_kept():
    clock = grasped_clock()
    status = clock.run(1.0, door(0.0), [], OPEN)  # let go
    assert status.stage == 2 and status.stage_times[1] is not None
    clock.run(0.1, door(10.0, lever=0.6), GRASP, CLOSED)
    final = clock.run(3.1, door(50.0), [], OPEN)
    assert final.success
    # after the ending, updates return the final status unchanged
    later = clock.run(
        1.0, door(0.0), [contact("astribot_chassis_collision", "door_wall_left", 999)]
    )
    assert later == final


@pytest.mark.parametrize("flip", [False, True])
def test_unsafe_by_excessive_contact_force(flip):
    clock = grasped_clock()
    status = clock.run(0.002, door(0.0), [contact(PAD_L, GRIP, 401.0, flip=flip)], CLOSED)
    assert status.unsafe and status.terminated and not status.success
    assert "excessive contact force" in status.unsafe_reason
    assert PAD_L in status.unsafe_reason and GRIP in status.unsafe_reason
    assert status.stage == 2  # kept, not advanced
    assert status.peak_force == pytest.approx(401.0)


def test_contact_force_is_summed_per_geom_pair():
    monitor = DoorMonitor()
    pair = [contact(PAD_L, GRIP, 250.0), contact(PAD_L, GRIP, 250.0, flip=True)]
    assert monitor.update(0.002, door(), pair, CLOSED).unsafe
    split = [contact(PAD_L, GRIP, 250.0), contact(PAD_R, GRIP, 250.0)]
    monitor.reset()
    status = monitor.update(0.002, door(), split, CLOSED)
    assert not status.unsafe and status.peak_force == 250.0
    # contacts that are not robot-door are ignored, whatever their force
    monitor.reset()
    assert not monitor.update(0.002, door(), [contact("floor", "door_wall_left", 1e4)], OPEN).unsafe


@pytest.mark.parametrize(
    "frame_geom", ["door_frame_latch_jamb", "door_frame_head", "door_wall_right", "door_keeper"]
)
def test_unsafe_by_striking_the_frame(frame_geom):
    monitor = DoorMonitor()
    robot = "astribot_arm_right_link_5_collision"
    assert not monitor.update(0.002, door(), [contact(robot, frame_geom, 50.0)], OPEN).unsafe
    status = monitor.update(0.004, door(), [contact(robot, frame_geom, 51.0)], OPEN)
    assert status.unsafe and status.terminated
    assert status.unsafe_reason.startswith("robot struck the frame")


def test_hands_may_touch_the_frame_and_links_may_push_the_leaf():
    monitor = DoorMonitor()
    ok = [
        contact("astribot_gripper_right_pad_L", "door_frame_latch_jamb", 120.0),
        contact("astribot_arm_left_palm_collision", "door_wall_left", 120.0),
        contact("astribot_arm_right_link_5_collision", "door_leaf_panel", 120.0),
    ]
    assert not monitor.update(0.002, door(), ok, OPEN).unsafe
    bad = [contact("astribot_gripper_right_pad_L", "door_frame_latch_jamb", 450.0)]
    assert monitor.update(0.004, door(), bad, OPEN).unsafe


def test_budget_truncation():
    monitor = DoorMonitor(MonitorConfig(budget_s=1.0))
    assert not monitor.update(0.998, door(), [], OPEN).truncated
    status = monitor.update(1.0, door(), [], OPEN)
    assert status.truncated and not status.terminated and not status.success
    assert monitor.update(1.5, door(), GRASP, CLOSED) == status  # frozen
    # the budget counts from the reset's start time
    monitor.reset(start_time=10.0)
    assert not monitor.update(10.5, door(), [], OPEN).truncated
    status = monitor.update(11.0, door(), [], OPEN)
    assert status.truncated and status.sim_time == pytest.approx(1.0)


def test_success_at_the_budget_is_a_success():
    # stages 2 and 3 at 0.302 s, the 3 s hold completes at 3.302 s = the budget
    clock = Clock(DoorMonitor(MonitorConfig(budget_s=3.302)))
    clock.run(0.3, door(), GRASP, CLOSED)
    clock.run(0.002, door(50.0, lever=0.6), GRASP, CLOSED)
    status = clock.run(3.0, door(50.0), [], OPEN)
    assert clock.t == pytest.approx(3.302)
    assert status.success and not status.truncated
    assert status.completion_time == pytest.approx(3.302)


def test_reset_starts_over():
    clock = grasped_clock()
    clock.monitor.reset()
    assert clock.monitor.status.stage == 0
    assert clock.monitor.update(0.002, door(), [], OPEN).stage == 0


def test_input_errors():
    monitor = DoorMonitor()
    monitor.update(1.0, door(), [], OPEN)
    with pytest.raises(MonitorError, match="backwards"):
        monitor.update(0.5, door(), [], OPEN)
    with pytest.raises(MonitorError, match="two values"):
        monitor.update(1.1, door(), [], (True,))


def test_config_validation_and_for_door():
    with pytest.raises(ConfigError):
        MonitorConfig(open_hold_s=-1.0)
    with pytest.raises(ConfigError):
        MonitorConfig(budget_s=0.0)
    with pytest.raises(ConfigError):
        MonitorConfig(max_contact_force=float("nan"))
    with pytest.raises(ConfigError):
        MonitorConfig(moving_angle=1.0, open_angle=0.5)
    with pytest.raises(ConfigError):
        MonitorConfig(grasp_hold_s=True)
    with pytest.raises(ConfigError):
        MonitorConfig(strike_force=500.0)
    cfg = MonitorConfig.for_door(DoorConfig(latch_travel=0.025), budget_s=60)
    assert cfg.lever_release_angle == pytest.approx(
        DoorConfig(latch_travel=0.025).lever_release_angle
    )
    assert cfg.budget_s == 60.0 and isinstance(cfg.budget_s, float)


def test_lever_release_threshold_releases_before_the_bolt_flag():
    cfg = MonitorConfig(lever_release_angle=0.3)
    clock = Clock(DoorMonitor(cfg))
    clock.run(0.302, door(), GRASP, CLOSED)
    # the bolt flag says latched (lagging bolt) but the lever is past the threshold
    clock.run(0.01, door(0.0, lever=0.35, latched=True), GRASP, CLOSED)
    assert clock.run(0.01, door(6.0, lever=0.35, latched=False), [], OPEN).stage == 3
