"""Tests of the door monitor: ordered stages, success hold, unsafe endings, budget."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.contacts import Contact
from dele_wbc.tasks.door import DoorConfig, DoorState, door_ids, door_scene_spec, door_state
from dele_wbc.tasks.door.monitor import NUM_STAGES, STAGE_NAMES, DoorMonitor, door_open_degrees, latch_released
from dele_wbc.tasks.door.monitor_config import MonitorConfig
from dele_wbc.tasks.safety import HandContact, SafetyConfig, SafetyReading
from dele_wbc.tasks.stages import MonitorError

DT = 0.002
UP, DOWN = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])


def door(angle_deg=0.0, lever=0.0, latched=None, pushed=0.0):
    angle = math.radians(angle_deg)
    if latched is None:
        latched = angle < 0.01 and lever < 0.3
    return DoorState(
        door_angle=angle,
        door_velocity=0.0,
        lever_angle=lever,
        lever_velocity=0.0,
        bolt_position=0.028 * lever + pushed,
        bolt_pushed=pushed,
        latched=latched,
        handle_pose=np.eye(4),
    )


def contact(robot, door_geom, force=5.0, flip=False, normal=UP):
    """A contact whose normal points from the robot geom into the door geom (``normal``)."""
    a, b, n = (door_geom, robot, -normal) if flip else (robot, door_geom, normal)
    return Contact(
        geom1=a, geom2=b, geom1_id=0, geom2_id=1, normal_force=force, pos=np.zeros(3), normal=np.asarray(n, float)
    )


PAD_L = "astribot_gripper_right_pad_L"
PAD_R = "astribot_gripper_right_pad_R"
GRIP = "door_lever_grip"
# the grip squeezed between the pads: pad L below pushes up, pad R above pushes down
GRASP = [contact(PAD_L, GRIP, 20.0, normal=UP), contact(PAD_R, GRIP, 20.0, flip=True, normal=DOWN)]


class Clock:
    """Feeds a monitor at the physics rate."""

    def __init__(self, monitor=None):
        self.monitor = monitor if monitor is not None else DoorMonitor()
        self.step = 0

    @property
    def t(self):
        return self.step * DT

    def run(self, seconds, state, contacts=()):
        status = self.monitor.status
        for _ in range(round(seconds / DT)):
            self.step += 1
            status = self.monitor.update(self.t, state, list(contacts))
        return status


def grasped_clock():
    """A clock whose monitor has reached stage 2 (at t = 0.302 s; the hold starts at 0.002 s)."""
    clock = Clock()
    status = clock.run(0.302, door(), GRASP)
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


def _tilted(angle_deg):
    """UP tilted by ``angle_deg`` towards +x."""
    a = math.radians(angle_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


@pytest.mark.parametrize(
    "contacts",
    [
        # fingertips of a closed gripper resting on top of the grip: both push down
        [contact(PAD_L, GRIP, 20.0, normal=DOWN), contact(PAD_R, GRIP, 20.0, normal=DOWN)],
        # fingertip edges on the grip's upper flanks (10 mm gap on a 21 mm grip)
        [contact(PAD_L, GRIP, 20.0, normal=_tilted(180 - 61)), contact(PAD_R, GRIP, 20.0, normal=_tilted(180 + 61))],
        # one pad pressing the grip (the other pad off it, or barely on it)
        [contact(PAD_L, GRIP, 40.0, normal=UP)],
        [contact(PAD_L, GRIP, 40.0, normal=UP), contact(PAD_R, GRIP, 1.0, normal=DOWN)],
        # an open gripper around the grip, pads brushing it
        [contact(PAD_L, GRIP, 0.6, normal=UP), contact(PAD_R, GRIP, 0.6, normal=DOWN)],
        # pinched at the fingertips, 3 mm past their ends: normals 30 degrees apart
        [contact(PAD_L, GRIP, 20.0, normal=_tilted(15)), contact(PAD_R, GRIP, 20.0, normal=-_tilted(-15))],
        # both pads squeezing, but of different grippers
        [contact(PAD_L, GRIP, 20.0, normal=UP), contact("astribot_gripper_left_pad_R", GRIP, 20.0, normal=DOWN)],
        # both pads squeezing the leaf, not the lever
        [contact(PAD_L, "door_leaf_panel", 20.0, normal=UP), contact(PAD_R, "door_leaf_panel", 20.0, normal=DOWN)],
    ],
)
def test_no_stable_grasp_without_the_grip_between_both_pads(contacts):
    """Touching, resting on top, one pad, an open gripper or a fingertip pinch: contact only."""
    assert Clock().run(1.0, door(), contacts).stage < 2


def test_stable_grasp_needs_both_pads_and_the_hold():
    clock = Clock()
    assert clock.run(0.300, door(), GRASP).stage == 1  # held 0.298 s
    status = clock.run(0.002, door(), GRASP)
    assert status.stage == 2 and status.stage_name == "stable grasp"
    assert status.stage_times[0] == pytest.approx(DT)  # clock started at the first sample
    assert status.stage_times[1] == pytest.approx(0.3 + DT)


def test_stable_grasp_from_several_contacts_per_pad():
    """Two contact points per pad (box on capsule), each below the force threshold, normals
    10 degrees off: the force-weighted pad normals are opposed within 20 degrees."""
    contacts = [
        contact(PAD_L, GRIP, 3.0, normal=_tilted(10)),
        contact(PAD_L, "door_lever_neck", 3.0, normal=_tilted(-10)),
        contact(PAD_R, GRIP, 3.0, normal=-_tilted(10)),
        contact(PAD_R, GRIP, 3.0, flip=True, normal=-_tilted(-10)),
    ]
    assert Clock().run(0.4, door(), contacts).stage == 2


def test_grasp_clock_resets_when_a_pad_slips():
    clock = Clock()
    clock.run(0.2, door(), GRASP)
    clock.run(0.002, door(), GRASP[:1])  # slip for one step
    assert clock.run(0.28, door(), GRASP).stage == 1
    status = clock.run(0.03, door(), GRASP)
    assert status.stage == 2
    assert status.stage_times[1] == pytest.approx(0.202 + 0.002 + 0.3)


def test_left_gripper_grasps_too():
    pads = [
        contact("astribot_gripper_left_pad_L", GRIP, 20.0, normal=DOWN),
        contact("astribot_gripper_left_pad_R", GRIP, 20.0, normal=UP),
    ]
    assert Clock().run(0.4, door(), pads).stage == 2


def test_rotate_and_push():
    clock = grasped_clock()
    # latch released while grasped, door not yet beyond 5 degrees
    assert clock.run(0.1, door(0.0, lever=0.55), GRASP).stage == 2
    assert clock.run(0.1, door(4.9, lever=0.55), GRASP).stage == 2
    status = clock.run(0.002, door(5.1, lever=0.55), GRASP)
    assert status.stage == 3 and status.stage_name == "rotate and push"
    assert status.stage_times[2] == pytest.approx(clock.t)


def test_rotate_and_push_may_let_go_after_the_release():
    clock = grasped_clock()
    clock.run(0.1, door(0.5, lever=0.6), GRASP)  # released while grasped
    # the hand let go of the lever and pushes the leaf
    palm = [contact("astribot_arm_right_palm_collision", "door_leaf_panel", 20.0)]
    assert clock.run(0.1, door(10.0), palm).stage == 3


def test_rotate_and_push_needs_the_grasp_during_the_release():
    clock = grasped_clock()
    clock.run(0.1, door(0.0), [])  # let go while still latched
    # the latch released (bolt out of the keeper) and door moving, but not grasped
    assert clock.run(0.5, door(10.0, lever=0.6), []).stage == 2
    # grasp again while released: now it counts
    assert clock.run(0.01, door(10.0, lever=0.6), GRASP).stage == 3


def test_stages_only_in_order():
    # the door open beyond 45 degrees for a long time, before any contact
    clock = Clock()
    assert clock.run(5.0, door(60.0), []).stage == 0
    # grasp with the door already open: stage 1, then 2 after the hold, then 3
    status = clock.run(0.002, door(60.0), GRASP)
    assert status.stage == 1
    t1 = clock.t
    status = clock.run(0.3, door(60.0), GRASP)
    assert status.stage == 3  # 2 and 3 at the same instant: released, grasped, open
    assert status.stage_times[1] == status.stage_times[2] == pytest.approx(t1 + 0.3)
    # the success clock starts only at stage 3
    assert clock.run(2.99, door(60.0), []).stage == 3
    status = clock.run(0.01, door(60.0), [])
    assert status.stage == 4 and status.success
    assert status.completion_time == pytest.approx(t1 + 0.3 + 3.0)


def test_success_needs_three_seconds_continuously_above_45_degrees():
    clock = grasped_clock()
    clock.run(0.1, door(10.0, lever=0.6), GRASP)
    assert clock.monitor.status.stage == 3
    clock.run(2.0, door(46.0), [])
    status = clock.run(0.002, door(44.0), [])  # a dip resets the clock
    assert status.stage == 3
    t0 = clock.t + DT  # first sample above 45 degrees again
    assert clock.run(3.0, door(46.0), []).stage == 3  # 2.998 s since t0
    status = clock.run(0.002, door(46.0), [])
    assert status.stage == 4 and status.success and status.terminated
    assert not status.unsafe and not status.truncated
    assert status.stage_name == "sustained opening" and status.progress == 1.0
    assert status.completion_time == pytest.approx(t0 + 3.0)
    # exactly 45 degrees is not beyond 45
    clock = grasped_clock()
    clock.run(0.1, door(10.0, lever=0.6), GRASP)
    assert clock.run(5.0, door(45.0), []).stage == 3


def test_highest_stage_never_decreases_and_final_status_is_kept():
    clock = grasped_clock()
    status = clock.run(1.0, door(0.0), [])  # let go
    assert status.stage == 2 and status.stage_times[1] is not None
    clock.run(0.1, door(10.0, lever=0.6), GRASP)
    final = clock.run(3.1, door(50.0), [])
    assert final.success
    # after the ending, updates return the final status unchanged
    later = clock.run(1.0, door(0.0), [contact("astribot_chassis_collision", "door_wall_left", 999)])
    assert later == final


@pytest.mark.parametrize("flip", [False, True])
def test_unsafe_by_excessive_contact_force(flip):
    clock = grasped_clock()
    status = clock.run(0.002, door(0.0), [contact(PAD_L, GRIP, 401.0, flip=flip)])
    assert status.unsafe and status.terminated and not status.success
    assert "excessive contact force" in status.unsafe_reason
    assert PAD_L in status.unsafe_reason and GRIP in status.unsafe_reason
    assert status.stage == 2  # kept, not advanced
    assert status.peak_force == pytest.approx(401.0)


def test_contact_force_is_summed_per_geom_pair():
    monitor = DoorMonitor()
    pair = [contact(PAD_L, GRIP, 250.0), contact(PAD_L, GRIP, 250.0, flip=True)]
    assert monitor.update(0.002, door(), pair).unsafe
    split = [contact(PAD_L, GRIP, 250.0), contact(PAD_R, GRIP, 250.0)]
    monitor.reset()
    status = monitor.update(0.002, door(), split)
    assert not status.unsafe and status.peak_force == 250.0
    # contacts that are not robot-door are ignored, whatever their force
    monitor.reset()
    assert not monitor.update(0.002, door(), [contact("floor", "door_wall_left", 1e4)]).unsafe


@pytest.mark.parametrize("frame_geom", ["door_frame_latch_jamb", "door_frame_head", "door_wall_right", "door_keeper"])
def test_unsafe_by_striking_the_frame(frame_geom):
    monitor = DoorMonitor()
    robot = "astribot_arm_right_link_5_collision"
    assert not monitor.update(0.002, door(), [], SafetyReading(strike=(robot, frame_geom, 50.0))).unsafe
    status = monitor.update(0.004, door(), [], SafetyReading(strike=(robot, frame_geom, 51.0)))
    assert status.unsafe and status.terminated
    assert status.unsafe_reason.startswith("robot struck the scene") and frame_geom in status.unsafe_reason


def test_a_hand_arriving_on_the_frame_above_the_slam_force_ends_the_trial():
    monitor = DoorMonitor()
    pad = "astribot_gripper_right_pad_L"
    below = SafetyConfig().slam_force

    fast = 2.0 * SafetyConfig().slam_speed

    def touch(t, force):
        reading = SafetyReading(
            time=t,
            hands=(HandContact(pad, "door_frame_latch_jamb", force, (1.0, 0.0, 0.0)),),
            hand_velocities=((pad, (fast, 0.0, 0.0)),),
        )
        return monitor.update(t, door(), [], reading)

    assert not touch(0.002, below).unsafe
    monitor.reset()
    status = touch(0.002, below + 1.0)
    assert status.unsafe and status.unsafe_reason.startswith("hand slammed into the scene")
    assert pad in status.unsafe_reason


def test_a_hand_may_lean_on_the_door_once_it_has_arrived():
    monitor = DoorMonitor()
    config = SafetyConfig()
    fast = ((PAD_L, (2.0 * config.slam_speed, 0.0, 0.0)),)

    def reading(t, force):
        return SafetyReading(time=t, hands=(HandContact(PAD_L, GRIP, force, (1.0, 0.0, 0.0)),), hand_velocities=fast)

    t = 0.0
    for k in range(60):  # a fast, light touch that builds past the slam force after the window
        t = 0.002 + 0.01 * k
        load = 10.0 if t < config.slam_window + 0.01 else 1.5 * config.slam_force
        assert not monitor.update(t, door(), [], reading(t, load)).unsafe
    monitor.reset(start_time=t)  # a new trial: the same touch is an onset again
    assert monitor.update(t + 0.01, door(), [], reading(t + 0.01, 1.5 * config.slam_force)).unsafe


def test_budget_truncation():
    monitor = DoorMonitor(MonitorConfig(budget_s=1.0))
    assert not monitor.update(0.998, door(), []).truncated
    status = monitor.update(1.0, door(), [])
    assert status.truncated and not status.terminated and not status.success
    assert monitor.update(1.5, door(), GRASP) == status  # frozen
    # the budget counts from the reset's start time
    monitor.reset(start_time=10.0)
    assert not monitor.update(10.5, door(), []).truncated
    status = monitor.update(11.0, door(), [])
    assert status.truncated and status.sim_time == pytest.approx(1.0)


def test_success_at_the_budget_is_a_success():
    # stages 2 and 3 at 0.302 s, the 3 s hold completes at 3.302 s = the budget
    clock = Clock(DoorMonitor(MonitorConfig(budget_s=3.302)))
    clock.run(0.3, door(), GRASP)
    clock.run(0.002, door(50.0, lever=0.6), GRASP)
    status = clock.run(3.0, door(50.0), [])
    assert clock.t == pytest.approx(3.302)
    assert status.success and not status.truncated
    assert status.completion_time == pytest.approx(3.302)


def test_reset_starts_over():
    clock = grasped_clock()
    clock.monitor.reset()
    assert clock.monitor.status.stage == 0
    assert clock.monitor.update(0.002, door(), []).stage == 0


def test_input_errors():
    monitor = DoorMonitor()
    monitor.update(1.0, door(), [])
    with pytest.raises(MonitorError, match="backwards"):
        monitor.update(0.5, door(), [])


def test_lever_release_threshold_releases_before_the_bolt_flag():
    cfg = MonitorConfig(lever_release_angle=0.3)
    clock = Clock(DoorMonitor(cfg))
    clock.run(0.302, door(), GRASP)
    # the bolt flag says latched (lagging bolt) but the lever is past the threshold
    clock.run(0.01, door(0.0, lever=0.37, latched=True), GRASP)
    assert clock.run(0.01, door(6.0, lever=0.37, latched=False), []).stage == 3


@pytest.mark.parametrize(
    "forced, reason",
    [
        (door(0.0, pushed=0.003), "pushed 3.0 mm into the leaf"),  # bolt driven in, lever at rest
        (door(1.0, latched=False), "opened to 1.0 deg with the bolt still out"),  # through the keeper
        (door(0.0, lever=0.2, pushed=0.0025), "without the lever"),  # lever short of the release
    ],
)
def test_a_latch_forced_open_is_unsafe(forced, reason):
    """Once the bolt sat in the keeper, it may leave only through the lever."""
    clock = grasped_clock()
    status = clock.run(0.01, forced, GRASP)
    assert status.unsafe and status.terminated and not status.success
    assert "latch forced open" in status.unsafe_reason and reason in status.unsafe_reason
    assert status.stage == 2  # an unsafe update advances nothing


def test_relatching_on_the_bevel_is_not_forcing_the_latch():
    """A door swung shut pushes the bolt in on its bevel and lets it snap back: safe; the
    pocket is armed again after the snap, so forcing the re-latched door is unsafe."""
    clock = Clock()
    clock.run(0.1, door(0.0))  # latched at rest: armed
    clock.run(0.1, door(0.0, lever=0.6))  # released through the lever
    clock.run(0.5, door(30.0))  # open, bolt out
    clock.run(0.1, door(1.5, latched=False, pushed=0.006))  # the bevel meets the keeper
    status = clock.run(0.1, door(0.3, pushed=0.011))  # sliding past it, bolt pushed in
    assert not status.unsafe
    status = clock.run(0.1, door(0.0))  # snapped into the pocket
    assert not status.unsafe
    status = clock.run(0.01, door(0.0, pushed=0.004))  # now forced
    assert status.unsafe and "latch forced open" in status.unsafe_reason


def test_a_latch_not_yet_seen_in_its_pocket_is_not_watched():
    """A trial that starts with the door open has no latch to force until it re-latches."""
    clock = Clock()
    assert not clock.run(0.1, door(20.0)).unsafe
    assert not clock.run(0.1, door(0.5, latched=False, pushed=0.01)).unsafe


def test_a_bolt_forced_in_in_the_scene_ends_the_trial_unsafe():
    """Physics: a 60 N shove on the bolt (lever untouched) while the door is pushed drives
    the bolt in and lets the door open; the monitor, fed the scene's state, calls it unsafe."""
    model = door_scene_spec(DoorConfig()).compile()
    data = mujoco.MjData(model)
    ids = door_ids(model)
    bolt = model.body("door_bolt").id
    monitor = DoorMonitor()
    mujoco.mj_forward(model, data)
    status = monitor.update(0.0, door_state(model, data, ids), [])
    for _ in range(500):
        data.xfrc_applied[bolt, :3] = [0.0, 60.0, 0.0]  # +y: into the leaf
        data.xfrc_applied[ids.leaf_body, :3] = [30.0, 0.0, 0.0]
        mujoco.mj_step(model, data)
        status = monitor.update(data.time, door_state(model, data, ids), [])
        if status.terminated:
            break
    assert status.unsafe and "latch forced open" in status.unsafe_reason
    assert door_state(model, data, ids).lever_angle < 0.05


@pytest.mark.parametrize(
    ("reading", "rule"),
    [
        (SafetyReading(on_floor="door_wedge"), "object on the floor: door_wedge"),
        (SafetyReading(drop=("door_wedge", 0.3)), "object off its support: door_wedge"),
        (SafetyReading(tilt=("door_wedge", math.radians(80.0))), "object tipped over: door_wedge"),
    ],
)
def test_a_free_object_added_to_the_door_scene_is_read_by_the_same_rules(reading, rule):
    # the door's scene has none today; one added to it needs no rule of its own
    status = DoorMonitor().update(0.002, door(), [], reading)
    assert status.unsafe and status.unsafe_reason.startswith(rule)
