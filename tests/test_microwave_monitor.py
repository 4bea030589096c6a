"""The microwave's five stages over scripted states: order only, no skipped credit, holds, unsafe."""

import math
from dataclasses import replace

import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.microwave.monitor import STAGE_NAMES, MicrowaveMonitorConfig, microwave_monitor
from dele_wbc.tasks.microwave.state import MicrowaveState
from dele_wbc.tasks.params import override_config
from dele_wbc.tasks.safety import HandContact, SafetyConfig, SafetyReading

REST = MicrowaveState(
    door_angle=0.0, door_velocity=0.0, plunger_travel=0.0, catch_engaged=True, button_travel=0.0,
    heating=False, turntable_speed=0.0, package_pose=np.eye(4), package_inside=False, package_lifted=False,
    package_held=(False, False), package_touched=False, grip_held=(False, False), gripper_closure=(0.0, 0.0),
    robot_force=0.0, grip_pose=np.eye(4), button_pos=np.zeros(3),
)  # fmt: skip
OPEN = replace(REST, door_angle=math.radians(80.0), catch_engaged=False)
PICKED = replace(OPEN, package_held=(False, True), package_lifted=True, package_touched=True)
INSERTED = replace(OPEN, package_inside=True)
CLOSED = replace(INSERTED, door_angle=0.0, catch_engaged=True)
HEATING = replace(CLOSED, heating=True)


def _feed(monitor, states, t0=0.0, dt=0.01):
    t = t0
    for s in states:
        status = monitor.update(t, s)
        t += dt
    return status, t


def test_stage_names_are_the_papers():
    m = microwave_monitor()
    assert m.stage_names == ("door open", "package pickup", "insertion", "door closed", "heating started")
    assert STAGE_NAMES == m.stage_names and m.num_stages == 5


def test_full_sequence_reaches_success_with_holds():
    m = microwave_monitor()
    status, t = _feed(m, [REST] * 5 + [OPEN] * 5)
    assert status.stage == 1
    status, t = _feed(m, [PICKED] * 20, t)  # 0.19 s: short of the 0.2 s hold
    assert status.stage == 1
    status, t = _feed(m, [PICKED], t)
    assert status.stage == 2 and status.stage_times[1] == pytest.approx(0.30)
    status, t = _feed(m, [INSERTED] * 30, t)  # 0.29 s of the 0.3 s hold
    assert status.stage == 2
    status, t = _feed(m, [INSERTED, CLOSED], t)
    assert status.stage == 4
    status, t = _feed(m, [HEATING], t)
    assert status.success and status.terminated and status.stage == 5
    assert status.completion_time == pytest.approx(t - 0.01)


def test_a_later_state_does_not_credit_a_skipped_stage():
    m = microwave_monitor()
    # heating with the package inside, but the door was never opened in this trial's order
    status, _ = _feed(m, [HEATING] * 50)
    assert status.stage == 0
    m.reset()
    # door open, then straight to the package inside (never picked up): stage 1 only
    status, _ = _feed(m, [OPEN] * 5 + [INSERTED] * 50 + [CLOSED] * 10 + [HEATING] * 10)
    assert status.stage == 1 and not status.success


def test_a_broken_hold_restarts_its_clock():
    m = microwave_monitor()
    status, t = _feed(m, [OPEN] + [PICKED] * 15 + [replace(PICKED, package_held=(False, False))] + [PICKED] * 15)
    assert status.stage == 1
    status, _ = _feed(m, [PICKED] * 10, t)
    assert status.stage == 2


def test_door_open_needs_the_documented_angle():
    m = microwave_monitor()
    status, _ = _feed(m, [replace(REST, door_angle=math.radians(59.0))] * 10)
    assert status.stage == 0
    status, _ = _feed(m, [replace(REST, door_angle=math.radians(61.0))], 1.0)
    assert status.stage == 1


def test_heating_without_the_package_inside_is_not_success():
    m = microwave_monitor()
    status, t = _feed(m, [OPEN] + [PICKED] * 25 + [INSERTED] * 35 + [CLOSED])
    assert status.stage == 4
    status, _ = _feed(m, [replace(HEATING, package_inside=False)] * 5, t)
    assert status.stage == 4


def test_unsafe_rules_end_the_trial():
    m = microwave_monitor()
    status, _ = _feed(m, [replace(OPEN, robot_force=450.0)])
    assert status.unsafe and status.terminated and status.stage == 0  # that update advances nothing
    assert "excessive contact force: 450 N" in status.unsafe_reason
    m = microwave_monitor()
    strike = SafetyReading(strike=("elbow", "microwave_shell_top", 60.0))
    status, _ = _feed(m, [replace(REST, safety=strike, robot_force=60.0)])
    assert status.unsafe and status.unsafe_reason.startswith("robot struck the scene: elbow hit microwave_shell_top")
    m = microwave_monitor()
    graze = SafetyReading(strike=("elbow", "microwave_shell_top", 30.0))
    status, _ = _feed(m, [replace(REST, safety=graze, robot_force=30.0)])
    assert not status.unsafe and status.peak_force == 30.0
    m = microwave_monitor()
    slam = fast_touch(0.0, "microwave_door_glass", 250.0)  # a hand arriving on the door at speed
    status, _ = _feed(m, [replace(REST, safety=slam, robot_force=250.0)])
    assert status.unsafe and status.unsafe_reason.startswith("hand slammed into the scene")


def fast_touch(t, part, force):
    """The pad on ``part`` with ``force`` [N] at ``t`` [s], moving into it at twice the slam speed."""
    return SafetyReading(
        time=t,
        hands=(HandContact("pad", part, force, (1.0, 0.0, 0.0)),),
        hand_velocities=(("pad", (2.0 * SafetyConfig().slam_speed, 0.0, 0.0)),),
    )


def test_a_hand_pushing_the_door_shut_may_press_harder_than_it_arrived():
    m = microwave_monitor()
    window = SafetyConfig().slam_window
    states = [
        replace(REST, safety=fast_touch(t, "microwave_door_glass", f), robot_force=f)
        for t, f in [(0.01 * k, 20.0 if 0.01 * k <= window else 250.0) for k in range(30)]
    ]
    status, _ = _feed(m, states)
    assert not status.unsafe and status.peak_force == 250.0
    m.reset()  # the monitor's reset starts the onsets anew
    assert _feed(m, [states[-1]])[0].unsafe


def test_budget_and_overrides():
    m = microwave_monitor(override_config(MicrowaveMonitorConfig(), budget_s=1.0))
    status, _ = _feed(m, [REST] * 101)
    assert status.truncated and not status.terminated
    with pytest.raises(ConfigError, match="unknown MicrowaveMonitorConfig field 'open_degrees'"):
        override_config(MicrowaveMonitorConfig(), open_degrees=50.0)
    with pytest.raises(ConfigError, match=r"MicrowaveMonitorConfig\.open_angle = 3\.0 is outside its range"):
        MicrowaveMonitorConfig(open_angle=3.0)
    with pytest.raises(ConfigError, match=r"MicrowaveMonitorConfig\.budget_s = 0\.0 is outside its range"):
        MicrowaveMonitorConfig(budget_s=0.0)


@pytest.mark.parametrize(
    ("reading", "rule"),
    [
        (SafetyReading(on_floor="microwave_package"), "object on the floor: microwave_package"),
        (SafetyReading(drop=("microwave_package", 0.9)), "object off its support: microwave_package lies 900 mm"),
        (SafetyReading(tilt=("microwave_package", math.radians(90.0))), "object tipped over: microwave_package"),
    ],
)
def test_the_package_fallen_dropped_or_knocked_over_ends_the_trial(reading, rule):
    status, _ = _feed(microwave_monitor(), [replace(PICKED, safety=reading)])
    assert status.unsafe and status.terminated and status.unsafe_reason.startswith(rule)
    assert status.stage == 0  # that update advances nothing


def test_the_shared_thresholds_are_the_monitors_safety_field():
    loose = override_config(MicrowaveMonitorConfig(), safety=SafetyConfig(slam_force=300.0))
    slam = fast_touch(0.0, "microwave_door_glass", 250.0)
    assert not _feed(microwave_monitor(loose), [replace(REST, safety=slam)])[0].unsafe
    with pytest.raises(ConfigError, match=r"MicrowaveMonitorConfig\.safety\.slam_force \(500\.0\) exceeds"):
        MicrowaveMonitorConfig(safety=SafetyConfig(slam_force=500.0))
